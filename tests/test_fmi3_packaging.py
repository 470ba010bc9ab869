"""tools/fmi3_packaging.py and tools/fmi3_description.py as units: the integrator substitution, the
choice of platforms, and the translation of the FMI 2.0 XML refusing what it does not know."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

import build  # build.py: build.MODELS, every model's XML
from conftest import ROOT
import fmi3_description  # tools/
import fmi3_packaging  # tools/

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only


def test_binaries_link_cvode_where_sources_list_its_stand_in(tmp_path):
    listed = [tmp_path / "fmi2_api.c", tmp_path / "ode_explicit.c", tmp_path / "ode_cvode_unavailable.c",
              tmp_path / "model_variables.c"]
    assert fmi3_packaging.binary_sources(listed, needs_cvode=True) == [*listed[:2], tmp_path / "ode_cvode.c", listed[3]]
    assert fmi3_packaging.binary_sources(listed, needs_cvode=False) == listed
    for name in ("ode_cvode.c", "ode_cvode_unavailable.c", "ode_explicit.c"):
        assert (ROOT / "fmu_src" / "framework" / name).exists()


def test_sources_have_the_explicit_integrator_and_the_cvode_stand_in(tmp_path):
    """Every model: the default integrator travels as source, CVODE does not."""
    assert len(build.MODELS) >= 3
    for model in build.MODELS:
        names = [p.name for p in model.sources(tmp_path)]
        assert "ode_explicit.c" in names and "ode_cvode_unavailable.c" in names and "ode_cvode.c" not in names


@pytest.mark.parametrize("choice, installed, expected", [
    ("auto", {"win64", "aarch64-linux"}, ["linux64", "win64", "aarch64-linux"]),
    ("auto", {"win64"}, ["linux64", "win64"]), ("auto", {"aarch64-linux"}, ["linux64", "aarch64-linux"]),
    ("auto", set(), ["linux64"]), ("linux64", {"win64", "aarch64-linux"}, ["linux64"]),
    ("win64", {"win64", "aarch64-linux"}, ["linux64", "win64"]),
    ("aarch64-linux", {"win64", "aarch64-linux"}, ["linux64", "aarch64-linux"]),
    ("all", {"win64", "aarch64-linux"}, ["linux64", "win64", "aarch64-linux"]),
])
def test_platform_choice(choice, installed, expected, monkeypatch):
    def compiler(target=fmi3_packaging.cross.WIN64):
        return f"/usr/bin/{target.prefix}gcc" if target.name in installed else None
    monkeypatch.setattr(fmi3_packaging.cross, "compiler", compiler)
    assert [p.name for p in fmi3_packaging.platforms(argparse.Namespace(platform=choice))] == expected


@pytest.mark.parametrize("choice, installed, package", [
    ("win64", {"aarch64-linux"}, "gcc-mingw-w64-x86-64"), ("aarch64-linux", {"win64"}, "gcc-aarch64-linux-gnu"),
    ("all", {"win64"}, "gcc-aarch64-linux-gnu"), ("all", {"aarch64-linux"}, "gcc-mingw-w64-x86-64"),
])
def test_a_cross_platform_without_its_compiler_is_an_error(choice, installed, package, monkeypatch):
    monkeypatch.setattr(fmi3_packaging.cross, "compiler",
                        lambda target=fmi3_packaging.cross.WIN64: "/usr/bin/gcc" if target.name in installed else None)
    with pytest.raises(fmi3_packaging.PortabilityError, match=f"scripts/setup-cross.sh.*{package}"):
        fmi3_packaging.platforms(argparse.Namespace(platform=choice))


def test_fmi2_names_no_aarch64_platform():
    """FMI 2.0's platform folders are linux32/64, win32/64, darwin32/64: the aarch64 binaries are
    FMI 3.0's only (binaries/aarch64-linux, the FMI 3.0 standard's <arch>-<sys> name)."""
    fmi2 = [p.name for p in (fmi3_packaging.LINUX64, *fmi3_packaging.CROSS_PLATFORMS) if p.in_fmi2]
    assert fmi2 == ["linux64", "win64"]
    assert fmi3_packaging.AARCH64_LINUX.fmi3_folder == "aarch64-linux" and not fmi3_packaging.AARCH64_LINUX.in_fmi2


def test_fmi3_sources_exchange_only_the_api(tmp_path):
    config = argparse.Namespace(src=ROOT / "fmu_src")   # fmi3_model reads config.src only
    for model in build.MODELS:
        fmi2 = [p.name for p in model.sources(tmp_path)]
        fmi3 = [p.name for p in fmi3_packaging.fmi3_model(config, model).sources(tmp_path)]
        assert "fmi2_api.c" in fmi2 and fmi3 == ["fmi3_api.c" if n == "fmi2_api.c" else n for n in fmi2]


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = (ROOT / "modelDescription.xml").read_text()
    assert old in text
    path = tmp_path / "modelDescription.xml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, fragment", [
    ('<ModelExchange modelIdentifier="CartPole"', '<ModelExchange modelIdentifier="CartPole" fancyFlag="true"',
     "fancyFlag"),
    ('<Real min="0" unit="kg" start="1.0"/>', '<Real min="0" unit="kg" start="1.0" wobble="2"/>', "wobble"),
    ('<UnitDefinitions>', '<TypeDefinitions><SimpleType name="T"><Real/></SimpleType></TypeDefinitions>'
                          '<UnitDefinitions>', "TypeDefinitions"),
])
def test_translation_refuses_what_it_does_not_know(old, new, fragment, tmp_path):
    with pytest.raises(fmi3_description.ModelDescriptionError, match=fragment):
        fmi3_description.model_description(_variant(tmp_path, old, new))


def test_translation_is_deterministic_and_maps_derivatives():
    a = fmi3_description.model_description(ROOT / "modelDescription.xml")
    assert a == fmi3_description.model_description(ROOT / "modelDescription.xml")
    # der(q1) (FMI 2.0 derivative="8", the index of q1) becomes the value reference of q1 (7)
    assert 'name="der(q1)" valueReference="11"' in a and 'derivative="7"' in a
