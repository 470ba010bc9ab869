"""Shared fixtures: every FMU of the build (built once if missing), its extraction, and
FMPy instances whose log messages are captured for assertions."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model, FMU2Slave

from fmu_fixtures import FmuFixtures, declare

ROOT = Path(__file__).resolve().parents[1]
# CARTPOLE_DIST=dist/sanitize (or dist/tsan): the suite runs against that sanitized build,
# whose test library lives in build/sanitize/test (scripts/test-sanitize.sh, tools/hardening.py)
DIST = (ROOT / os.environ.get("CARTPOLE_DIST", "dist")).resolve()
SANITIZED = DIST != ROOT / "dist"
FMU = DIST / "CartPole.fmu"
CONTROLLER_FMU = DIST / "CartPoleController.fmu"
TEST_LIBRARY = ROOT / "build" / (DIST.name if SANITIZED else "") / "test" / "libmechanics.so"

TESTS = Path(__file__).resolve().parent
# what the tests import, for a Python process a test starts: pyproject.toml's pythonpath (build.py,
# examples/, tools/) and tests/ (pytest's rootdir insertion)
IMPORT_PATH = [TESTS, ROOT, ROOT / "examples", ROOT / "tools"]


def child_env(**extra: str) -> dict[str, str]:
    """os.environ for a Python child that imports the tests' modules as the tests do."""
    path = [str(p) for p in IMPORT_PATH] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(path), **extra}


# builds of copies of the tree (test_interface's rebuild) reuse this tree's SUNDIALS cross build
os.environ.setdefault("CARTPOLE_CROSS_CACHE", str(ROOT / "build" / "cross"))


def _ensure_built(*also: Path) -> None:
    """Build when an FMU, the test library or one of `also` is missing (scripts/test.sh builds before
    pytest). One process builds at a time: parallel workers (pytest-xdist) wait for the first one's."""
    needed = (FMU, CONTROLLER_FMU, DIST / "CartDoublePole.fmu", DIST / "CartDoublePoleController.fmu", TEST_LIBRARY,
              *also)
    if all(p.exists() for p in needed):
        return
    import fcntl
    (ROOT / "build").mkdir(exist_ok=True)
    with open(ROOT / "build" / "pytest-build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not all(p.exists() for p in needed):
            variant = ["--sanitize=" + ("thread" if DIST.name == "tsan" else "address")] if SANITIZED else []
            subprocess.run([sys.executable, str(ROOT / "build.py"), *variant], check=True)


# the files with builds of their own (minutes each: a fresh copy of the tree, the FMUs from their
# sources, the ThreadSanitizer build and the fuzzers, a variant of the XML) run first, so that on
# parallel workers (scripts/test.sh) none of them is left to run alone at the end
SLOW_FIRST = ("test_interface.py", "test_source_build.py", "test_hardening.py", "test_state_machine.py")


def pytest_collection_modifyitems(items) -> None:
    items.sort(key=lambda item: item.path.name not in SLOW_FIRST)   # stable: each file's order is kept


class LogCapture:
    """A logger for FMU2Model/FMU2Slave(fmiCallLogger=...) that keeps the messages."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []  # (status, category, message)

    def __call__(self, component, instanceName, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def clear(self) -> None:
        self.messages.clear()


def capturing_callbacks(logger: "LogCapture"):
    """FMI callbacks whose logger records into `logger`. FMPy's C proxy formats the
    variadic message (the FMU passes it as "%s", message) before Python sees it."""
    from cartpole_fmu import fmi_logging

    return fmi_logging.callbacks(logger)


_build_module = None


def build_module():
    """build.py as a module, loaded once: its MODELS and configure() (tools/buildconfig.py), for
    tests that build variants of the FMUs or call the build's steps themselves."""
    global _build_module
    if _build_module is None:
        import importlib.util
        spec = importlib.util.spec_from_file_location("build_under_test", ROOT / "build.py")
        _build_module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = _build_module  # dataclasses look their module up
        spec.loader.exec_module(_build_module)
    return _build_module


def instantiate(kind: str, md, unzipdir: str, name: str = "instance", logger: LogCapture | None = None):
    """(fmu, logger): an instantiated FMPy FMU2Model ('ME') or FMU2Slave ('CS') of the
    extracted FMU whose log messages land in logger (a new LogCapture if None)."""
    logger = logger or LogCapture()
    cls = FMU2Model if kind == "ME" else FMU2Slave
    identifier = (md.modelExchange if kind == "ME" else md.coSimulation).modelIdentifier
    fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=identifier, instanceName=name)
    fmu._test_callbacks = capturing_callbacks(logger)  # keep the ctypes objects alive
    fmu.instantiate(loggingOn=True, callbacks=fmu._test_callbacks)
    return fmu, logger


def value_references(md) -> dict[str, int]:
    """Value reference by variable name, from a model description."""
    return {v.name: v.valueReference for v in md.modelVariables}


def free_instances(fmus) -> None:
    """fmiFreeInstance on each of `fmus`, whatever state it is in (a failed test may leave any)."""
    for fmu in fmus:
        try:
            fmu.freeInstance()
        except Exception:
            pass


class _Instances:
    """The instances one test makes of one extracted FMU, all freed at its teardown."""

    def __init__(self, md, unzipdir: str):
        self.md, self.unzipdir, self.created = md, unzipdir, []

    def make(self, kind: str, name: str, logger: LogCapture | None):
        fmu, logger = instantiate(kind, self.md, self.unzipdir, name, logger)
        self.created.append(fmu)
        return fmu, logger

    def free_all(self) -> None:
        free_instances(self.created)


def fmi3_path(identifier: str = "CartPole") -> Path:
    """dist/fmi3/<identifier>.fmu, built if missing."""
    path = DIST / "fmi3" / f"{identifier}.fmu"
    _ensure_built(path)
    return path


def _built(path: Path) -> Path:
    _ensure_built()
    return path


@pytest.fixture(scope="session")
def test_library() -> Path:
    """build/test/libmechanics.so: the mechanics and the plants' chains behind a C shim (tests/c/)."""
    return _built(TEST_LIBRARY)


# every FMU's fixtures (tests/fmu_fixtures.py) under the names the tests use, FMI 2.0 then FMI 3.0
declare(globals(), FmuFixtures(path="fmu_path", md="model_description", unzipdir="unzipdir", make="make_instance",
                               vr="vr"), lambda: _built(FMU), fmi=2)
declare(globals(), FmuFixtures(path="controller_fmu_path", md="controller_md", unzipdir="controller_unzipdir",
                               make="make_controller_instance", vr="cvr"),
        lambda: _built(CONTROLLER_FMU), fmi=2, cs_only=True, default_name="controller")
declare(globals(), FmuFixtures(path="double_pole_path", md="double_pole_md", unzipdir="double_pole_unzipdir",
                               make="make_double_pole", vr="dvr"), lambda: _built(DIST / "CartDoublePole.fmu"), fmi=2)
declare(globals(), FmuFixtures(path="double_pole_controller_path", md="double_pole_controller_md",
                               unzipdir="double_pole_controller_unzipdir", make="make_double_pole_controller",
                               vr="dcvr"),
        lambda: _built(DIST / "CartDoublePoleController.fmu"), fmi=2, cs_only=True, default_name="controller")
declare(globals(), FmuFixtures(path="fmu3_path", md="md3", unzipdir="unzip3", make="make3", vr="vr3"),
        lambda: fmi3_path("CartPole"), fmi=3)
declare(globals(), FmuFixtures(path="controller3_path", md="controller_md3", unzipdir="controller_unzip3",
                               make="make_controller3"),
        lambda: fmi3_path("CartPoleController"), fmi=3, cs_only=True, default_name="controller")
declare(globals(), FmuFixtures(path="double_pole3_path", md="double_pole_md3", unzipdir="double_pole_unzip3",
                               make="make_double_pole3", vr="dvr3"), lambda: fmi3_path("CartDoublePole"), fmi=3)


def central_differences(f, z, rows: int) -> np.ndarray:
    """rows x len(z): the central differences of f at z, each column by its own step
    h = 1e-6 max(1, |z_j|), divided by the step actually taken."""
    J = np.zeros((rows, len(z)))
    for j in range(len(z)):
        h = 1e-6 * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (f(zp) - f(zm)) / (zp[j] - zm[j])
    return J


def mjcf_cart(model: str, g: float, m1: float, fp: float, poles) -> str:
    """MuJoCo XML of a cart on a rail with a chain of poles: z up, the rail along x, every hinge
    about y (a positive angle tilts toward +x, 0 upright). The cart is a point on the slider (its
    rotational inertia plays no part); `poles`, base first, are (body, joint, damping, offset,
    mass, c, I_com): each body `offset` up its parent pole, its combined inertial at height c,
    I_com about it across the pole and next to nothing about its own axis."""
    bodies = ""
    for body, joint, damping, offset, mass, c, I_com in reversed(poles):
        bodies = f"""
<body name="{body}" pos="0 0 {offset!r}">
  <joint name="{joint}" type="hinge" axis="0 1 0" damping="{damping!r}"/>
  <inertial pos="0 0 {c!r}" mass="{mass!r}" diaginertia="{I_com!r} {I_com!r} {I_com * 1e-6!r}"/>{bodies}
</body>"""
    return f"""
<mujoco model="{model}">
  <compiler inertiafromgeom="false"/>
  <option gravity="0 0 {-g!r}"><flag contact="disable"/></option>
  <worldbody>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" damping="{fp!r}"/>
      <inertial pos="0 0 0" mass="{m1!r}" diaginertia="1 1 1"/>{bodies}
    </body>
  </worldbody>
</mujoco>"""
