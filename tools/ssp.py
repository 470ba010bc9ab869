"""Closed loops as SSP 1.0 files: describe one, package it, read it, check it.

A loop is a plant FMU and a controller FMU of this build, described by a `Loop`
(tools/loops.py lists them): its name (the system's, and dist/<name>.ssp), the model
identifiers of the two FMUs, the start values of each (one parameter set named "start"),
the communication step and stop time. Its SystemStructure.ssd is either committed
(`Loop.ssd`, packaged as it is: fmu_src/loops/CartPoleLoop.ssd) or generated from the
description and the FMUs' model descriptions (`system_structure`): every input and output a
connector, a connection for every output of one FMU that is an input of the other by the
same name, the start values as parameter bindings, the step in the annotations of
libcosim (OSP) and OMSimulator. The FMUs are build products, so the .ssp is one too:

    build_ssp(loop, dist_dir) -> dist_dir / f"{loop.name}.ssp"

zips the .ssd with dist_dir/<plant>.fmu and dist_dir/<controller>.fmu as resources/,
reproducibly (tools/archive.py), and checks the result with `load_ssp`.
`python tools/ssp.py [dist_dir]` packages every loop of tools/loops.py from a shell.

`load_ssp(path)` reads an .ssp and checks it against the FMUs it holds; anything
wrong raises `SspError` with a message that names the problem: a component whose
FMU is missing from the archive, a connector or parameter that names no variable
of its FMU, a connection between two outputs or two inputs, an input fed twice,
a start value for a variable that cannot take one. Runners then work from the
returned `SystemDescription` rather than from the XML.
"""

from __future__ import annotations

import math
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping
from xml.etree import ElementTree
from xml.sax.saxutils import quoteattr

from archive import read_entries, write_zip

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
TYPES = ("Real", "Integer", "Boolean", "String")


class SspError(ValueError):
    """A system description that cannot be simulated; the message says why."""


@dataclass
class Variable:
    name: str
    value_reference: int
    type: str            # Real | Integer | Boolean | String
    causality: str       # parameter | calculatedParameter | input | output | local | independent
    variability: str
    initial: str | None
    start: object


@dataclass
class Component:
    name: str
    source: str                          # archive member, e.g. resources/CartPole.fmu
    fmu: Path                            # the FMU, extracted from the archive
    model_identifier: str
    guid: str
    variables: dict[str, Variable]
    connectors: dict[str, str]           # connector name -> kind (input | output | parameter ...)
    start_values: dict[str, object]      # from its parameter bindings, in file order
    feedthrough: dict[str, set[str]]     # output -> the inputs it depends on directly
    parameter_sets: list[str] = field(default_factory=list)   # names of its parameter sets, in file order


@dataclass
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    type: str

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class SystemDescription:
    name: str
    path: Path
    components: dict[str, Component]
    connections: list[Connection]
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None       # from the OSP FixedStepAlgorithm annotation
    oms_step_size: float | None = None   # from OMSimulator's FixedStepMaster annotation of the system
    workdir: Path | None = field(default=None, repr=False)

    def component_with_model(self, model_identifier: str) -> Component:
        found = [c for c in self.components.values() if c.model_identifier == model_identifier]
        if len(found) != 1:
            raise SspError(f"{self.path.name}: expected one component of model {model_identifier}, found {len(found)}")
        return found[0]

    def variable(self, qualified: str) -> tuple[Component, Variable]:
        """'plant.q2' -> (component, variable); SspError when either does not exist."""
        element, dot, name = qualified.partition(".")
        if not dot or not name:
            raise SspError(f"'{qualified}': expected component.variable, e.g. plant.q2")
        if element not in self.components:
            raise SspError(f"'{qualified}': no component named '{element}' "
                           f"(components: {', '.join(self.components)})")
        component = self.components[element]
        if name not in component.variables:
            raise SspError(f"'{qualified}': {Path(component.source).name} has no variable named '{name}'")
        return component, component.variables[name]

    def start_value(self, qualified: str, value) -> tuple[Component, Variable, object]:
        """Check that `value` may be a start value of `qualified`; returns it converted,
        with the variable it goes to: a state's start value goes to the state's start
        parameter `<state>_start` when the FMU has one (before initialization the two are
        one value), so that every engine applies it as a parameter, in any order with
        the SSP's own binding of that parameter."""
        component, variable = self.variable(qualified)
        check_settable(component, variable, f"start value {qualified}")
        alias = component.variables.get(f"{variable.name}_start")
        if (variable.causality not in ("parameter", "input") and alias is not None
                and alias.causality == "parameter" and alias.type == variable.type):
            variable = alias
        return component, variable, convert(value, variable, f"start value {qualified}")

    def fixed_grid(self, stop_time: float | None, step: float | None, engine: str) -> tuple[float, float, int]:
        """(stop time, step, number of steps) of a fixed-step run from time 0 on `engine`: the
        SSP's defaults where None is given; ValueError when there are none, the SSP starts
        elsewhere, or the stop time is not a whole number of steps."""
        stop_time = self.stop_time if stop_time is None else float(stop_time)
        step = self.step_size if step is None else float(step)
        if stop_time is None or step is None:
            raise ValueError(f"{self.path.name} gives no default stop time or step: pass them")
        if self.start_time != 0.0:
            raise ValueError(f"{engine} runner: only start time 0 is supported")
        steps = int(round(stop_time / step))
        if abs(steps * step - stop_time) > 1e-9 * max(1.0, stop_time):
            raise ValueError(f"stop time {stop_time} is not a whole number of steps of {step}")
        return stop_time, step, steps

    def close(self) -> None:
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None


def result_dtype(description: SystemDescription):
    """The layout of the runners' results: time, then component.connector for every
    declared connector, in SSP order (Real float64, Integer int32, Boolean bool)."""
    import numpy as np

    kinds = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_, "String": object}
    fields = [("time", np.float64)]
    for component in description.components.values():
        for name in component.connectors:
            fields.append((f"{component.name}.{name}", kinds[component.variables[name].type]))
    return np.dtype(fields)


# ---- describing and building -------------------------------------------------------

@dataclass(frozen=True)
class Loop:
    """A closed loop of two FMUs of the build, as a small description."""
    name: str                        # the system's name and the archive's: dist/<name>.ssp
    plant: str                       # model identifier: dist/<plant>.fmu, component "plant"
    controller: str                  # model identifier: dist/<controller>.fmu, component "controller"
    # start values, parameter set "start" of each component: {"plant": {"q2_start": 3.14...}, ...}
    start: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    step: float = 0.01               # communication step [s] (OSP and OMSimulator annotations)
    stop_time: float = 10.0
    description: str = ""
    ssd: Path | None = None          # a committed SystemStructure.ssd to package as it is; None: generated

    @property
    def archive(self) -> str:
        return f"{self.name}.ssp"

    def resources(self) -> dict[str, str]:
        """The FMUs the loop is made of: archive member -> file name in dist/."""
        return {f"resources/{identifier}.fmu": f"{identifier}.fmu" for identifier in (self.plant, self.controller)}

    def inputs(self, dist_dir: Path | str) -> list[Path]:
        """The files the .ssp is made from."""
        return [*([self.ssd] if self.ssd else []), *(Path(dist_dir) / f for f in self.resources().values())]


def system_structure(loop: Loop, dist_dir: Path | str) -> bytes:
    """The SystemStructure.ssd of `loop`, generated from its description and the model
    descriptions of its FMUs in dist_dir (see the module's docstring)."""
    from fmpy import read_model_description

    dist = Path(dist_dir)
    md = {role: read_model_description(str(dist / f"{identifier}.fmu"), validate=False)
          for role, identifier in (("plant", loop.plant), ("controller", loop.controller))}
    signals = {role: {v.name: v for v in d.modelVariables if v.causality in ("input", "output")}
               for role, d in md.items()}
    units = {role: {v.name: v.unit or (v.declaredType.unit if v.declaredType is not None else None)
                    for v in d.modelVariables} for role, d in md.items()}

    def connector(role: str, v) -> str:
        unit, kind = units[role][v.name], v.type
        if kind not in TYPES:
            raise SspError(f"loop {loop.name}: {role}.{v.name} is of type {kind}; SSP connectors here are "
                           f"{', '.join(TYPES)}")
        return (f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                f'<ssc:{kind}{"" if not unit or kind != "Real" else f" unit={quoteattr(unit)}"}/></ssd:Connector>')

    def parameter(role: str, name: str, value) -> str:
        variables = {v.name: v for v in md[role].modelVariables}
        if name not in variables:
            raise SspError(f"loop {loop.name}: start value {role}.{name} names no variable of "
                           f"{getattr(loop, role)}.fmu")
        v, unit = variables[name], units[role][name]
        text = (("true" if value else "false") if v.type == "Boolean" else
                repr(float(value)) if v.type == "Real" else str(int(value)) if v.type == "Integer" else str(value))
        unit_attribute = f" unit={quoteattr(unit)}" if unit and v.type == "Real" else ""
        return (f'                  <ssv:Parameter name={quoteattr(name)}><ssv:{v.type} value={quoteattr(text)}'
                f'{unit_attribute}/></ssv:Parameter>')

    def component(role: str, identifier: str) -> list[str]:
        # read the loop from the plant's state: plant outputs, controller inputs, controller outputs,
        # plant inputs (so the result columns of the runners come in that order)
        kinds = ("output", "input") if role == "plant" else ("input", "output")
        lines = [f'      <ssd:Component name="{role}" type="application/x-fmu-sharedlibrary" '
                 f'source="resources/{identifier}.fmu">', "        <ssd:Connectors>"]
        lines += [connector(role, v) for kind in kinds for v in signals[role].values() if v.causality == kind]
        lines.append("        </ssd:Connectors>")
        values = loop.start.get(role, {})
        if values:
            lines += ["        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                      "            <ssd:ParameterValues>",
                      # one name for both sets: Ecos applies a parameter set only when asked for it by name
                      '              <ssv:ParameterSet version="1.0" name="start">', "                <ssv:Parameters>",
                      *(parameter(role, name, value) for name, value in values.items()),
                      "                </ssv:Parameters>", "              </ssv:ParameterSet>",
                      "            </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
                      "        </ssd:ParameterBindings>"]
        return lines + ["      </ssd:Component>"]

    unknown = sorted(set(loop.start) - {"plant", "controller"})
    if unknown:
        raise SspError(f"loop {loop.name}: start values for {', '.join(unknown)}: the components are plant and "
                       "controller")
    # connections by equal names: an output of one component that is an input of the other
    connections = [(a, b, name) for a, b in (("plant", "controller"), ("controller", "plant"))
                   for name, v in signals[a].items()
                   if v.causality == "output" and getattr(signals[b].get(name), "causality", None) == "input"]
    if not connections:
        raise SspError(f"loop {loop.name}: {loop.plant} and {loop.controller} share no signal name "
                       "(an output of one that is an input of the other)")
    step = repr(float(loop.step))
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f"<!-- The closed loop {loop.name}, generated by tools/ssp.py (system_structure) from its description "
             "in tools/loops.py and the model descriptions of its FMUs. -->",
             f'<ssd:SystemStructureDescription version="1.0" name={quoteattr(loop.name)}',
             *(f'    xmlns:{prefix}="{uri}"' for prefix, uri in NS.items()) ]
    lines[-1] += ">"
    lines += [f"  <ssd:System name={quoteattr(loop.name)}"
              f"{f' description={quoteattr(loop.description)}' if loop.description else ''}>",
              "    <ssd:Elements>",
              *component("plant", loop.plant), *component("controller", loop.controller),
              "    </ssd:Elements>", "    <ssd:Connections>",
              *(f'      <ssd:Connection startElement="{a}" startConnector={quoteattr(n)} endElement="{b}" '
                f'endConnector={quoteattr(n)}/>' for a, b, n in connections),
              "    </ssd:Connections>",
              # OMSimulator's SSD importer requires a master algorithm on the system
              "    <ssd:Annotations>", '      <ssc:Annotation type="org.openmodelica">', "        <oms:Annotations>",
              "          <oms:SimulationInformation>",
              f'            <oms:FixedStepMaster description="oms-ma" stepSize="{step}"/>',
              "          </oms:SimulationInformation>", "        </oms:Annotations>", "      </ssc:Annotation>",
              "    </ssd:Annotations>", "  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{float(loop.stop_time)!r}">',
              "    <ssd:Annotations>", '      <ssc:Annotation type="com.opensimulationplatform">',
              "        <osp:Algorithm>", f'          <osp:FixedStepAlgorithm baseStepSize="{step}"/>',
              "        </osp:Algorithm>", "      </ssc:Annotation>", "    </ssd:Annotations>",
              "  </ssd:DefaultExperiment>", "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines).encode()


def build_ssp(loop: Loop, dist_dir: Path | str) -> Path:
    """Pack the loop's SystemStructure.ssd (committed or generated) with its FMUs in dist_dir
    into dist_dir/<name>.ssp, check it with load_ssp and return its path. The archive is
    byte-for-byte reproducible from its inputs."""
    dist = Path(dist_dir)
    resources = loop.resources()
    missing = [f for f in resources.values() if not (dist / f).is_file()]
    if missing:
        raise SspError(f"cannot build {loop.archive}: {', '.join(str(dist / f) for f in missing)} not found "
                       "(run build.py first)")
    ssd = Path(loop.ssd).read_bytes() if loop.ssd else system_structure(loop, dist)
    entries = [("SystemStructure.ssd", ssd)]
    entries += [(member, (dist / f).read_bytes()) for member, f in resources.items()]
    out = dist / loop.archive
    tmp = write_zip(out.with_name(out.name + ".check"), entries)
    try:
        load_ssp(tmp).close()
        _check_components(loop, tmp)
    except Exception:
        tmp.unlink()
        raise
    tmp.replace(out)
    return out


def _check_components(loop: Loop, path: Path) -> None:
    """A committed .ssd must name the loop's FMUs: plant and controller."""
    with zipfile.ZipFile(path) as z:
        system = ElementTree.fromstring(z.read("SystemStructure.ssd")).find("ssd:System", NS)
    sources = {e.get("name"): e.get("source") for e in system.findall("ssd:Elements/ssd:Component", NS)}
    wanted = {"plant": f"resources/{loop.plant}.fmu", "controller": f"resources/{loop.controller}.fmu"}
    if sources != wanted:
        raise SspError(f"{loop.archive}: the system's components are {sources}, the loop's {wanted}")


def rewrite_ssp(ssp: Path | str, out: Path | str, edit=None, drop: tuple[str, ...] = ()) -> Path:
    """A copy of `ssp` with SystemStructure.ssd replaced by edit(text) and the members
    in `drop` left out: for tests and experiments (other values, broken descriptions)."""
    entries = []
    for member, data in read_entries(ssp):
        if member in drop:
            continue
        if member == "SystemStructure.ssd" and edit is not None:
            data = edit(data.decode()).encode()
        entries.append((member, data))
    return write_zip(out, entries)


# ---- reading and checking ------------------------------------------------------------

def load_ssp(path: Path | str, workdir: Path | str | None = None) -> SystemDescription:
    """Read and check an .ssp. Its FMUs are extracted to workdir (a new temporary
    folder if None; SystemDescription.close() removes that one)."""
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise SspError(f"{path}: no such SSP file")
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise SspError(f"{path}: not an SSP (not a zip archive)")
    with archive:
        members = set(archive.namelist())
        if "SystemStructure.ssd" not in members:
            raise SspError(f"{path.name}: has no SystemStructure.ssd")
        ssd_bytes = archive.read("SystemStructure.ssd")
        root = _parse_and_validate(ssd_bytes, path)
        system = root.find("ssd:System", NS)

        own_workdir = workdir is None
        work = Path(tempfile.mkdtemp(prefix="ssp_")) if own_workdir else Path(workdir)
        try:
            components = {}
            for element in system.findall("ssd:Elements/*", NS):
                tag = element.tag.split("}")[1]
                if tag != "Component":
                    raise SspError(f"{path.name}: element <{tag} name='{element.get('name')}'> is not supported "
                                   "(only FMU components, no nested systems)")
                name, source = element.get("name"), element.get("source")
                if name in components:
                    raise SspError(f"{path.name}: two components named '{name}'")
                if source not in members:
                    raise SspError(f"{path.name}: component '{name}': its FMU {source} is missing from the SSP "
                                   f"(the archive holds {', '.join(sorted(members))})")
                fmu = work / name / Path(source).name
                fmu.parent.mkdir(parents=True, exist_ok=True)
                fmu.write_bytes(archive.read(source))
                try:
                    md = read_model_description(str(fmu), validate=False)
                except Exception as e:
                    raise SspError(f"{path.name}: component '{name}': {source} is not a readable FMU: {e}")
                if md.coSimulation is None:
                    raise SspError(f"{path.name}: component '{name}': {source} does not support Co-Simulation")
                components[name] = _component(path, element, name, source, fmu, md, archive, members)
            if not components:
                raise SspError(f"{path.name}: the system has no components")
            connections = _connections(path, system, components)
        except Exception:
            if own_workdir:
                shutil.rmtree(work, ignore_errors=True)
            raise

    description = SystemDescription(name=system.get("name"), path=path, components=components,
                                     connections=connections, workdir=work if own_workdir else None)
    experiment = root.find("ssd:DefaultExperiment", NS)
    if experiment is not None:
        description.start_time = float(experiment.get("startTime", 0.0))
        if experiment.get("stopTime") is not None:
            description.stop_time = float(experiment.get("stopTime"))
        fixed = experiment.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", NS)
        if fixed is not None:
            description.step_size = float(fixed.get("baseStepSize"))
    oms = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/"
                      "oms:SimulationInformation/oms:FixedStepMaster", NS)
    if oms is not None:
        try:
            description.oms_step_size = float(oms.get("stepSize"))
        except (TypeError, ValueError):
            raise SspError(f"{path.name}: OMSimulator's FixedStepMaster annotation has no valid stepSize "
                           f"({oms.get('stepSize')!r})") from None
        if description.step_size is not None and description.oms_step_size != description.step_size:
            raise SspError(f"{path.name}: the step of OMSimulator's annotation ({description.oms_step_size} s) "
                           f"differs from the OSP annotation's ({description.step_size} s)")
    return description


def _parse_and_validate(data: bytes, path: Path):
    try:
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError as e:
        raise SspError(f"{path.name}: SystemStructure.ssd is not well-formed XML: {e}")
    # the SSP 1.0 schema, as shipped by FMPy
    from lxml import etree
    from fmpy.ssp import ssd as fmpy_ssd
    schema = etree.XMLSchema(file=str(Path(fmpy_ssd.__file__).parent / "schema" / "SystemStructureDescription.xsd"))
    tree = etree.fromstring(data)
    if not schema.validate(tree):
        errors = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
        raise SspError(f"{path.name}: SystemStructure.ssd does not follow the SSP 1.0 schema: {errors}")
    if root.find("ssd:System", NS) is None:
        raise SspError(f"{path.name}: SystemStructure.ssd has no <ssd:System>")
    return root


def _component(path, element, name, source, fmu, md, archive, members) -> Component:
    where = f"{path.name}: component '{name}' ({Path(source).name})"
    variables = {v.name: Variable(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start)
                 for v in md.modelVariables}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    feedthrough = {}
    for unknown in md.outputs:
        deps = unknown.dependencies
        feedthrough[unknown.variable.name] = (set(inputs) if deps is None
                                              else {d.name for d in deps if d.name in inputs})

    connectors = {}
    for c in element.findall("ssd:Connectors/ssd:Connector", NS):
        cname, kind = c.get("name"), c.get("kind")
        if cname not in variables:
            raise SspError(f"{where}: connector '{cname}' names no variable of the FMU")
        v = variables[cname]
        if kind in ("input", "output", "parameter", "calculatedParameter") and v.causality != kind:
            raise SspError(f"{where}: connector '{cname}' is declared kind='{kind}' but the FMU variable "
                           f"has causality '{v.causality}'")
        declared = next((t for t in TYPES if c.find(f"ssc:{t}", NS) is not None), None)
        if declared is not None and declared != v.type:
            raise SspError(f"{where}: connector '{cname}' is declared {declared} but the FMU variable is {v.type}")
        connectors[cname] = kind

    component = Component(name=name, source=source, fmu=fmu, model_identifier=md.coSimulation.modelIdentifier,
                          guid=md.guid, variables=variables, connectors=connectors, start_values={},
                          feedthrough=feedthrough)

    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise SspError(f"{where}: parameter mappings are not supported")
        prefix = binding.get("prefix", "")
        sets = binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
        if binding.get("source") is not None:
            ssv = binding.get("source")
            if ssv not in members:
                raise SspError(f"{where}: parameter binding source {ssv} is missing from the SSP")
            sets.append(ElementTree.fromstring(archive.read(ssv)))
        for parameter_set in sets:
            component.parameter_sets.append(parameter_set.get("name"))
            for p in parameter_set.findall("ssv:Parameters/ssv:Parameter", NS):
                pname = p.get("name")
                if prefix and pname.startswith(prefix):
                    pname = pname[len(prefix):]
                if pname not in variables:
                    raise SspError(f"{where}: parameter binding sets '{pname}', which names no variable of the FMU")
                v = variables[pname]
                check_settable(component, v, f"{path.name}: parameter binding {name}.{pname}")
                entry = next(((t, p.find(f"ssv:{t}", NS)) for t in TYPES if p.find(f"ssv:{t}", NS) is not None),
                             (None, None))
                if entry[0] is None:
                    raise SspError(f"{where}: parameter binding {pname} has no Real/Integer/Boolean/String value")
                if entry[0] != v.type:
                    raise SspError(f"{where}: parameter binding {pname} is given as {entry[0]} but the FMU "
                                   f"variable is {v.type}")
                component.start_values[pname] = convert(entry[1].get("value"), v,
                                                        f"{path.name}: parameter binding {name}.{pname}")
    return component


def _connections(path, system, components) -> list[Connection]:
    connections = []
    fed = {}
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        ends = []
        for side in ("start", "end"):
            element, connector = c.get(f"{side}Element"), c.get(f"{side}Connector")
            label = f"{element}.{connector}" if element else connector
            if element is None:
                raise SspError(f"{path.name}: connection {side} {label}: connections to the system's own "
                               "connectors are not supported")
            if element not in components:
                raise SspError(f"{path.name}: connection {side} {label}: no component named '{element}' "
                               f"(components: {', '.join(components)})")
            comp = components[element]
            if connector not in comp.variables:
                raise SspError(f"{path.name}: connection {side} {label}: {Path(comp.source).name} has no "
                               f"variable named '{connector}'")
            if connector not in comp.connectors:
                raise SspError(f"{path.name}: connection {side} {label}: '{connector}' is not declared as a "
                               f"connector of component '{element}'")
            ends.append(comp.variables[connector])
        start, end = ends
        text = (f"{c.get('startElement')}.{c.get('startConnector')} -> "
                f"{c.get('endElement')}.{c.get('endConnector')}")
        if start.causality != "output" or end.causality != "input":
            raise SspError(f"{path.name}: connection {text}: causality mismatch, {start.causality} -> "
                           f"{end.causality} (a connection must go from an output to an input)")
        if start.type != end.type:
            raise SspError(f"{path.name}: connection {text}: type mismatch, {start.type} -> {end.type}")
        if c.find("ssc:LinearTransformation", NS) is not None or c.find("ssd:LinearTransformation", NS) is not None:
            raise SspError(f"{path.name}: connection {text}: transformations are not supported")
        key = (c.get("endElement"), c.get("endConnector"))
        if key in fed:
            raise SspError(f"{path.name}: input {key[0]}.{key[1]} is fed by two connections: {fed[key]} and {text}")
        fed[key] = text
        connections.append(Connection(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                                      c.get("endConnector"), start.type))
    return connections


def check_settable(component: Component, variable: Variable, what: str) -> None:
    """FMI 2.0: before initialization, start values go to inputs, (non-calculated)
    parameters and variables with initial exact or approx (e.g. the plant's states)."""
    ok = variable.variability != "constant" and (
        variable.causality in ("input", "parameter") or variable.initial in ("exact", "approx"))
    if not ok:
        raise SspError(f"{what}: {component.name}.{variable.name} (causality {variable.causality}, "
                       f"initial {variable.initial or 'unspecified'}) cannot be given a start value")


def convert(value, variable: Variable, what: str):
    try:
        if variable.type == "Real":
            result = float(value)
        elif variable.type == "Integer":
            result = int(value)
        elif variable.type == "Boolean":
            result = value if isinstance(value, bool) else str(value).strip().lower() in ("true", "1")
        else:
            result = str(value)
    except (TypeError, ValueError):
        raise SspError(f"{what}: '{value}' is not a valid {variable.type} value")
    if variable.type == "Real" and variable.causality == "input" and not math.isfinite(result):
        raise SspError(f"{what}: {value} is not finite")
    return result


def main(argv: list[str] | None = None) -> int:
    import loops

    argv = sys.argv[1:] if argv is None else argv
    dist = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "dist"
    try:
        for loop in loops.LOOPS:
            print(f"[ssp] wrote {build_ssp(loop, dist)}")
    except SspError as e:
        print(f"[ssp] error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
