#!/usr/bin/env python3
"""Linearize the cart-pole FMU at an operating point with its exact directional
derivatives, and design the balance controller from the result with python-control.

    python examples/linearize.py [--fmu dist/CartPole.fmu] [--controller-fmu dist/CartPoleController.fmu]
                                 [--start q2=0.1 --start m2=0.3 ...] [--weight Q_q2=20 ...]
                                 [--json out/linearization.json] [--bode out/bode.png]

The operating point is the plant's state x = (q1, q2, qd1, qd2) and inputs u = (tau1,
tau2), by default upright at rest with no force (q2 = 0, everything 0); --start sets
any of them and any plant parameter (m1 m2 l g fp fa) by name, repeatable. With the
FMU instantiated for Model Exchange at that point, fmi2GetDirectionalDerivative
(through FMPy) gives, column by column, exactly (no finite differences):

    A = d der(x)/dx     B = d der(x)/du     C = dy/dx     D = dy/du

for the outputs y = (q1, q2, qd1, qd2, E, tip_x, tip_y). They make a
control.StateSpace; the script prints its poles and whether (A, B) is controllable
(with both inputs, and with tau1 alone), computes the LQR gain for tau1 by
control.lqr with the controller FMU's own weights (Q_q1 Q_q2 Q_qd1 Q_qd2, R_tau1, from
its model description; --weight overrides them), and compares it with the gains
K_q1 ... K_qd2 that the controller FMU computes at initialization for the same plant
parameters (it designs about upright rest, so the two agree only at that operating
point). Last, a Bode plot of q2/tau1 goes to out/bode.png.

--json PATH writes {"states", "inputs", "outputs", "operating_point", "parameters",
"A", "B", "C", "D", "poles", "K", "K_controller"}, with K the 1x4 gain for tau1 in
tau1 = -K x.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cartpole_fmu.fmi_logging import MessageLog  # the FMI callbacks
from cartpole_fmu.fmi_logging import callbacks as fmi_callbacks

ROOT = Path(__file__).resolve().parents[1]
STATES = ("q1", "q2", "qd1", "qd2")
INPUTS = ("tau1", "tau2")
OUTPUTS = ("q1", "q2", "qd1", "qd2", "E", "tip_x", "tip_y")
PHYSICAL = ("m1", "m2", "l", "g", "fp", "fa")
WEIGHTS = ("Q_q1", "Q_q2", "Q_qd1", "Q_qd2", "R_tau1")


class LinearizationError(RuntimeError):
    """An FMU refused the operating point or a call; the message says which and why."""


def _call(log, what, function, *args):
    try:
        return function(*args)
    except Exception as e:
        raise LinearizationError(f"{what} failed ({e})" + (f": {log.messages[-1]}" if log.messages else "")) from None


def _set_values(fmu, variables, values: dict, log, what: str) -> None:
    for name, value in values.items():
        if name not in variables:
            raise LinearizationError(f"{what}: no variable named '{name}' (have: {', '.join(variables)})")
        _call(log, f"setting {name} = {value}", fmu.setReal, [variables[name].valueReference], [float(value)])


def linearize(fmu_path: Path | str = ROOT / "dist" / "CartPole.fmu", start: dict | None = None) -> dict:
    """A, B, C, D (numpy arrays) of the plant at the operating point `start`
    ({name: value} for states, inputs and parameters; the rest at defaults but
    q2 = 0: upright at rest)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    fmu_path = Path(fmu_path)
    md = read_model_description(str(fmu_path))
    if md.modelExchange is None or not md.modelExchange.providesDirectionalDerivative:
        raise LinearizationError(f"{fmu_path.name}: no Model Exchange interface with directional derivatives")
    variables = {v.name: v for v in md.modelVariables}
    point = {"q1": 0.0, "q2": 0.0, "qd1": 0.0, "qd2": 0.0, "tau1": 0.0, "tau2": 0.0}
    point.update({k: float(v) for k, v in (start or {}).items()})

    log = MessageLog()
    callbacks = fmi_callbacks(log)
    unzipdir = extract(str(fmu_path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="linearize")
    fmu.instantiate(loggingOn=False, callbacks=callbacks)
    try:
        fmu.setupExperiment(startTime=0.0)
        _set_values(fmu, variables, point, log, "operating point")
        _call(log, "fmi2EnterInitializationMode", fmu.enterInitializationMode)
        _call(log, "fmi2ExitInitializationMode", fmu.exitInitializationMode)
        fmu.enterContinuousTimeMode()
        vr = {name: variables[name].valueReference for name in (*STATES, *INPUTS, *OUTPUTS)}
        derivatives = [variables[f"der({s})"].valueReference for s in STATES]
        outputs = [vr[o] for o in OUTPUTS]
        parameters = {name: fmu.getReal([variables[name].valueReference])[0] for name in PHYSICAL}
        operating_point = {name: fmu.getReal([vr[name]])[0] for name in (*STATES, *INPUTS)}

        def column(known: str) -> tuple[np.ndarray, np.ndarray]:
            d = _call(log, f"fmi2GetDirectionalDerivative along {known}", fmu.getDirectionalDerivative,
                      derivatives + outputs, [vr[known]], [1.0])
            return np.array(d[:len(derivatives)]), np.array(d[len(derivatives):])

        A, C = (np.column_stack(m) for m in zip(*(column(s) for s in STATES)))
        B, D = (np.column_stack(m) for m in zip(*(column(u) for u in INPUTS)))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return {"states": list(STATES), "inputs": list(INPUTS), "outputs": list(OUTPUTS),
            "operating_point": operating_point, "parameters": parameters, "A": A, "B": B, "C": C, "D": D}


def controller_design(controller_fmu: Path | str, parameters: dict, weights: dict | None = None) -> dict:
    """The controller FMU's weights (model description defaults, `weights` overriding)
    and the gains K_q1 ... K_qd2 it computes at initialization for the plant `parameters`."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    controller_fmu = Path(controller_fmu)
    md = read_model_description(str(controller_fmu))
    variables = {v.name: v for v in md.modelVariables}
    missing = [n for n in (*WEIGHTS, *PHYSICAL, *(f"K_{s}" for s in STATES)) if n not in variables]
    if missing:
        raise LinearizationError(f"{controller_fmu.name}: no variables {', '.join(missing)}")
    chosen = {n: float(variables[n].start) for n in WEIGHTS}
    for name, value in (weights or {}).items():
        if name not in WEIGHTS:
            raise LinearizationError(f"--weight {name}: expected one of {', '.join(WEIGHTS)}")
        chosen[name] = float(value)

    log = MessageLog()
    callbacks = fmi_callbacks(log)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(controller_fmu)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="design")
    fmu.instantiate(loggingOn=False, callbacks=callbacks)
    try:
        fmu.setupExperiment(startTime=0.0)
        _set_values(fmu, variables, {**{n: parameters[n] for n in PHYSICAL}, **chosen}, log, "controller")
        _call(log, "controller fmi2EnterInitializationMode", fmu.enterInitializationMode)
        _call(log, "controller fmi2ExitInitializationMode", fmu.exitInitializationMode)
        K = np.array(fmu.getReal([variables[f"K_{s}"].valueReference for s in STATES]))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return {"weights": chosen, "K": K}


def state_space(lin: dict):
    """The linearization as a control.StateSpace with named states, inputs and outputs."""
    import control

    return control.ss(lin["A"], lin["B"], lin["C"], lin["D"], states=lin["states"], inputs=lin["inputs"],
                      outputs=lin["outputs"], name="CartPole")


def lqr_tau1(lin: dict, weights: dict) -> np.ndarray:
    """The LQR gain for tau1 alone (tau1 = -K x) by control.lqr."""
    import control

    Q = np.diag([weights["Q_q1"], weights["Q_q2"], weights["Q_qd1"], weights["Q_qd2"]])
    K, _, _ = control.lqr(lin["A"], lin["B"][:, :1], Q, np.array([[weights["R_tau1"]]]))
    return np.asarray(K).ravel()


def bode(system, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import control
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    response = control.frequency_response(system[STATES.index("q2"), 0], np.logspace(-1, 3, 400))
    magnitude, phase, omega = response.magnitude.ravel(), response.phase.ravel(), response.omega
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    top.semilogx(omega, 20 * np.log10(magnitude))
    top.set_ylabel("|q2 / tau1| [dB re 1 rad/N]")
    top.set_title("CartPole linearized: q2 / tau1")
    top.grid(True, which="both", alpha=0.3)
    bottom.semilogx(omega, np.degrees(np.unwrap(phase)))
    bottom.set_ylabel("phase [deg]")
    bottom.set_xlabel("angular frequency [rad/s]")
    bottom.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def parse_pairs(items: list[str], option: str) -> dict[str, float]:
    values = {}
    for item in items:
        name, eq, value = item.partition("=")
        try:
            if not eq or not name.strip():
                raise ValueError
            values[name.strip()] = float(value)
        except ValueError:
            raise LinearizationError(f"{option} {item}: expected name=number, e.g. q2=0.1") from None
    return values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fmu", type=Path, default=ROOT / "dist" / "CartPole.fmu")
    parser.add_argument("--controller-fmu", type=Path, default=ROOT / "dist" / "CartPoleController.fmu")
    parser.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                        help="operating point or plant parameter, repeatable: q2=0.1, tau1=0.5, m2=0.3")
    parser.add_argument("--weight", action="append", default=[], metavar="NAME=VALUE",
                        help="LQR weight instead of the controller FMU's: Q_q1 Q_q2 Q_qd1 Q_qd2 R_tau1")
    parser.add_argument("--json", type=Path, default=None, help="write the model and the gain as JSON")
    parser.add_argument("--bode", type=Path, default=ROOT / "out" / "bode.png", help="Bode plot of q2/tau1")
    args = parser.parse_args(argv)
    try:
        lin = linearize(args.fmu, parse_pairs(args.start, "--start"))
        system = state_space(lin)
        design = controller_design(args.controller_fmu, lin["parameters"], parse_pairs(args.weight, "--weight"))
        K = lqr_tau1(lin, design["weights"])
    except (LinearizationError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    import control

    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    point = ", ".join(f"{k} = {v:g}" for k, v in lin["operating_point"].items())
    print(f"operating point: {point}")
    print("plant parameters: " + ", ".join(f"{k} = {v:g}" for k, v in lin["parameters"].items()))
    print(f"A =\n{lin['A']}\nB =\n{lin['B']}\nC =\n{lin['C']}\nD =\n{lin['D']}")
    poles = control.poles(system)
    print("poles: " + ", ".join(f"{p:.6g}" for p in sorted(poles, key=lambda z: (z.real, z.imag))))
    for label, columns in (("tau1 and tau2", slice(None)), ("tau1 alone", slice(0, 1))):
        rank = np.linalg.matrix_rank(control.ctrb(lin["A"], lin["B"][:, columns]))
        print(f"controllable with {label}: {'yes' if rank == 4 else 'no'} (rank {rank} of 4)")
    weights = ", ".join(f"{k} = {v:g}" for k, v in design["weights"].items())
    print(f"LQR for tau1 (control.lqr, weights {weights}): K = {K}")
    print(f"controller FMU's K_q1 ... K_qd2:                K = {design['K']}")
    gap = np.max(np.abs(K - design["K"]))
    print(f"max |difference| = {gap:.3g}" + ("" if gap < 1e-6 else
          " (the controller designs about upright rest: compare at that operating point)"))
    bode(system, args.bode)
    print(f"wrote {args.bode}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        data = {key: (value.tolist() if isinstance(value, np.ndarray) else value) for key, value in lin.items()}
        data.update(poles=[[p.real, p.imag] for p in poles], K=K.tolist(), K_controller=design["K"].tolist(),
                    weights=design["weights"])
        args.json.write_text(json.dumps(data, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
