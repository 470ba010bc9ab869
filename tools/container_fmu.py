"""Each closed loop as one Co-Simulation FMU: dist/<loop>.fmu, built from dist/<loop>.ssp with the
container of fmu-manipulation-toolbox (requirements.txt), for importers that take one FMU, not an SSP.

The toolbox's `fmucontainer` wraps several FMUs in one FMI 2.0 Co-Simulation FMU whose binary is
its own prebuilt runtime: it instantiates the embedded FMUs, moves the values of the links at
every communication point and steps them all over the container's fixed step (its parallel mode:
every FMU steps from the values of the previous point, the Jacobi coupling of libcosim and of
`examples/cosim.py --coupling jacobi`). What to wrap and how is a description (JSON here),
which `assembly` writes from the SSP as loaded by cartpole_fmu/ssp.py, so every loop of cartpole_fmu/loops.py
gets its container with nothing written by hand:

- the embedded FMUs are the SSP's own resources, named after their components (plant.fmu,
  controller.fmu: the container's messages and local variables say plant.q1, controller.tau1);
- a link for every connection of the SSP;
- outputs: the plant's continuous states (its <Derivatives>) and every output of the controller
  (in its order: the force tau1 first), under their own names; the plant's other outputs (E, the
  tips) are dropped by name (the toolbox's "drop" rule), which also keeps its build warning-free;
- parameters: every parameter the SSP binds, with the SSP's value as the container's start value
  (the toolbox's own SSP import drops them). A name bound to both FMUs with one value (m1, l, g
  ...: the plant and the plant the controller is designed for) is one parameter of the container
  that sets both; a name bound to one FMU only (q2_start, u_max) or to both with different values
  is its component's, `plant.X` / `controller.X` in the second case;
- the step is the SSP's (its OSP annotation), the default experiment its stop time.

The toolbox stamps the clock's date, a random GUID, the user's name and a license of its own
("Proprietary") into the model description and the clock's date on every archive member;
`reproducible` replaces them (the date of tools/provenance.py, a GUID derived from the rest of
the archive, no author or license: the embedded FMUs declare none), writes the description of
the SSP's system, adds the license of the toolbox's runtime (BSD-2-Clause), and packs the archive with
cartpole_fmu/archive.py, so two builds of the same SSP give the same bytes. It also gives the container's
variables the units of what they carry (the toolbox copies none) and declares its outputs
`initial="calculated"`: their values come from the embedded FMUs at initialization, not from the
start values the toolbox copies from the plant's XML (q2 = 0.1).

    build_container(loop, dist_dir, work_dir) -> dist_dir / f"{loop.name}.fmu"

builds it, or leaves it as it is when it was built from the same SSP by the same code.

What the runtime logs at instantiation (an error-level "Solver configure....", two warnings) is
explained in docs/container.md.
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
import shutil
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree
from zipfile import ZipFile

import provenance
from cartpole_fmu.archive import read_entries, write_zip
from buildconfig import BuildError
from cartpole_fmu.ssp import NS, SystemDescription, load_ssp

TOOLBOX = "fmu_manipulation_toolbox"
# the build-time message of the toolbox about any closed loop: each FMU of a loop is initialized
# before the other's outputs are known, as every engine of the SSP does it (the plant's outputs do
# not depend on its inputs, the controller reads the plant's initial state)
KNOWN_LOOP_WARNING = re.compile(r"^Loop of links through the embedded FMU '[^']+': it is initialized without the "
                                r"values its inputs get from the loop\.$")
LICENSE_MEMBER = "documentation/licenses/fmu-manipulation-toolbox-LICENSE.txt"


def toolbox_version() -> str:
    """The installed toolbox's version; BuildError when it is missing."""
    try:
        from fmu_manipulation_toolbox.version import __version__
    except ImportError:
        raise BuildError(f"{TOOLBOX} is not installed: pip install -r requirements.txt "
                         "(the closed loops' container FMUs are built with it)") from None
    return __version__


def text(value) -> str:
    """A start value as the toolbox's description takes it: floats by repr (exact round trip)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def plant_states(description: SystemDescription, plant: str) -> list[str]:
    """The plant's continuous states, in the order of its <Derivatives>."""
    from fmpy import read_model_description

    md = read_model_description(str(description.components[plant].fmu), validate=False)
    return [unknown.variable.derivative.name for unknown in md.derivatives]


def parameters(description: SystemDescription) -> dict[str, list[tuple[str, str, object]]]:
    """Container parameter name -> the (component, variable, value) it sets (see the module's docstring)."""
    by_name: dict[str, list[tuple[str, object]]] = {}
    for component in description.components.values():
        for name, value in component.start_values.items():
            by_name.setdefault(name, []).append((component.name, value))
    exposed = {}
    for name, bound in by_name.items():
        if len(bound) == 1 or all(value == bound[0][1] for _, value in bound):
            exposed[name] = [(component, name, value) for component, value in bound]
        else:
            for component, value in bound:
                exposed[f"{component}.{name}"] = [(component, name, value)]
    return exposed


def assembly(description: SystemDescription, plant: str, controller: str) -> dict:
    """The toolbox's JSON description of the container of the SSP's loop (module docstring)."""
    fmu = {name: f"{name}.fmu" for name in description.components}
    if set(fmu) != {plant, controller}:
        raise BuildError(f"{description.path.name}: a container holds the plant and the controller, the SSP has "
                         f"components {', '.join(description.components)}")
    outputs = [(plant, name) for name in plant_states(description, plant)]
    outputs += [(controller, v.name) for v in description.components[controller].variables.values()
                if v.causality == "output"]
    names = [name for _, name in outputs]
    exposed = parameters(description)
    clash = sorted({n for n in names if names.count(n) > 1} | (set(names) & set(exposed)))
    if clash:
        raise BuildError(f"{description.path.name}: the container would have two variables named {', '.join(clash)}")
    linked = {(c.start_element, c.start_connector) for c in description.connections}
    dropped = [(plant, v.name) for v in description.components[plant].variables.values()
               if v.causality == "output" and (plant, v.name) not in outputs and (plant, v.name) not in linked]
    return {
        "name": f"{description.name}.fmu",
        "step_size": description.step_size,
        "auto_link": False, "auto_input": False, "auto_output": False, "auto_parameter": False, "auto_local": False,
        "fmu": [fmu[plant], fmu[controller]],
        "link": [[fmu[c.start_element], c.start_connector, fmu[c.end_element], c.end_connector]
                 for c in description.connections],
        "output": [[fmu[component], name, name] for component, name in outputs],
        "input": [[exposed_name, fmu[component], name]
                  for exposed_name, targets in exposed.items() for component, name, _ in targets],
        "start": [[fmu[component], name, text(value)]
                  for targets in exposed.values() for component, name, value in targets],
        "drop": [[fmu[component], name] for component, name in dropped],
    }


class _ToolboxLog(logging.Handler):
    """The toolbox's messages during a build: warnings and errors are kept (but the one every
    closed loop gets, KNOWN_LOOP_WARNING), the rest is its progress report."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.problems: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if not KNOWN_LOOP_WARNING.match(message):
            self.problems.append(f"{record.levelname.lower()}: {message}")


def run_toolbox(json_file: Path, work: Path) -> Path:
    """The toolbox's container FMU of `json_file` (FMUs beside it in `work`), in `work`."""
    toolbox_version()
    from fmu_manipulation_toolbox.assembly import Assembly, AssemblyError
    from fmu_manipulation_toolbox.container import FMUContainerError

    logger = logging.getLogger(TOOLBOX)
    handler, level, propagate = _ToolboxLog(), logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING)
    logger.propagate = False
    try:
        made = Assembly(json_file.name, fmu_directory=work)
        made.make_fmu(fmi_version=2)
    except (AssemblyError, FMUContainerError) as e:
        raise BuildError(f"{TOOLBOX} refused {json_file.name}: {getattr(e, 'reason', e)}") from None
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        logger.propagate = propagate
    if handler.problems:
        raise BuildError(f"{TOOLBOX} on {json_file.name}: " + "; ".join(handler.problems))
    return work / json.loads(json_file.read_text())["name"]


def _system_description(ssp: Path) -> str:
    with ZipFile(ssp) as z:
        system = ElementTree.fromstring(z.read("SystemStructure.ssd")).find("ssd:System", NS)
    return system.get("description") or system.get("name")


@dataclass
class Details:
    """What the container's model description says beyond the toolbox's (module docstring)."""
    description: str                             # the SSP system's
    stop_time: float | None                      # the SSP's default experiment
    units: dict[str, str]                        # container variable -> unit of what it carries
    unit_definitions: list[ElementTree.Element]  # <Unit> of the embedded FMUs, by name, first seen

    def key(self) -> bytes:
        units = sorted(self.units.items())
        return f"{self.description}\0{self.stop_time!r}\0{units!r}".encode()


def embedded_units(fmu: Path) -> tuple[dict[str, str], list[ElementTree.Element]]:
    """The FMU's variables' units (Real unit, or its declared type's) and its <Unit> definitions."""
    with ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    declared = {t.get("name"): t.find("Real").get("unit") for t in root.iterfind("TypeDefinitions/SimpleType")
                if t.find("Real") is not None and t.find("Real").get("unit")}
    units = {}
    for variable in root.iterfind("ModelVariables/ScalarVariable"):
        real = variable.find("Real")
        if real is not None and (real.get("unit") or real.get("declaredType") in declared):
            units[variable.get("name")] = real.get("unit") or declared[real.get("declaredType")]
    definitions = list(root.iterfind("UnitDefinitions/Unit"))
    for definition in definitions:
        definition.tail = None   # the embedded XML's indentation
    return units, definitions


def details(description: SystemDescription, data: dict, work: Path) -> Details:
    """The Details of the container of `data` (assembly's), from the SSP and its FMUs in `work`."""
    units, definitions = {}, {}
    for component in description.components:
        own, defined = embedded_units(work / f"{component}.fmu")
        units[f"{component}.fmu"] = own
        for unit in defined:
            definitions.setdefault(unit.get("name"), unit)
    carried = {}
    for fmu, port, exposed in data["output"]:
        carried[exposed] = units[fmu].get(port)
    for exposed, fmu, port in data["input"]:
        carried.setdefault(exposed, units[fmu].get(port))
    for fmu, port, _, _ in data["link"]:          # the locals of the links: <component>.<port>
        carried[f"{fmu[:-len('.fmu')]}.{port}"] = units[fmu].get(port)
    carried = {name: unit for name, unit in carried.items() if unit}
    used = set(carried.values())
    return Details(_system_description(description.path), description.stop_time, carried,
                   [definition for name, definition in definitions.items() if name in used])


def model_description(xml: bytes, guid: str, details: Details) -> bytes:
    """The toolbox's model description with the date of tools/provenance.py, `guid`, no author,
    license or copyright, the SSP's description and stop time, the units of the embedded FMUs, and
    the container's outputs declared calculated (module docstring)."""
    root = ElementTree.fromstring(xml)
    root.set("guid", guid)
    root.set("description", details.description)
    for attribute in ("author", "license", "copyright"):   # the toolbox's own: the user's name, "Proprietary"
        root.attrib.pop(attribute, None)
    root.set("generationDateAndTime", provenance.generation_date())
    experiment = root.find("DefaultExperiment")
    if details.stop_time is not None and experiment is not None:
        experiment.set("stopTime", repr(details.stop_time))
    if details.unit_definitions:   # FMI 2.0: after <CoSimulation>, before <LogCategories>
        definitions = ElementTree.Element("UnitDefinitions")
        definitions.extend(details.unit_definitions)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)
    for variable in root.iterfind("ModelVariables/ScalarVariable"):
        real = variable.find("Real")
        if real is not None and variable.get("name") in details.units:
            real.set("unit", details.units[variable.get("name")])
        if variable.get("causality") in ("output", "local") and variable.get("variability") != "constant":
            variable.set("initial", "calculated")
            for value in variable:
                value.attrib.pop("start", None)
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


def reproducible(fmu: Path, out: Path, details: Details) -> Path:
    """`fmu` packed again as `out`, reproducibly (module docstring)."""
    from fmu_manipulation_toolbox import __file__ as toolbox_init

    entries = [(name, data) for name, data in read_entries(fmu) if not name.endswith("/")]
    license_text = (Path(toolbox_init).parent / "resources" / "license.txt").read_bytes()
    entries = [e for e in entries if e[0] != LICENSE_MEMBER] + [(LICENSE_MEMBER, license_text)]
    digest = hashlib.sha256()
    for name, data in entries:
        if name != "modelDescription.xml":
            digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    digest.update(details.key())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"
    entries = [(name, model_description(data, guid, details) if name == "modelDescription.xml" else data)
               for name, data in entries]
    return write_zip(out, entries)


def _key(ssp: Path) -> str:
    """What a container is made from: the SSP, the toolbox's version, the date it is stamped with
    and the code that makes it (this file and the modules it packs and reads the SSP with)."""
    from cartpole_fmu import archive
    from cartpole_fmu import ssp as ssp_module

    digest = hashlib.sha256()
    for part in (ssp.read_bytes(), toolbox_version().encode(), provenance.generation_date().encode(),
                 *(Path(m.__file__).read_bytes() for m in (sys.modules[__name__], archive, ssp_module, provenance))):
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()


def up_to_date(loop, dist_dir: Path | str, work_dir: Path | str) -> bool:
    """Whether dist_dir/<loop>.fmu is what build_container would build now."""
    out, key_file = Path(dist_dir) / f"{loop.name}.fmu", Path(work_dir) / f"{loop.name}.key"
    return out.is_file() and key_file.is_file() and json.loads(key_file.read_text()) == {
        "key": _key(Path(dist_dir) / loop.archive), "sha256": hashlib.sha256(out.read_bytes()).hexdigest()}


def build_container(loop, dist_dir: Path | str, work_dir: Path | str) -> Path:
    """dist_dir/<loop>.fmu from dist_dir/<loop>.ssp (cartpole_fmu/ssp_writer.py writes it first); skipped
    when the container there is the one the same inputs made (_key, kept in work_dir/<loop>.key
    with the container's SHA-256: a container changed by hand is built again)."""
    dist, work = Path(dist_dir), Path(work_dir) / loop.name
    ssp, out, key_file = dist / loop.archive, dist / f"{loop.name}.fmu", Path(work_dir) / f"{loop.name}.key"
    if up_to_date(loop, dist, work_dir):
        return out
    key = _key(ssp)
    key_file.unlink(missing_ok=True)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    description = load_ssp(ssp, workdir=work / "ssp")
    try:
        plant = description.component_with_model(loop.plant).name
        controller = description.component_with_model(loop.controller).name
        for component in description.components.values():
            shutil.copyfile(component.fmu, work / f"{component.name}.fmu")
        data = assembly(description, plant, controller)
        stamped = details(description, data, work)
    finally:
        description.close()
    json_file = work / f"{loop.name}.json"
    json_file.write_text(json.dumps(data, indent=2) + "\n")
    reproducible(run_toolbox(json_file, work), out, stamped)
    key_file.write_text(json.dumps({"key": key, "sha256": hashlib.sha256(out.read_bytes()).hexdigest()}) + "\n")
    return out
