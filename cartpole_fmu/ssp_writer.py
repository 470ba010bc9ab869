"""Closed loops as SSP 1.0 files: describe one, package it.

A loop is a plant FMU and a controller FMU of this build, described by a `Loop`
(cartpole_fmu/loops.py lists them): its name (the system's, and dist/<name>.ssp), the model
identifiers of the two FMUs, the start values of each (one parameter set named "start"),
the communication step and stop time. Its SystemStructure.ssd is either committed
(`Loop.ssd`, packaged as it is: fmu_src/loops/CartPoleLoop.ssd) or generated from the
description and the FMUs' model descriptions (`system_structure`): every input and output a
connector, a connection for every output of one FMU that is an input of the other by the
same name, the start values as parameter bindings, the step in the annotations of
libcosim (OSP) and OMSimulator. The FMUs are build products, so the .ssp is one too:

    build_ssp(loop, dist_dir) -> dist_dir / f"{loop.name}.ssp"

zips the .ssd with dist_dir/<plant>.fmu and dist_dir/<controller>.fmu as resources/,
reproducibly (cartpole_fmu/archive.py), and checks the result with `ssp.load_ssp` (cartpole_fmu/ssp.py).
`python -m cartpole_fmu.ssp_writer [dist_dir]` packages every loop of cartpole_fmu/loops.py from a shell.
"""

from __future__ import annotations

import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping
from xml.etree import ElementTree
from xml.sax.saxutils import quoteattr

from .archive import read_entries, write_zip
from .ssp import NS, TYPES, SspError, load_ssp


@dataclass(frozen=True)
class Loop:
    """A closed loop of two FMUs of the build, as a small description."""
    name: str                        # the system's name and the archive's: dist/<name>.ssp
    plant: str                       # model identifier: dist/<plant>.fmu, component "plant"
    controller: str                  # model identifier: dist/<controller>.fmu, component "controller"
    # start values, parameter set "start" of each component: {"plant": {"q2_start": 3.14...}, ...};
    # an initial state goes to the state's start parameter (libcosim binds parameters and inputs only)
    start: Mapping[str, Mapping[str, object]] = field(default_factory=dict)
    step: float = 0.01               # communication step [s] (OSP and OMSimulator annotations)
    stop_time: float = 10.0
    description: str = ""
    ssd: Path | None = None          # a committed SystemStructure.ssd to package as it is; None: generated
    catch: object = None             # when the loop counts as caught (cartpole_fmu/upright.py's CatchCriterion)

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
             f"<!-- The closed loop {loop.name}, generated by cartpole_fmu/ssp_writer.py (system_structure) "
             "from its description "
             "in cartpole_fmu/loops.py and the model descriptions of its FMUs. -->",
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


def main(argv: list[str] | None = None) -> int:
    from . import loops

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
