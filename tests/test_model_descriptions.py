"""The model descriptions: what is typed in the repository's XMLs and what the build adds or checks
(docs/model_descriptions.md).

- The packaged XML lists as SourceFiles exactly the C files of the model's source folders (and the
  generated table); a new file in a source folder is listed without touching the XML. That the
  list really builds is tests/test_source_build.py's (it compiles each source FMU from its list).
- A wrong ModelStructure index stops the build, naming the right indices. The right ones are
  counted here from the ScalarVariables themselves, not taken from the build's check.
- The repository's XMLs carry no SourceFiles and no hand-kept index comments.
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from conftest import DIST, ROOT, build_module

import codegen  # tools/
import fmu_build  # tools/
from buildconfig import BuildError  # tools/

MODELS = build_module().MODELS


def _positions(xml: Path, keep) -> list[int]:
    """1-based positions of the ScalarVariables of xml for which keep(element) holds."""
    variables = ET.parse(xml).getroot().find("ModelVariables").findall("ScalarVariable")
    return [k for k, sv in enumerate(variables, 1) if keep(sv)]


def _variant(tmp_path: Path, xml: Path, old: str, new: str) -> Path:
    text = xml.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "modelDescription.xml"
    path.write_text(text.replace(old, new))
    return path


def _build_fails(tmp_path: Path, model, xml: Path) -> str:
    """The message with which the build of model, its XML replaced by xml, stops."""
    config = build_module().configure().variant(build_dir=tmp_path / "build", dist=tmp_path / "dist")
    with pytest.raises(codegen.ModelDescriptionError) as failure:
        fmu_build.compile_model(config, dataclasses.replace(model, xml=xml))
    assert not (tmp_path / "build" / model.identifier / "binaries").exists(), "stopped before compiling"
    return str(failure.value)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_repository_xml_types_no_source_files_and_no_index_comments(model):
    text = model.xml.read_text()
    assert "<SourceFiles>" not in text and "<File " not in text
    assert not re.search(r"<!--\s*index", text)
    codegen.parse(model.xml)  # and the ModelStructure check passes


def test_a_wrong_output_index_fails_the_build_with_the_right_numbers(tmp_path):
    model = MODELS[0]
    outputs = _positions(model.xml, lambda sv: sv.get("causality") == "output")
    first = outputs[0]
    # the first output listed one too low: the variable before it is no output
    assert first - 1 not in outputs
    xml = _variant(tmp_path, model.xml, f'<Unknown index="{first}" dependencies="{first}"/>',
                   f'<Unknown index="{first - 1}" dependencies="{first}"/>')
    message = _build_fails(tmp_path, model, xml)
    wrong = [first - 1, *outputs[1:]]
    assert f"Outputs lists the indices {' '.join(map(str, wrong))}" in message
    assert f"the variables make it {' '.join(map(str, outputs))}" in message
    names = [sv.get("name") for sv in ET.parse(model.xml).getroot().iter("ScalarVariable")]
    assert f"{first - 1} ({names[first - 2]}) does not belong" in message
    assert f"{first} ({names[first - 1]}) missing" in message


def test_a_missing_derivative_fails_the_build_with_the_right_numbers(tmp_path):
    model = MODELS[0]
    derivatives = _positions(model.xml, lambda sv: sv.find("Real") is not None
                             and sv.find("Real").get("derivative") is not None)
    structure = ET.parse(model.xml).getroot().find("ModelStructure/Derivatives")
    last = structure.findall("Unknown")[-1]
    line = f'<Unknown index="{last.get("index")}" dependencies="{last.get("dependencies")}"/>'
    xml = _variant(tmp_path, model.xml, line, "")
    message = _build_fails(tmp_path, model, xml)
    assert f"Derivatives lists the indices {' '.join(map(str, derivatives[:-1]))}," in message
    assert f"the variables make it {' '.join(map(str, derivatives))}" in message


def test_a_dependency_on_an_output_fails_the_build(tmp_path):
    model = MODELS[0]
    outputs = _positions(model.xml, lambda sv: sv.get("causality") == "output")
    states = {int(real.get("derivative")) for real in ET.parse(model.xml).getroot().iter("Real")
              if real.get("derivative")}
    calculated = [k for k in outputs if k not in states]   # an output computed from the states
    structure = ET.parse(model.xml).getroot().find("ModelStructure/Derivatives")
    unknown = structure.findall("Unknown")[0]
    old = f'<Unknown index="{unknown.get("index")}" dependencies="{unknown.get("dependencies")}"/>'
    xml = _variant(tmp_path, model.xml, old, old.replace(f'dependencies="{unknown.get("dependencies")}"',
                                                         f'dependencies="{calculated[0]}"'))
    message = _build_fails(tmp_path, model, xml)
    assert f"the dependencies of index {unknown.get('index')} name {calculated[0]} (" in message


def test_source_files_or_index_comments_in_the_repository_xml_fail_the_build(tmp_path):
    model = MODELS[0]
    text = model.xml.read_text()
    first_variable = text.index("<ScalarVariable")
    commented = tmp_path / "commented.xml"
    commented.write_text(text[:first_variable] + "<!-- index 1 -->\n    " + text[first_variable:])
    assert "no <!-- index N --> comments" in _build_fails(tmp_path, model, commented)
    listed = tmp_path / "listed.xml"
    listed.write_text(fmu_build.packaged_description(text.encode(), ["a.c"]).decode())
    assert "lists SourceFiles; remove them" in _build_fails(tmp_path, model, listed)


def test_packaged_description_adds_the_source_files_and_nothing_else():
    model = MODELS[0]
    original = model.xml.read_bytes()
    names = ["fmi2_api.c", "model_variables.c"]
    packaged = fmu_build.packaged_description(original, names)
    root = ET.fromstring(packaged)
    for tag in ("ModelExchange", "CoSimulation"):
        assert [f.get("name") for f in root.find(tag).iter("File")] == names
    # without what it added (the list, and the element's end tag) it is the repository's XML
    added = re.compile(rb">\n[ \t]*<SourceFiles>.*?</SourceFiles>\n[ \t]*</(ModelExchange|CoSimulation)>", re.S)
    assert added.subn(b"/>", packaged) == (original, 2)


def test_a_new_file_in_a_source_folder_is_listed_without_an_xml_edit(tmp_path):
    folder = tmp_path / "new_module"
    folder.mkdir()
    (folder / "joint_list.c").write_text("int joint_list_size(void) { return 2; }\n")
    model = dataclasses.replace(MODELS[0], source_dirs=[*MODELS[0].source_dirs, folder])
    names = [p.name for p in model.sources(tmp_path / "gen")]
    assert "joint_list.c" in names and names[-1] == "model_variables.c"
    (folder / "fmu_log.c").write_text("")   # a name of another source folder: sources/ is flat
    with pytest.raises(BuildError, match="fmu_log.c in more than one"):
        model.sources(tmp_path / "gen")


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.identifier)
def test_packaged_xml_lists_every_c_file_of_the_source_folders(model):
    """Counted here from the folders: every C file but SUNDIALS' integrator (binaries only), and the
    generated table; sources/ holds exactly those C files."""
    fmu = DIST / f"{model.identifier}.fmu"
    if not fmu.exists():
        pytest.fail(f"{fmu} missing: run python build.py")
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        shipped = {n[len("sources/"):] for n in z.namelist() if n.startswith("sources/") and n.endswith(".c")}
    in_folders = {p.name for d in model.source_dirs for p in d.glob("*.c")} - {"ode_cvode.c"} | {"model_variables.c"}
    for tag in ("ModelExchange", "CoSimulation"):
        element = root.find(tag)
        if element is not None:
            assert {f.get("name") for f in element.iter("File")} == in_folders
    assert shipped == in_folders
