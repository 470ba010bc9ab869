"""Run the loop of an SSP file with libcosim (the libcosimpy package).

libcosim reads the SSP itself (CosimExecution.from_ssp_file): the components, the
connections and the parameter bindings. Its fixed-step algorithm couples Jacobi-style:
all FMUs step in parallel from the inputs transferred at the previous communication
point, and the outputs read after the steps are transferred; the direct-feedthrough
controller therefore acts one step late (see examples/cosim.py).

What libcosim (libcosimpy 0.0.6) does with the SSP's parameter bindings: it applies
values to variables of causality parameter or input only, and skips any other with a
warning ("SSP parameter set start: Non-input causality for variable plant:q2"). The SSP
therefore gives the plant's initial state as its start parameters q1_start ... qd2_start,
which libcosim applies itself, and loads without a warning. Overrides (start_values) go
through libcosim's own initial-value API (cosim_execution_set_*_initial_value); an
override of a state goes to its start parameter (ssp.SystemDescription.start_value), so
that it wins over the SSP's binding of that parameter whatever the order. Start values
in an SSP for other variables that libcosim skips (outputs with initial="exact" and no
start parameter) are set the same way.

A time-series observer records every declared connector; step 0 is the state after
initialization. Result rows follow examples/cosim.py: plant.<input> at row k is the
value transferred at t_k, i.e. the source output as read at t_k.
"""

from __future__ import annotations

import math
from ctypes import c_double, c_int, c_int64, c_size_t, c_uint32
from pathlib import Path

import numpy as np

from cartpole_fmu.ssp import SspError, load_ssp, result_dtype

NANO = 1_000_000_000


def _quiet():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)


def _samples(observer, kind: str, slave: int, reference: int, count: int):
    """All samples of one observed variable from step 0. (libcosimpy's own
    time_series_*_samples trims by counting zero step numbers, which drops a sample
    when step 0 is among them, so the C function is called directly.)"""
    from libcosimpy._internal import libcosimc

    ctype = c_double if kind == "Real" else c_int
    name = "cosim_observer_slave_get_real_samples" if kind == "Real" else "cosim_observer_slave_get_integer_samples"
    function = getattr(libcosimc(), name)
    function.restype = c_int64
    function.argtypes = None
    values, steps, times = (ctype * count)(), (c_int64 * count)(), (c_int64 * count)()
    got = function(observer.ptr(), c_int(slave), c_uint32(reference), c_int64(0), c_size_t(count),
                   values, steps, times)
    if got != count:
        raise RuntimeError(f"libcosim returned {got} samples of {count} for slave {slave}, reference {reference}")
    return np.array(values[:]), np.array(times[:], dtype=np.int64)


def load_execution(ssp: Path | str, step: float):
    """A libcosim execution of the SSP with a fixed step; SspError (naming libcosim's
    complaint) when libcosim refuses the file."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy._internal import get_last_error_message

    _quiet()
    try:
        execution = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * NANO)))
    except AssertionError:
        raise SspError(f"libcosim could not load {Path(ssp).name}: {get_last_error_message()}") from None
    return execution


def run_libcosim(ssp: Path | str, stop_time: float | None = None, step: float | None = None,
                 start_values: dict | None = None) -> np.ndarray:
    """Simulate the SSP's loop with libcosim; same arguments and result layout as
    examples/cosim.py's run_fmpy (coupling: always libcosim's jacobi)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    description = load_ssp(ssp)
    try:
        stop_time, step, steps = description.fixed_grid(stop_time, step, "libcosim")

        # what libcosim does not apply from the SSP (start values of non-parameter, non-input
        # variables; none in this project's SSP), and every override
        extra = []
        for component in description.components.values():
            for name, value in component.start_values.items():
                if component.variables[name].causality not in ("parameter", "input"):
                    extra.append((component.name, component.variables[name], value))
        for qualified, value in (start_values or {}).items():
            component, variable, converted = description.start_value(qualified, value)
            extra.append((component.name, variable, converted))

        execution = load_execution(ssp, step)
        index = {info.name.decode(): info.index for info in execution.slave_infos()}
        if set(index) != set(description.components):
            raise SspError(f"libcosim sees components {sorted(index)}, the SSP declares "
                           f"{sorted(description.components)}")
        for component, variable, value in extra:
            setter = {"Real": execution.real_initial_value, "Integer": execution.integer_initial_value,
                      "Boolean": execution.boolean_initial_value, "String": execution.string_initial_value}
            if not setter[variable.type](index[component], variable.value_reference, value):
                raise SspError(f"libcosim refused the start value {component}.{variable.name} = {value!r}")

        observer = CosimObserver.create_time_series(buffer_size=steps + 1)
        execution.add_observer(observer)
        kinds = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
        observed = []
        for component in description.components.values():
            for name, kind in component.connectors.items():
                variable = component.variables[name]
                if variable.type not in kinds:
                    raise SspError(f"libcosim runner: cannot observe {component.name}.{name} ({variable.type})")
                observer.start_time_series(index[component.name], variable.value_reference, kinds[variable.type])
                observed.append((component.name, name, variable))

        if not execution.simulate_until(steps * int(round(step * NANO))):
            from libcosimpy._internal import get_last_error_message
            raise RuntimeError(f"libcosim simulation failed: {get_last_error_message()}")

        result = np.zeros(steps + 1, dtype=result_dtype(description))
        times = None
        for component, name, variable in observed:
            values, times = _samples(observer, variable.type, index[component], variable.value_reference, steps + 1)
            result[f"{component}.{name}"] = values
        result["time"] = times / NANO
        # inputs: the value transferred at t_k (the observer reads an input after the step
        # that used it, i.e. one row late), as examples/cosim.py records them
        for c in description.connections:
            result[f"{c.end_element}.{c.end_connector}"] = result[f"{c.start_element}.{c.start_connector}"]
        if math.isnan(float(np.sum(result["time"]))):
            raise RuntimeError("libcosim returned no time points")
        return result
    finally:
        description.close()
