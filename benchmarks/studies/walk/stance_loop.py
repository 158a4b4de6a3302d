"""The bionic leg's inner feedback loop checked on a stance model: one-step maps linearized in PyBullet.

The tuned ILC's current-cycle feedback (u = f + G e + Gd de, :class:`brhl_baselines.ilc.OpenClosedILC`) acts
once per 5 ms control step and holds its torque over the step. Its gains were first chosen on the fixed rig,
where no contact closes a loop through the stance foot; on the ground the rig's preset walks into a
control-rate limit cycle (saturated sign flips) that halving the knee's derivative gain removes (the walking
preset, ``ilc_tuned_walk.json``). This study asks whether a linear model of the stance shows why.

Along continuous strides of ``walk_nominal`` that each preset walks (tuning seed 1000), the simulator's state
is saved at every control step and the one-step map of the robot's state x (both legs' joint angles and rates
and the crotch's position and velocity, 16 values) under the step's torques u (6) is linearized there by
central differences in PyBullet:

    x[n+1] ~ x*[n+1] + A dx[n] + B du[n],     A = dx[n+1]/dx[n] (16 x 16),  B = dx[n+1]/du[n] (16 x 6),

each column from the restored state with one value perturbed. The map is smooth only within a contact mode:
a step counts as smooth where the Jacobian from three times the half-steps agrees with it (each entry within
5 % of its column's largest) and the knee's end stop never engages; the others (a contact point made or lost
within the perturbations, a stop) are left out, and their share is reported. The feedback closes it,
M = A - B K, K the master's PD gains on the artificial leg and a preset's current-cycle ILC gains [G Gd] on
the bionic leg (a joint at its torque limit in that step gives no feedback; the references and feed-forwards
are the step's own). Both presets' gains close the same maps, so that they are compared on one set of stance
models. For each it counts the smooth stance steps (the bionic foot bearing load) where M has a real
eigenvalue below -1, a mode that flips sign and grows from one control step to the next, and gives each
stride's largest growth per step over 8 consecutive smooth steps, rho(M[n+7] ... M[n])^(1/8).

    python benchmarks/studies/walk/stance_loop.py [--strides 10] [--seed 1000]
        [--out benchmarks/results/stance_loop.json]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.presets import tuned_config
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env

HALF_STEPS = (1e-4, 1e-3, 1e-4, 1e-3, 0.05)
"""Central-difference half-steps: joint angle (rad), joint rate (rad/s), crotch position (m), crotch velocity
(m/s), torque (N m)."""
PRESETS = {"walking": True, "rig": False}
"""Preset name -> whether :func:`~brhl_baselines.presets.tuned_config` reads the walking preset."""
WINDOW = 8
"""Consecutive control steps over which the growth per step is measured."""
STATE = 16
"""The state: 6 joint angles, 6 joint rates (artificial then bionic leg), the crotch's x, z, vx, vz."""


class Recorder:
    """The tuned open-closed ILC, saving the simulator's state before every step."""

    def __init__(self, env, ilc: OpenClosedILC) -> None:
        self.ilc, self.sim = ilc, env.unwrapped.sim
        self.saved: list[list[int]] = []

    def forget(self) -> None:
        """A new experiment: the ILC forgets."""
        self.ilc.forget()

    def begin_trial(self) -> None:
        """A new stride: a new list of saved states."""
        self.ilc.begin_trial()
        self.saved.append([])

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Save the state the step starts from, then act as the ILC."""
        self.saved[-1].append(self.sim.save())
        return self.ilc.predict(observation, state, episode_start, deterministic)

    def end_trial(self, trial: dict) -> None:
        """The ILC learns from the stride."""
        self.ilc.end_trial(trial)


def feedback_gains(env, preset: str) -> np.ndarray:
    """K (6, 16): the torques' feedback on the state, du = -K dx (N m/rad, N m s/rad).

    The artificial leg's rows: the walking master's PD gains (:class:`~brhl_gym.master.MasterLearning`); the
    bionic leg's: the preset's current-cycle ILC gains [G Gd]. Neither acts on the crotch.
    """
    ilc = OpenClosedILC.for_env(env, tuned_config("open_closed", ground=PRESETS[preset]))
    master = env.unwrapped.master.settings
    k = np.zeros((6, STATE))
    k[:3, 0:3], k[:3, 6:9] = np.diag(master.kp), np.diag(master.kd)
    k[3:, 3:6], k[3:, 9:12] = ilc._g, ilc._gd
    return k


def _state(sim) -> np.ndarray:
    state = sim.read()
    return np.array([*state.q, *state.qd, *sim.ground.crotch()])


def linearized(sim, saved: int, torque: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, bool]:
    """(A (16, 16), B (16, 6), whether the knee's stop engaged in a perturbed step) of the one-step map.

    At a saved state with the step's applied ``torque`` (6,); ``scale`` multiplies :data:`HALF_STEPS`.
    """
    sim.restore(saved)
    x0, u0 = _state(sim), np.asarray(torque, dtype=float)
    half = np.repeat(np.array(HALF_STEPS[:4]) * scale, [6, 6, 2, 2])
    columns, stopped = [], False
    for i in range(STATE + 6):
        h = half[i] if i < STATE else HALF_STEPS[4] * scale
        ends = []
        for sign in (1.0, -1.0):
            x, u = x0.copy(), u0.copy()
            if i < STATE:
                x[i] += sign * h
            else:
                u[i - STATE] += sign * h
            sim.restore(saved)
            sim.reset_state(x[:6], x[6:12], x[12:])
            sim.step(u.tolist())
            stopped |= sim.stop_engaged
            ends.append(_state(sim))
        columns.append((ends[0] - ends[1]) / (2.0 * h))
    jac = np.column_stack(columns)
    return jac[:, :STATE], jac[:, STATE:], stopped


def smooth(jacobian: tuple[np.ndarray, np.ndarray], wider: tuple[np.ndarray, np.ndarray],
           tolerance: float = 0.05) -> bool:
    """Whether the (A, B) of two half-step scales agree: each entry within ``tolerance`` of its column's largest."""
    for narrow, wide in zip(jacobian, wider, strict=True):
        if np.any(np.abs(narrow - wide) > tolerance * np.abs(narrow).max(axis=0, keepdims=True)):
            return False
    return True


def walk_and_linearize(preset: str, strides: int, seed: int) -> dict:
    """The preset's continuous strides, and at every step the linearized map and what the step was."""
    env = make_env("walk_nominal", continuous=True)
    try:
        recorder = Recorder(env, OpenClosedILC.for_env(env, tuned_config("open_closed", ground=PRESETS[preset])))
        records = evaluate(recorder, env, strides, seed=seed)
        params = env.unwrapped.params
        limits = np.asarray([*params.artificial.torque_limits, *params.bionic.torque_limits], dtype=float)
        sim, out = env.unwrapped.sim, []
        for record, saved in zip(records, recorder.saved, strict=True):
            trial, steps = record.trial, []
            for n in range(trial["steps"]):
                torque = np.asarray(trial["torque"][n], dtype=float)
                a, b, stopped = linearized(sim, saved[n], torque)
                a3, b3, stopped3 = linearized(sim, saved[n], torque, scale=3.0)
                steps.append({"a": a, "b": b, "smooth": smooth((a, b), (a3, b3)) and not (stopped or stopped3),
                              "stance": bool(trial["grf_vertical"][n][1] > 0.0),
                              "free": np.abs(torque) < limits - 1e-9})
            for state in saved:
                sim.remove(state)
            out.append({"stride": record.iteration, "rms_deg": record.rms_deg,
                        "saturated_sign_flips": int(trial["saturated_sign_flips"].sum()), "steps": steps})
        gains = {name: feedback_gains(env, name) for name in PRESETS}
        return {"strides": out, "gains": gains}
    finally:
        env.close()


def closed_loop(strides: list[dict], gains: np.ndarray) -> dict:
    """The gains ``gains`` closing every linearized step: flip-mode stance steps and growth per stride."""
    flips, stance_steps, smooth_steps, growth = 0, 0, 0, []
    for stride in strides:
        maps = [(s["a"] - s["b"] @ (gains * s["free"][:, None]), s) for s in stride["steps"]]
        for m, s in maps:
            if not s["stance"]:
                continue
            stance_steps += 1
            if not s["smooth"]:
                continue
            smooth_steps += 1
            eig = np.linalg.eigvals(m)
            real = eig[np.abs(eig.imag) < 1e-9].real
            flips += int(real.size > 0 and real.min() < -1.0)
        best = 0.0
        for n in range(len(maps) - WINDOW + 1):
            window = maps[n:n + WINDOW]
            if not all(s["smooth"] for _, s in window):
                continue
            product = np.eye(STATE)
            for m, _ in window:
                product = m @ product
            best = max(best, float(np.abs(np.linalg.eigvals(product)).max()) ** (1.0 / WINDOW))
        growth.append(best)
    return {"stance_steps": stance_steps, "smooth_stance_steps": smooth_steps,
            "stance_steps_with_eigenvalue_below_minus_1": flips, "growth_per_step": growth}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the bionic leg's feedback loop on linearized stance models")
    parser.add_argument("--strides", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/stance_loop.json"))
    args = parser.parse_args(argv)
    if args.strides < 1:
        parser.error("--strides must be a positive integer")
    result = {"strides": args.strides, "seed": args.seed, "half_steps": HALF_STEPS, "window": WINDOW,
              "trajectories": {}}
    for walked in PRESETS:
        run = walk_and_linearize(walked, args.strides, args.seed)
        entry = result["trajectories"][walked] = {
            "saturated_sign_flips": [s["saturated_sign_flips"] for s in run["strides"]],
            "rms_deg": [s["rms_deg"] for s in run["strides"]],
            "gains": {name: g.tolist() for name, g in run["gains"].items()},
            "closed_by": {name: closed_loop(run["strides"], g) for name, g in run["gains"].items()}}
        print(f"\nstrides walked with the {walked} preset (walk_nominal, continuous, seed {args.seed}): "
              f"saturated sign flips per stride {entry['saturated_sign_flips']}")
        for name, c in entry["closed_by"].items():
            print(f"  closed by the {name} preset's gains: {c['stance_steps_with_eigenvalue_below_minus_1']} of "
                  f"{c['smooth_stance_steps']} smooth stance steps (of {c['stance_steps']}) with an eigenvalue "
                  f"below -1; growth per step over {WINDOW} smooth steps, per stride (0: no such window): "
                  + " ".join(f"{g:.2f}" for g in c["growth_per_step"]))
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
