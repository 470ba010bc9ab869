"""The start of an FMI 2.0 instance, as most tests need it, written once: from instantiated (or,
with reset, from anywhere) to the state in which a test computes, with start values set in
initialization mode."""

from __future__ import annotations

from fmpy.fmi2 import FMU2Model


def start_instance(fmu, vr: dict[str, int] | None = None, values: dict | None = None, reset: bool = False):
    """fmi2Reset (when `reset`), fmi2SetupExperiment from time 0, fmi2EnterInitializationMode,
    the start values {name: value} (value references from `vr`) in one fmi2SetReal, in their
    order, and fmi2ExitInitializationMode; a Model Exchange instance (FMU2Model) then goes on
    through event mode (fmi2NewDiscreteStates) to continuous-time mode, a Co-Simulation one is
    ready to step. Returns fmu."""
    if reset:
        fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if values:
        names = list(values)
        fmu.setReal([vr[k] for k in names], [float(values[k]) for k in names])
    fmu.exitInitializationMode()
    if isinstance(fmu, FMU2Model):
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
    return fmu
