"""The declared interface of CartPole.fmu: what an importing tool sees before it
runs anything. Checked against the interface contract typed into this test (names, causality,
variability, units, start values; docs/models.md describes them), against FMPy's validator and
dump, against the packaged files and the binary, and against the C tables generated from the XML."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy.util import fmu_info
from fmpy.validation import validate_fmu

import fmu_build  # tools/fmu_build.py
import provenance  # tools/provenance.py

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only

ROOT = Path(__file__).resolve().parents[1]

GEN_HEADER = ROOT / "build" / "CartPole" / "gen" / "model_variables.h"

# the interface contract, typed here (docs/models.md): name -> (causality, allowed variabilities, unit, start)
SPEC_VARIABLES = {
    "m1": ("parameter", {"fixed", "tunable"}, "kg", 1.0),
    "m2": ("parameter", {"fixed", "tunable"}, "kg", 0.5),
    "m_rod": ("parameter", {"fixed", "tunable"}, "kg", 0.0),
    "l": ("parameter", {"fixed", "tunable"}, "m", 0.5),
    "g": ("parameter", {"fixed", "tunable"}, "m/s2", 9.81),
    "fp": ("parameter", {"fixed", "tunable"}, "N.s/m", 0.1),
    "fa": ("parameter", {"fixed", "tunable"}, "N.m.s/rad", 0.01),
    "q1": ("output", {"continuous"}, "m", 0.0),
    "q2": ("output", {"continuous"}, "rad", 0.1),
    "qd1": ("output", {"continuous"}, "m/s", 0.0),
    "qd2": ("output", {"continuous"}, "rad/s", 0.0),
    "tau1": ("input", {"continuous"}, "N", 0.0),
    "tau2": ("input", {"continuous"}, "N.m", 0.0),
}
STATES = ["q1", "q2", "qd1", "qd2"]
DERIVATIVES = [f"der({s})" for s in STATES]
# "Further outputs (energy E, tip position, accelerations) are welcome under clear names."
EXTRA_OUTPUTS = {"E": "J", "tip_x": "m", "tip_y": "m"}
# Beside the required ones: the states' start parameters (the initial state for tools that apply start values
# to parameters only); the Co-Simulation integrator choice of docs/integrators.md (an Enumeration
# `integrator`, 1 = explicit, the default, 2 = cvode) and its relative tolerance `rtol`.
EXTRA_PARAMETERS = {"rtol": 1e-12, "integrator": 1, "q1_start": 0.0, "q2_start": 0.1, "qd1_start": 0.0,
                    "qd2_start": 0.0}

# The 44 functions of FMI 2.0 (ME and CS): all of them, and nothing else, are exported.
FMI2_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    # Model Exchange
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
    # Co-Simulation
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
}


@pytest.fixture(scope="module")
def xml_root(fmu_path):
    """The modelDescription.xml inside the FMU, as raw XML (attributes as written)."""
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def raw_variables(xml_root):
    return {sv.get("name"): sv for sv in xml_root.find("ModelVariables").findall("ScalarVariable")}


@pytest.fixture(scope="module")
def variables(model_description):
    return {v.name: v for v in model_description.modelVariables}


@pytest.fixture(scope="module")
def binary(unzipdir) -> Path:
    path = Path(unzipdir) / "binaries" / "linux64" / "CartPole.so"
    assert path.is_file()
    return path


# ---- FMPy's view ----

def test_fmpy_validation_reports_nothing(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmpy_cli_validate_finds_no_problems(fmu_path):
    out = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(fmu_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "No problems found" in out.stdout


def test_fmpy_dump_shows_the_declared_interface(fmu_path):
    out = subprocess.run([sys.executable, "-m", "fmpy.cli", "info", str(fmu_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert re.search(r"FMI Version\s+2\.0", text)
    assert re.search(r"FMI Type\s+Model Exchange, Co-Simulation", text)
    assert re.search(r"Model Name\s+CartPole", text)
    assert re.search(r"Continuous States\s+4\b", text)
    assert re.search(r"Event Indicators\s+0\b", text)
    assert re.search(r"Platforms\s+.*linux64", text)
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["Name", "Causality"])
    rows = {line.split()[0]: line.split() for line in lines[header + 1:] if line.strip()}
    for name, (causality, _, unit, start) in SPEC_VARIABLES.items():
        if causality == "parameter":
            continue  # the default dump shows inputs and outputs
        assert name in rows, f"{name} missing from fmpy info"
        assert rows[name][1] == causality
        assert float(rows[name][2]) == start
        assert rows[name][3] == unit
    for name, unit in EXTRA_OUTPUTS.items():
        assert rows[name][1] == "output" and rows[name][2] == unit


def test_fmu_info_with_all_causalities_lists_parameters_with_starts(fmu_path):
    text = fmu_info(str(fmu_path), causalities=["parameter", "input", "output", "local"])
    for name, (causality, _, unit, start) in SPEC_VARIABLES.items():
        row = next((line.split() for line in text.splitlines() if line.split()[:1] == [name]), None)
        assert row is not None, f"{name} not in fmu_info"
        assert row[1] == causality and float(row[2]) == start and row[3] == unit
    for name in DERIVATIVES:
        assert re.search(rf"^\s*{re.escape(name)}\s+local\b", text, re.M)


# ---- the model description against the interface contract ----

def test_model_identity(model_description):
    md = model_description
    assert md.fmiVersion == "2.0"
    assert md.modelName == "CartPole"
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == "CartPole"
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == "CartPole"
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}", md.guid)
    assert md.numberOfEventIndicators == 0
    assert md.numberOfContinuousStates == 4


def test_declares_exactly_the_spec_variables(variables):
    expected = set(SPEC_VARIABLES) | set(DERIVATIVES) | set(EXTRA_OUTPUTS) | set(EXTRA_PARAMETERS)
    assert set(variables) == expected


@pytest.mark.parametrize("name", list(SPEC_VARIABLES))
def test_spec_variable(name, variables, raw_variables):
    causality, variabilities, unit, start = SPEC_VARIABLES[name]
    v = variables[name]
    assert v.type == "Real"
    assert v.causality == causality
    assert v.variability in variabilities
    assert v.unit == unit
    assert v.start is not None and float(v.start) == start
    raw = raw_variables[name]
    if name in STATES:
        assert raw.get("initial") == "exact", "states take their start values with initial=\"exact\""
    if causality == "input":
        assert raw.get("initial") is None  # FMI 2.0: inputs carry a start, never `initial`
    if causality == "parameter":
        assert raw.get("initial") in (None, "exact")


def test_units_are_defined(model_description, variables):
    defined = {u.name for u in model_description.unitDefinitions}
    used = {v.unit for v in variables.values() if v.unit}
    assert used <= defined


@pytest.mark.parametrize("name,unit", list(EXTRA_OUTPUTS.items()))
def test_extra_outputs_are_calculated(name, unit, variables, raw_variables):
    v = variables[name]
    assert (v.causality, v.variability, v.unit) == ("output", "continuous", unit)
    assert raw_variables[name].get("initial") == "calculated"
    assert v.start is None  # calculated variables have no start value


def test_rtol_parameter(variables):
    v = variables["rtol"]
    assert (v.causality, v.variability) == ("parameter", "fixed")
    assert float(v.start) == EXTRA_PARAMETERS["rtol"]


def test_integrator_parameter(variables, xml_root):
    """An Enumeration over a TypeDefinition with exactly the items of docs/integrators.md, explicit by default."""
    v = variables["integrator"]
    assert (v.type, v.causality, v.variability) == ("Enumeration", "parameter", "fixed")
    assert int(v.start) == EXTRA_PARAMETERS["integrator"]
    assert v.declaredType.name == "Integrator"
    items = {item.name: int(item.value) for item in v.declaredType.items}
    assert items == {"explicit": 1, "cvode": 2}
    simple = xml_root.find("TypeDefinitions/SimpleType[@name='Integrator']/Enumeration")
    assert simple is not None and len(simple.findall("Item")) == 2


def test_derivatives_are_linked_to_the_states(model_description, variables):
    md = model_description
    assert [u.variable.name for u in md.derivatives] == DERIVATIVES
    for state, der in zip(STATES, DERIVATIVES):
        v = variables[der]
        assert v.derivative is variables[state]
        assert (v.causality, v.variability) == ("local", "continuous")
        assert v.start is None


def test_derivative_dependencies(model_description):
    deps = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in model_description.derivatives}
    assert deps["der(q1)"] == {"qd1"}
    assert deps["der(q2)"] == {"qd2"}
    for name in ("der(qd1)", "der(qd2)"):
        assert deps[name] == {"q2", "qd1", "qd2", "tau1", "tau2"}


def test_outputs_and_initial_unknowns(model_description):
    md = model_description
    assert [u.variable.name for u in md.outputs] == STATES + list(EXTRA_OUTPUTS)
    assert {u.variable.name for u in md.initialUnknowns} == set(DERIVATIVES) | set(EXTRA_OUTPUTS)


def test_source_files_and_capabilities(xml_root):
    me, cs = xml_root.find("ModelExchange"), xml_root.find("CoSimulation")
    me_files = [f.get("name") for f in me.iter("File")]
    cs_files = [f.get("name") for f in cs.iter("File")]
    assert me_files == cs_files and "fmi2_api.c" in me_files
    for flag in ("canGetAndSetFMUstate", "canSerializeFMUstate", "providesDirectionalDerivative"):
        # optional capabilities: either value, but both interfaces agree (one binary serves both)
        assert me.get(flag) in ("true", "false") and me.get(flag) == cs.get(flag), flag
    for element in (me, cs):
        if element.get("canSerializeFMUstate") == "true":  # FMI 2.0: serializing needs get/set
            assert element.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canRunAsynchronuously") == "false"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert cs.get("canInterpolateInputs") == "false"
    assert cs.get("maxOutputDerivativeOrder") == "0"


def test_log_categories(model_description):
    names = {c.name if hasattr(c, "name") else c for c in model_description.logCategories}
    assert {"logStatusError", "logStatusWarning", "logEvents", "logCalls"} <= names


# ---- the packaged FMU ----

def test_fmu_contents(fmu_path, xml_root):
    with zipfile.ZipFile(fmu_path) as z:
        names = set(z.namelist())
        assert z.testzip() is None
        packaged = z.read("modelDescription.xml")
        documentation = z.read("documentation/index.html").decode()
        licences = [n for n in names if n.startswith("documentation/licenses/") and "SUNDIALS" in n]
        licence_text = b"".join(z.read(n) for n in licences).decode(errors="replace")
    assert "modelDescription.xml" in names
    assert "binaries/linux64/CartPole.so" in names
    assert "documentation/index.html" in names
    listed = [f.get("name") for f in xml_root.find("ModelExchange").iter("File")]
    # the repository's XML, with the sources listed and the generation date stamped at packaging
    # (tools/fmu_build.py, tools/provenance.py)
    assert packaged == provenance.stamp(fmu_build.packaged_description((ROOT / "modelDescription.xml").read_bytes(),
                                                                       listed))
    declared = set(listed)
    assert {f"sources/{n}" for n in declared} <= names, "every <SourceFiles> entry is shipped"
    assert {n for n in names if n.startswith("sources/") and n.endswith(".c")} == {f"sources/{n}" for n in declared}
    assert "<html" in documentation.lower() and "CartPole" in documentation
    assert licences, "the statically linked SUNDIALS needs its licence in the FMU"
    assert "Redistribution and use in source and binary forms" in licence_text
    assert "Lawrence Livermore" in licence_text


def test_binary_exports_only_the_fmi2_functions(binary):
    out = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True,
                         check=True, timeout=30).stdout
    exported = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert exported == FMI2_FUNCTIONS


def test_binary_needs_only_libc_and_libm(binary):
    out = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True, check=True,
                         timeout=30).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", out))
    assert needed and needed <= {"libc.so.6", "libm.so.6"}
    assert "RPATH" not in out and "RUNPATH" not in out


# ---- the generated C tables agree with the XML ----

def c_name(name: str) -> str:
    ident = re.sub(r"[^0-9A-Za-z_]+", "_", name).strip("_")
    return "v_" + ident if not ident or ident[0].isdigit() else ident


def parse_vr_header(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"#define VR_(\w+) (\d+)u?\b", text)}


@pytest.mark.parametrize("where", ["build", "fmu"])
def test_generated_header_agrees_with_the_xml(where, fmu_path, model_description):
    if where == "build":
        if not GEN_HEADER.exists():
            pytest.skip("build/ was cleaned")  # the shipped copy is still checked
        text = GEN_HEADER.read_text()
    else:
        with zipfile.ZipFile(fmu_path) as z:
            text = z.read("sources/model_variables.h").decode()
    constants = parse_vr_header(text)
    expected = {c_name(v.name): v.valueReference for v in model_description.modelVariables}
    assert constants == expected


def test_generated_table_agrees_with_the_xml(fmu_path, model_description):
    with zipfile.ZipFile(fmu_path) as z:
        text = z.read("sources/model_variables.c").decode()
    assert f'"{model_description.guid}"' in text
    rows = re.findall(r'\{"([^"]+)", FMU_(REAL|INTEGER), (\d+)u, FMU_(\w+), FMU_(\w+), FMU_(\w+), ([^,]+), '
                      r'(true|false)\}', text)
    assert len(rows) == len(model_description.modelVariables)
    by_name = {v.name: v for v in model_description.modelVariables}
    for name, type_, vr_, causality, variability, initial, start, enumeration in rows:
        v = by_name[name]
        assert (type_, enumeration) == (("INTEGER", "true") if v.type == "Enumeration" else ("REAL", "false"))
        assert int(vr_) == v.valueReference
        assert causality.lower().replace("_", "") == v.causality.lower()
        assert variability.lower() == v.variability
        if v.start is not None:
            assert float(start) == float(v.start)


# ---- reproducible build ----

def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# One fresh build of a copy of the tree serves every test below: compared with dist/ (built in
# this tree, at another time), then rebuilt unchanged and changed.
# A guard against a hung build, not a speed limit: a fresh build of the four models (each with its
# FMI 3.0 FMU and, when the cross compilers are there, win64 and aarch64-linux binaries) takes about 75 s on a quiet 2-core
# machine and more than three times that on a loaded one
BUILD_TIMEOUT_SECONDS = 900


def _build(tree: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    out = subprocess.run([sys.executable, str(tree / "build.py")], cwd=tree, capture_output=True, text=True,
                         timeout=BUILD_TIMEOUT_SECONDS, env=env)
    assert out.returncode == 0, f"build.py failed:\n{out.stdout}\n{out.stderr}"
    return out


def _fmus(tree: Path) -> dict[str, str]:
    dist = tree / "dist"
    return {str(p.relative_to(dist)): _sha256(p) for p in sorted([*dist.glob("*.fmu"), *dist.glob("fmi3/*.fmu")])}


@pytest.fixture(scope="module")
def build_tree(tmp_path_factory) -> tuple[Path, dict[str, str], Path]:
    """A copy of the project (dist/, which the other tests use, is never rewritten mid-run), the
    environment to build it in, whose C compilers (cc, and the cross compilers when installed) write
    every command line they run to a log, and that log."""
    base = tmp_path_factory.mktemp("rebuild")
    tree = base / "project"
    shutil.copytree(ROOT, tree, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "out", "__pycache__", ".pytest_cache", "*.fmu", "*.ssp"))
    log = base / "compilers.log"
    log.write_text("")
    wrappers = base / "bin"
    wrappers.mkdir()
    for name in ("cc", "x86_64-w64-mingw32-gcc", "aarch64-linux-gnu-gcc"):
        real = shutil.which(name)
        if real:
            wrapper = wrappers / name
            wrapper.write_text(f'#!/bin/sh\nprintf \'%s\\n\' "$*" >> "{log}"\nexec "{real}" "$@"\n')
            wrapper.chmod(0o755)
    # the copy is no git checkout: it takes this tree's generation date (tools/provenance.py)
    env = {**os.environ, "CC": "cc", "PATH": f"{wrappers}{os.pathsep}{os.environ['PATH']}",
           "SOURCE_DATE_EPOCH": str(provenance.generation_epoch(ROOT))}
    return tree, env, log


@pytest.fixture(scope="module")
def fresh_build(build_tree) -> dict[str, str]:
    """sha256 of every FMU build.py writes in the copy, from scratch (no build/: every binary
    compiled)."""
    tree, env, _ = build_tree
    _build(tree, env)
    return _fmus(tree)


def _compilations(log: Path) -> list[str]:
    """The commands of the log that compile something (not `cc --version`)."""
    return [line for line in log.read_text().splitlines() if line.strip() != "--version"]


def test_build_is_idempotent(fresh_build):
    """Compiling everything again, elsewhere and later, writes every FMU of dist/ byte for byte."""
    assert "CartPole.fmu" in fresh_build and "fmi3/CartPole.fmu" in fresh_build
    assert fresh_build == _fmus(ROOT), (
        "compiling everything again changed an FMU (or dist/ is stale: run build.py first, as scripts/test.sh does)")


def test_unchanged_rebuild_compiles_nothing(fresh_build, build_tree):
    """tools/buildcache.py: a second run with nothing changed runs no compiler and writes the same bytes."""
    tree, env, log = build_tree
    log.write_text("")
    out = _build(tree, env)
    assert _compilations(log) == [], "an unchanged rebuild ran a compiler"
    assert "up to date: build/CartPole/binaries/linux64/CartPole.so" in out.stdout
    # each binary is reported once, as what happened to it: nothing reused is said to be compiled
    assert ": compiled " not in out.stdout, out.stdout
    assert _fmus(tree) == fresh_build


def test_changed_source_rebuilds_only_its_binaries(fresh_build, build_tree):
    """A changed source recompiles the binaries made from it, and only those."""
    tree, env, log = build_tree
    before = _fmus(tree)
    source = tree / "fmu_src" / "controller" / "control_law.c"
    source.write_text(source.read_text() + "\n/* touched by test_changed_source_rebuilds_only_its_binaries */\n")
    log.write_text("")
    _build(tree, env)
    outputs = sorted(Path(c.split(" -o ")[1].split()[0]).relative_to(tree).as_posix() for c in _compilations(log))
    expected = ["build/CartPoleController/binaries/linux64/CartPoleController.so",
                "build/fmi3/CartPoleController/binaries/x86_64-linux/CartPoleController.so"]
    if shutil.which("x86_64-w64-mingw32-gcc"):
        expected += ["build/CartPoleController/binaries/win64/CartPoleController.dll",
                     "build/fmi3/CartPoleController/binaries/x86_64-windows/CartPoleController.dll"]
    if shutil.which("aarch64-linux-gnu-gcc"):   # FMI 3.0 only
        expected += ["build/fmi3/CartPoleController/binaries/aarch64-linux/CartPoleController.so"]
    assert outputs == sorted(expected)
    after = _fmus(tree)
    for name in ("CartPole.fmu", "fmi3/CartPole.fmu"):
        assert after[name] == before[name]
    for name in ("CartPoleController.fmu", "fmi3/CartPoleController.fmu"):
        assert after[name] != before[name]   # its sources/control_law.c changed


def test_dist_equals_a_fresh_build(fresh_build, fmu_path):
    """The build does not depend on where the tree lives, and dist/ is not stale."""
    assert fresh_build["CartPole.fmu"] == _sha256(fmu_path), (
        "dist/CartPole.fmu differs from a fresh build of the same sources: "
        "dist/ is stale (run build.py first, as scripts/test.sh does) or the build depends on its location")
