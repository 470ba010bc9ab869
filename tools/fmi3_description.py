"""The FMI 3.0 model description and build description of a model, generated from its
FMI 2.0 modelDescription.xml, so that names, units, start values and structure are typed once.

The FMI 2.0 XML stays the one source of truth. This module translates it:

- ``ScalarVariable`` + ``Real``/``Integer``/``Boolean``/``Enumeration`` become
  ``Float64``/``Int32``/``Boolean``/``Enumeration`` (read with fmi3GetInt64), and an FMI 2.0
  ``SimpleType`` with an ``Enumeration`` becomes an ``EnumerationType``;
- value references: FMI 3.0 wants them unique over all types, FMI 2.0 numbers each type
  from 0. The FMI 3.0 value reference of a variable is its position in the C variable table
  (tools/codegen.py sorts it by type, then FMI 2.0 value reference): Real vr k keeps k,
  Integer vr k becomes n_real + k, Boolean vr k becomes n_real + n_integer + k. The
  independent variable ``time``, which FMI 3.0 requires, gets the next one (the number of
  variables). fmu_src/fmi3/fmi3_api.c follows the same rule;
- ``derivative`` (an index in FMI 2.0) and the ModelStructure ``dependencies`` (indices) become
  value references; ``Outputs/Unknown`` becomes ``Output``, ``Derivatives/Unknown``
  ``ContinuousStateDerivative``, ``InitialUnknowns/Unknown`` ``InitialUnknown``;
- capability flags get their FMI 3.0 names; ``providesAdjointDerivatives`` follows
  ``providesDirectionalDerivative`` (the FMI 3.0 layer computes adjoints from the same tangents),
  Co-Simulation gets ``hasEventMode="true"`` (the FMI 3.0 layer supports event mode);
- the instantiation token is the FMI 2.0 GUID, so an FMU state saved by one version of the
  FMU restores in the other;
- ``generationDateAndTime``, which the FMI 2.0 XML of the repository leaves to packaging, is
  stamped as for FMI 2.0 (tools/provenance.py: the last commit's date).

Anything the translation does not know (an attribute, a TypeDefinition, a String variable) is
refused with ModelDescriptionError rather than dropped silently.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import codegen
import provenance

FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "Enumeration": "Enumeration"}

ROOT_ATTRIBUTES = ["modelName", "description", "author", "version", "copyright", "license", "generationTool",
                   "generationDateAndTime", "variableNamingConvention"]
# FMI 2.0 interface attribute -> FMI 3.0 name (None: no FMI 3.0 counterpart, dropped on purpose)
COMMON_FLAGS = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "canNotUseMemoryManagementFunctions": None,  # FMI 3.0 has no memory callbacks
}
ME_FLAGS = {"completedIntegratorStepNotNeeded": None}  # becomes needsCompletedIntegratorStep, below
CS_FLAGS = {
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canInterpolateInputs": None,        # FMI 3.0 has no input derivatives
    "canRunAsynchronuously": None,       # nor asynchronous steps
}
VARIABLE_ATTRIBUTES = ["name", "valueReference", "description", "causality", "variability",
                       "canHandleMultipleSetPerTimeInstant", "initial"]
TYPE_ATTRIBUTES = ["quantity", "unit", "displayUnit", "relativeQuantity", "unbounded", "min", "max", "nominal",
                   "start", "derivative", "reinit", "declaredType"]


class ModelDescriptionError(codegen.ModelDescriptionError):
    """The FMI 2.0 XML has something this translation does not handle."""


def value_references(model: codegen.Model) -> dict[str, int]:
    """FMI 3.0 value reference by variable name (see the module docstring), `time` included."""
    table = sorted(model.variables, key=lambda v: (codegen.TYPES.index(v.type), v.vr))
    refs = {v.name: k for k, v in enumerate(table)}
    refs["time"] = len(table)
    return refs


def _check_known(element: ET.Element, known, where: str) -> None:
    unknown = sorted(set(element.attrib) - set(known))
    if unknown:
        raise ModelDescriptionError(f"{where}: attributes {unknown} have no FMI 3.0 translation here")


def _interface(element: ET.Element, flags: dict, tag: str) -> ET.Element:
    _check_known(element, [*flags, "modelIdentifier"], tag)
    out = ET.Element(tag)
    for name, value in element.attrib.items():
        if flags.get(name):
            out.set(flags[name], value)
    if "providesDirectionalDerivatives" in out.attrib:
        out.set("providesAdjointDerivatives", out.get("providesDirectionalDerivatives"))
    return out


def _variable(sv: ET.Element, refs: dict[str, int], by_index: list[str]) -> ET.Element:
    _check_known(sv, VARIABLE_ATTRIBUTES, f"variable {sv.get('name')}")
    typed = [child for child in sv if child.tag in FMI3_TYPE]
    if len(typed) != 1 or len(sv) != 1:
        raise ModelDescriptionError(f"variable {sv.get('name')}: only one Real, Integer, Enumeration or Boolean "
                                    "element is translated (no String, annotations)")
    kind = typed[0]
    _check_known(kind, TYPE_ATTRIBUTES, f"variable {sv.get('name')}")
    out = ET.Element(FMI3_TYPE[kind.tag])
    for name in VARIABLE_ATTRIBUTES:
        if name in sv.attrib:
            out.set(name, str(refs[sv.get("name")]) if name == "valueReference" else sv.get(name))
    for name in TYPE_ATTRIBUTES:
        if name in kind.attrib:
            value = kind.get(name)
            if name == "derivative":
                value = str(refs[by_index[int(value) - 1]])
            out.set(name, value)
    return out


def _type_definitions(types2: ET.Element) -> ET.Element:
    """FMI 2.0 SimpleTypes to FMI 3.0 type definitions: Enumerations only."""
    out = ET.Element("TypeDefinitions")
    for simple in types2:
        enumeration = simple.find("Enumeration")
        if simple.tag != "SimpleType" or enumeration is None or len(simple) != 1:
            raise ModelDescriptionError(f"TypeDefinitions: {simple.tag} {simple.get('name')} is not translated "
                                        "(Enumerations only)")
        _check_known(simple, ["name", "description"], f"SimpleType {simple.get('name')}")
        _check_known(enumeration, ["quantity"], f"SimpleType {simple.get('name')}")
        element = ET.SubElement(out, "EnumerationType", **simple.attrib, **enumeration.attrib)
        for item in enumeration.findall("Item"):
            _check_known(item, ["name", "value", "description"], f"SimpleType {simple.get('name')} item")
            ET.SubElement(element, "Item", **item.attrib)
    return out


def _unknowns(parent: ET.Element | None, tag: str, refs: dict[str, int], by_index: list[str]) -> list[ET.Element]:
    elements = []
    for unknown in [] if parent is None else parent.findall("Unknown"):
        _check_known(unknown, ["index", "dependencies", "dependenciesKind"], f"ModelStructure {tag}")
        out = ET.Element(tag, valueReference=str(refs[by_index[int(unknown.get("index")) - 1]]))
        if unknown.get("dependencies") is not None:
            out.set("dependencies", " ".join(str(refs[by_index[int(i) - 1]])
                                             for i in unknown.get("dependencies").split()))
        if unknown.get("dependenciesKind") is not None:
            # FMI 2.0 "dependent", "constant", "fixed", "tunable", "discrete" keep their meaning
            out.set("dependenciesKind", unknown.get("dependenciesKind"))
        elements.append(out)
    return elements


def model_description(fmi2_xml: Path) -> str:
    """The FMI 3.0 modelDescription.xml (text) of the model whose FMI 2.0 XML is fmi2_xml."""
    model = codegen.parse(fmi2_xml)
    root2 = ET.parse(fmi2_xml).getroot()
    refs = value_references(model)
    variables2 = root2.find("ModelVariables").findall("ScalarVariable")
    by_index = [sv.get("name") for sv in variables2]

    root = ET.Element("fmiModelDescription", fmiVersion="3.0")
    root.set("modelName", root2.get("modelName"))
    root.set("instantiationToken", root2.get("guid"))
    stamped = {"generationTool": provenance.GENERATION_TOOL, "generationDateAndTime": provenance.generation_date()}
    for name in ROOT_ATTRIBUTES[1:]:
        value = root2.get(name, stamped.get(name))
        if value is not None:
            root.set(name, value)

    me, cs = root2.find("ModelExchange"), root2.find("CoSimulation")
    if me is not None:
        out = _interface(me, {**COMMON_FLAGS, **ME_FLAGS}, "ModelExchange")
        out.set("needsCompletedIntegratorStep",
                "false" if me.get("completedIntegratorStepNotNeeded") == "true" else "true")
        root.append(out)
    if cs is not None:
        out = _interface(cs, {**COMMON_FLAGS, **CS_FLAGS}, "CoSimulation")
        out.set("hasEventMode", "true")
        root.append(out)

    for tag in ("UnitDefinitions", "TypeDefinitions", "LogCategories", "DefaultExperiment"):
        element = root2.find(tag)
        if element is None:
            continue
        root.append(_type_definitions(element) if tag == "TypeDefinitions" else element)  # the others: same schema

    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name="time", valueReference=str(refs["time"]), causality="independent",
                  variability="continuous", description="Simulation time")
    for sv in variables2:
        variables.append(_variable(sv, refs, by_index))

    structure2 = root2.find("ModelStructure")
    structure = ET.SubElement(root, "ModelStructure")
    for tag2, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                      ("InitialUnknowns", "InitialUnknown")):
        structure.extend(_unknowns(structure2.find(tag2), tag, refs, by_index))

    root.insert(0, ET.Comment(f" Generated from the FMI 2.0 modelDescription.xml of {model.identifier} "
                              "by tools/fmi3_description.py. Do not edit. "))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description(identifier: str, source_files: list[str], description: str | None = None) -> str:
    """sources/buildDescription.xml: one C99 source file set, the sources folder as include path."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    root.append(ET.Comment(" Generated by tools/fmi3_description.py. The FMI 3.0 headers come from the importer. "))
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    if description:
        config.set("description", description)
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in source_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(files, "IncludeDirectory", name=".")
    ET.SubElement(config, "Library", name="m", external="true",
                  description="the C math library, on platforms where it is separate from libc")
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
