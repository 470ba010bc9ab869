"""SSP 1.0 files of closed loops: read one, check it against the FMUs it holds.

`load_ssp(path)` reads an .ssp and checks it against the FMUs it holds; anything
wrong raises `SspError` with a message that names the problem: a component whose
FMU is missing from the archive, a connector or parameter that names no variable
of its FMU, a connection between two outputs or two inputs, an input fed twice,
a start value for a variable that cannot take one. Runners (examples/cosim.py and
examples/engines/) then work from the returned `SystemDescription` rather than from the XML.
cartpole_fmu/ssp_writer.py writes the files (and checks each with `load_ssp`).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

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
