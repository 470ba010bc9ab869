"""Run the loop of an SSP file with Ecos (the ecospy package).

Ecos reads the SSP itself (EcosSimulation(ssp_path=...)): the components, the
connections and the parameter sets. It applies a parameter set only when asked for it
by name at initialization (EcosSimulation.init(start_time, name)), and then to every
component that has a set of that name; SystemStructure.ssd therefore names the plant's
and the controller's sets alike ("start"), and this runner asks for that name. Start
value overrides go into a copy of the SSP, written into the components' sets (Ecos
would apply values set through its API before init and then overwrite them with the
set's), so Ecos applies them the same way.

Coupling: Ecos's fixed-step algorithm is Jacobi-style, as libcosim's: all FMUs step
from the inputs of the previous transfer, then every output is read and only then
are the inputs written. The plant therefore applies f(x_{k-1}) over [t_k, t_k + h],
the controller acts one step late, like libcosim and `examples/cosim.py --coupling
jacobi`. Ecos counts time in doubles (t += h), not in integer nanoseconds as libcosim
does, so the step sizes the FMUs get differ in the last bits; see docs/cosimulation.md for what
that gives over a swing-up.

Result rows follow examples/cosim.py, recorded after initialization and after every
step (Ecos's post-step callback, i.e. after the transfer): plant outputs x_k; inputs
as set for the step that starts at t_k; the controller's outputs as read at t_k after
the transfer, i.e. already its answer to x_k (the direct-feedthrough controller
previews the force and mode that the plant will apply over the next step).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from cartpole_fmu.ssp import NS, SspError, load_ssp, result_dtype
from cartpole_fmu.ssp_writer import rewrite_ssp

for _prefix, _uri in NS.items():
    ElementTree.register_namespace(_prefix, _uri)


def parameter_set_name(description) -> str | None:
    """The one parameter set name Ecos must be asked for; SspError when the components'
    sets have different names (Ecos would apply only one of them)."""
    names = {n for c in description.components.values() for n in c.parameter_sets}
    if len(names) > 1:
        raise SspError(f"{description.path.name}: Ecos applies one parameter set by name, but the components' "
                       f"sets are named {', '.join(sorted(map(str, names)))}: give them one name")
    return next(iter(names), None)


def with_start_values(ssp: Path, out: Path, start_values: dict, set_name: str) -> Path:
    """A copy of `ssp` whose parameter sets also carry `start_values`
    ({(component, variable name): (Variable, value)})."""

    def edit(text: str) -> str:
        root = ElementTree.fromstring(text)
        system = root.find("ssd:System", NS)
        for (component, _), (variable, value) in start_values.items():
            element = system.find(f"ssd:Elements/ssd:Component[@name='{component}']", NS)
            parameters = element.find(f"ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                                      f"ssv:ParameterSet[@name='{set_name}']/ssv:Parameters", NS)
            if parameters is None:
                raise SspError(f"component '{component}' has no parameter set '{set_name}' to take {variable}")
            parameter = parameters.find(f"ssv:Parameter[@name='{variable.name}']", NS)
            if parameter is None:
                parameter = ElementTree.SubElement(parameters, f"{{{NS['ssv']}}}Parameter", name=variable.name)
            for child in list(parameter):
                parameter.remove(child)
            text_value = repr(value) if variable.type == "Real" else (
                str(value).lower() if variable.type == "Boolean" else str(value))
            ElementTree.SubElement(parameter, f"{{{NS['ssv']}}}{variable.type}", value=text_value)
        return ElementTree.tostring(root, encoding="unicode", xml_declaration=True)

    return rewrite_ssp(ssp, out, edit)


def run_ecos(ssp: Path | str, stop_time: float | None = None, step: float | None = None,
             start_values: dict | None = None) -> np.ndarray:
    """Simulate the SSP's loop with Ecos; same arguments and result layout as
    examples/cosim.py's run_fmpy (coupling: always Ecos's Jacobi-style fixed step)."""
    from ecospy import EcosLib, EcosSimulation, SimulationListener

    ssp = Path(ssp)
    description = load_ssp(ssp)
    try:
        stop_time, step, steps = description.fixed_grid(stop_time, step, "Ecos")
        set_name = parameter_set_name(description)
        overrides = {}
        for qualified, value in (start_values or {}).items():
            component, variable, converted = description.start_value(qualified, value)
            overrides[(component.name, variable.name)] = (variable, converted)

        with tempfile.TemporaryDirectory(prefix="ecos_") as work:
            source = ssp
            if overrides:
                if set_name is None:
                    raise SspError(f"{ssp.name} has no parameter sets to carry the start values")
                source = with_start_values(ssp, Path(work) / ssp.name, overrides, set_name)
            EcosLib.set_log_level("warn")
            try:
                sim = EcosSimulation(ssp_path=str(source), step_size=step)
            except Exception as e:
                raise SspError(f"Ecos could not load {ssp.name}: {e}") from None
            try:
                return _simulate(sim, description, steps, set_name, SimulationListener)
            finally:
                sim.free()
    finally:
        description.close()


def _simulate(sim, description, steps: int, set_name: str | None, listener_base) -> np.ndarray:
    from ecospy import EcosLib

    result = np.zeros(steps + 1, dtype=result_dtype(description))
    readers = []
    for component in description.components.values():
        for name in component.connectors:
            kind = component.variables[name].type
            get = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}.get(kind)
            if get is None:
                raise SspError(f"Ecos runner: cannot record {component.name}.{name} ({kind})")
            readers.append((f"{component.name}.{name}", f"{component.name}::{name}", get))
    row = [0]

    def record(time: float) -> None:
        k = row[0]
        if k > steps:
            return
        result["time"][k] = time
        for column, identifier, get in readers:
            result[column][k] = get(identifier)
        row[0] += 1

    class Recorder(listener_base):
        def post(self, info):
            record(info.time)

    if not sim.init(0.0, set_name):
        raise RuntimeError(f"Ecos could not initialize the simulation: {EcosLib.get_last_error()}")
    record(sim.get_time())
    sim.add_listener("recorder", Recorder())
    sim.step(steps)
    sim.terminate()
    if row[0] != steps + 1 or math.isnan(float(np.sum(result["time"]))):
        raise RuntimeError(f"Ecos recorded {row[0]} rows of {steps + 1}: {EcosLib.get_last_error()}")
    return result
