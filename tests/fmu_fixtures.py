"""The fixtures every FMU of the build has, written once: its path (built if missing), its model
description, its extraction, its value references and a factory of instances that are freed at the
test's teardown. conftest.py declares them for each model and FMI version under the names the
tests use (`fmu_path`, `md3`, `make_double_pole`, ...)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest
from fmpy import extract, read_model_description


@dataclass(frozen=True)
class FmuFixtures:
    """The fixture names of one FMU; `vr` None: no value-reference fixture."""
    path: str
    md: str
    unzipdir: str
    make: str
    vr: str | None = None


def declare(namespace: dict, names: FmuFixtures, locate: Callable[[], Path], fmi: int, cs_only: bool = False,
            default_name: str = "instance") -> None:
    """Define the fixtures `names` in `namespace` (a conftest's globals()) for the FMU that
    `locate()` returns (building it if missing). make(...) returns (fmu, log):
      FMI 2.0: make(kind='ME' | 'CS', name, logger)           (cs_only: make(name, logger))
      FMI 3.0: make(kind='ME' | 'CS', name, log, event_mode)  (cs_only: make(name, log, event_mode))"""

    @pytest.fixture(scope="session", name=names.path)
    def path() -> Path:
        return locate()

    @pytest.fixture(scope="session", name=names.md)
    def md(request):
        return read_model_description(str(request.getfixturevalue(names.path)))

    @pytest.fixture(scope="session", name=names.unzipdir)
    def unzipdir(request, tmp_path_factory) -> str:
        fmu = request.getfixturevalue(names.path)
        return extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp(f"{fmu.stem}{fmi if fmi == 3 else ''}")))

    @pytest.fixture(name=names.make)
    def make(request):
        description, folder = request.getfixturevalue(names.md), request.getfixturevalue(names.unzipdir)
        if fmi == 2:
            from conftest import _Instances
            instances = _Instances(description, folder)
            yield ((lambda name=default_name, logger=None: instances.make("CS", name, logger)) if cs_only else
                   (lambda kind="ME", name=default_name, logger=None: instances.make(kind, name, logger)))
            instances.free_all()
        else:
            from conftest import free_instances
            from fmi3_support import _make
            created: list = []
            yield ((lambda name=default_name, log=None, event_mode=False:
                    _make(created, description, folder, "CS", name, log, event_mode)) if cs_only else
                   (lambda kind="ME", name=default_name, log=None, event_mode=False:
                    _make(created, description, folder, kind, name, log, event_mode)))
            free_instances(created)

    fixtures = [path, md, unzipdir, make]
    if names.vr is not None:
        @pytest.fixture(scope="session", name=names.vr)
        def vr(request) -> dict[str, int]:
            """Value reference by variable name, read from the FMU's own model description."""
            return {v.name: v.valueReference for v in request.getfixturevalue(names.md).modelVariables}
        fixtures.append(vr)
    for fixture, name in zip(fixtures, [names.path, names.md, names.unzipdir, names.make, names.vr]):
        namespace[name] = fixture
