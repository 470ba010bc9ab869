#!/usr/bin/env python3
"""Gymnasium's CartPole-v1 and the CartPole FMU side by side.

Gymnasium's pole is a uniform rod (0.1 kg, 2 x 0.5 m) on a 1 kg cart; in the FMU's terms
m1 = 1, m2 = 0, m_rod = 0.1, l = 1, g = 9.8, fp = fa = 0, and its two actions are
tau1 = +-10 N (docs/model.md, "Gymnasium"). Both are driven from the same initial state
(Gymnasium's own reset) by the same sequence of random actions, one every tau = 20 ms,
for episodes that Gymnasium ends by its own rule (|theta| > 12 degrees or |x| > 2.4 m):

- Gymnasium steps itself (explicit Euler over 20 ms, its `kinematics_integrator="euler"`);
- the FMU's Co-Simulation takes one fmi2DoStep of 20 ms per action;
- the reference integrates the same equations (Gymnasium's own formulas for the
  accelerations) with scipy's DOP853 at rtol = atol = 1e-12 over each 20 ms, the force
  held, as both of the others hold it.

It prints and plots (out/gymnasium.png): the trajectories, which agree to Gymnasium's
own Euler error; the error of each against the reference along an episode; and, from
each state of Gymnasium's own trajectory with the same force, one 20 ms step of each:
Gymnasium and the FMU differ by exactly Gymnasium's Euler error, and the FMU's step is
many orders of magnitude more accurate at the same 20 ms.

    python examples/gymnasium_cartpole.py [--fmu dist/CartPole.fmu] [--episodes 10] [--seed 0] [--out out]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from gymnasium.envs.classic_control.cartpole import CartPoleEnv  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STATE = ("q1", "q2", "qd1", "qd2")   # the FMU's order; Gymnasium's is (x, x_dot, theta, theta_dot)


def fmu_parameters(env: CartPoleEnv) -> dict[str, float]:
    """Gymnasium's attributes in the FMU's parameters (docs/model.md)."""
    return dict(m1=env.masscart, m2=0.0, m_rod=env.masspole, l=2 * env.length, g=env.gravity, fp=0.0, fa=0.0)


def to_fmu(gym_state) -> np.ndarray:
    x, x_dot, theta, theta_dot = gym_state
    return np.array([x, theta, x_dot, theta_dot], dtype=float)


def to_gym(x) -> np.ndarray:
    return np.array([x[0], x[2], x[1], x[3]], dtype=np.float64)


def gymnasium_rhs(env: CartPoleEnv, force: float):
    """The ODE that Gymnasium's step discretizes, with its own formulas (cartpole.py)."""
    def f(t, x):
        theta, x_dot, theta_dot = x[1], x[2], x[3]
        c, s = np.cos(theta), np.sin(theta)
        temp = (force + env.polemass_length * theta_dot ** 2 * s) / env.total_mass
        thetaacc = (env.gravity * s - c * temp) / (env.length * (4.0 / 3.0 - env.masspole * c ** 2 / env.total_mass))
        xacc = temp - env.polemass_length * thetaacc * c / env.total_mass
        return [x_dot, theta_dot, xacc, thetaacc]
    return f


def reference_step(env: CartPoleEnv, x, force: float, h: float) -> np.ndarray:
    s = solve_ivp(gymnasium_rhs(env, force), (0.0, h), x, method="DOP853", rtol=1e-12, atol=1e-12)
    return s.y[:, -1]


def gymnasium_step(env: CartPoleEnv, x, action: int) -> np.ndarray:
    """One step of Gymnasium's own code from state x (FMU order)."""
    env.state = to_gym(x)
    env.steps_beyond_terminated = None   # the episode's end does not matter here
    env.step(action)
    return to_fmu(env.state)


class FmuStepper:
    """The FMU in Co-Simulation: set a state (by re-initializing), hold a force, step."""

    def __init__(self, fmu: Path, parameters: dict[str, float]):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName="gymnasium")
        self.slave.instantiate()
        self.parameters = parameters
        self.t = 0.0

    def start(self, x) -> None:
        s = self.slave
        s.reset()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([self.vr[k] for k in self.parameters], list(self.parameters.values()))
        s.setReal([self.vr[k] for k in STATE], [float(v) for v in x])
        s.exitInitializationMode()
        self.t = 0.0

    def step(self, force: float, h: float) -> np.ndarray:
        self.slave.setReal([self.vr["tau1"]], [force])
        self.slave.doStep(self.t, h)
        self.t += h
        return np.array(self.slave.getReal([self.vr[k] for k in STATE]))

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def run(fmu: Path, episodes: int, seed: int) -> dict:
    """`episodes` episodes of CartPole-v1 with random actions, each until Gymnasium ends it
    (the pole beyond 12 degrees or the cart beyond 2.4 m), from Gymnasium's own reset.
    Per episode: the three free-running trajectories from the same initial state under the
    same actions, and one step of each from every state of Gymnasium's own trajectory."""
    env = CartPoleEnv()
    h = env.tau
    rng = np.random.default_rng(seed)
    stepper = FmuStepper(fmu, fmu_parameters(env))
    out = dict(h=h, runs=[], local=[])
    for e in range(episodes):
        env.reset(seed=seed + e)
        x0 = to_fmu(env.state)
        actions, gym = [], [x0]
        while True:   # Gymnasium's episode, its own termination rule
            action = int(rng.integers(0, 2))
            env.state = to_gym(gym[-1])
            _, _, terminated, truncated, _ = env.step(action)
            actions.append(action)
            gym.append(to_fmu(env.state))
            if terminated or truncated:
                break
        forces = [env.force_mag if a == 1 else -env.force_mag for a in actions]
        cs, ref = [x0], [x0]
        stepper.start(x0)
        for force in forces:
            cs.append(stepper.step(force, h))
            ref.append(reference_step(env, ref[-1], force, h))
        out["runs"].append(dict(t=np.arange(len(gym)) * h, gym=np.array(gym), cs=np.array(cs), ref=np.array(ref)))
        # from the same states (Gymnasium's), the same force: one step of each
        for k, (action, force) in enumerate(zip(actions, forces)):
            exact = reference_step(env, gym[k], force, h)
            stepper.start(gym[k])
            after_cs = stepper.step(force, h)
            out["local"].append((np.max(np.abs(gym[k + 1] - exact)), np.max(np.abs(after_cs - exact)),
                                 np.max(np.abs(gym[k + 1] - after_cs))))
    stepper.close()
    env.close()
    out["local"] = np.array(out["local"])
    return out


def summarize(r: dict) -> None:
    runs, local = r["runs"], r["local"]
    err_gym = max(np.max(np.abs(u["gym"] - u["ref"])) for u in runs)
    err_cs = max(np.max(np.abs(u["cs"] - u["ref"])) for u in runs)
    gap = max(np.max(np.abs(u["gym"] - u["cs"])) for u in runs)
    steps = len(local)
    print(f"Gymnasium CartPole-v1 and CartPole.fmu: {len(runs)} episodes of random +-10 N actions, {steps} steps "
          f"of {r['h'] * 1e3:g} ms, each episode until Gymnasium ends it")
    print("  free-running from the same initial states, the same actions (max over states and time):")
    print(f"    |Gymnasium - reference| {err_gym:.3e}   |FMU CS - reference| {err_cs:.3e}   "
          f"|Gymnasium - FMU CS| {gap:.3e}")
    print("  one step from each of Gymnasium's states, the same force (max over states and steps):")
    print(f"    |Gymnasium - reference| {local[:, 0].max():.3e}   |FMU CS - reference| {local[:, 1].max():.3e}   "
          f"|Gymnasium - FMU CS| {local[:, 2].max():.3e}")
    ratio = np.median(local[:, 0] / np.maximum(local[:, 1], 1e-300))
    print(f"  Gymnasium and the FMU differ by Gymnasium's own Euler error; the FMU's step is {ratio:.1e} times "
          "more accurate (median)")


def plot(r: dict, path: Path) -> None:
    u, local = r["runs"][0], r["local"]
    t = u["t"]
    floor = 1e-17
    fig, axes = plt.subplots(4, 1, figsize=(8, 11))
    for ax, k, title in ((axes[0], 0, "episode 1: cart position q1 = x [m]"),
                         (axes[1], 1, "episode 1: pole angle q2 = theta [rad]")):
        ax.plot(t, u["ref"][:, k], "k-", lw=4, alpha=0.25, label="reference (DOP853, tol 1e-12)")
        ax.plot(t, u["gym"][:, k], ".-", label="Gymnasium CartPole-v1 (its Euler step, 20 ms)")
        ax.plot(t, u["cs"][:, k], "--", label="FMU Co-Simulation (fmi2DoStep of 20 ms)")
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    ax = axes[2]
    ax.semilogy(t, np.maximum(np.max(np.abs(u["gym"] - u["ref"]), axis=1), floor), label="|Gymnasium - reference|")
    ax.semilogy(t, np.maximum(np.max(np.abs(u["cs"] - u["ref"]), axis=1), floor), label="|FMU CS - reference|")
    ax.semilogy(t, np.maximum(np.max(np.abs(u["gym"] - u["cs"]), axis=1), floor), ":", lw=2,
                label="|Gymnasium - FMU CS|")
    ax.set_title("episode 1, free-running from the same start: error, max over the four states", fontsize=9,
                 loc="left")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[3]
    k = np.arange(len(local))
    ax.semilogy(k, np.maximum(local[:, 0], floor), ".", ms=4, label="Gymnasium's step vs reference")
    ax.semilogy(k, np.maximum(local[:, 2], floor), "x", ms=3, label="Gymnasium's step vs the FMU's")
    ax.semilogy(k, np.maximum(local[:, 1], floor), ".", ms=4, label="FMU CS step vs reference")
    ax.set_title(f"one 20 ms step from each of Gymnasium's states ({len(r['runs'])} episodes), same force",
                 fontsize=9, loc="left")
    ax.set_xlabel("step (all episodes)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.suptitle("Gymnasium CartPole-v1 and CartPole.fmu (m1 = 1, m2 = 0, m_rod = 0.1, l = 1, g = 9.8)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu", type=Path, default=ROOT / "dist" / "CartPole.fmu")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "out")
    args = parser.parse_args(argv)
    if not args.fmu.exists():
        raise SystemExit(f"{args.fmu} does not exist: run `python build.py` first")
    r = run(args.fmu, args.episodes, args.seed)
    summarize(r)
    plot(r, args.out / "gymnasium.png")
    print(f"wrote {args.out / 'gymnasium.png'}")


if __name__ == "__main__":
    main()
