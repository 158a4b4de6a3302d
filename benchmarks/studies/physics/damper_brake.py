"""The MR-damper knee's brake in PyBullet: its cost against the ideal knee, and its passivity, per formulation.

For each damper model (Bingham, Bouc-Wen) and each brake of :data:`brhl_gym.knee_actuator.BRAKES` (the
velocity motor at every physics step, ``"motor"``, or only where one step of the damper could stop the
joint, ``"hybrid"``), two workloads:

* ``random``: uniformly random actions in [-0.5, 0.5] (those of ``python benchmarks/studies/perf/perf.py``); the
  damper holds the knee still most of the time;
* ``tracking``: the leaderboard's tuned open-closed ILC learning the gait for 5 iterations, as in its
  ``mr_damper`` scenario.

Per variant: ``env.step`` (us, the controller not timed; the median over blocks) and its ratio to the ideal
knee on the same workload (the median of the blocks' ratios), blocks alternating between the variants so
that machine noise hits them alike; the share of
physics steps braked explicitly; and the passivity figures from the work read back from PyBullet
(``info["knee_power"]``): the largest positive work of a control step and the sum of the positive work,
each as a fraction of the trial's dissipated energy (the worst trial).

Also the bound behind ``"hybrid"``: the knee's flexion acceleration per unit knee torque, measured by a
torque impulse on the drive joint from saved states along both workloads, on Track-v0 and Walk-v0,
nominal and with the leaderboard's parameter mismatch, against
:data:`brhl_gym.knee_actuator.KNEE_INVERSE_INERTIA_BOUND`.

    python benchmarks/studies/physics/damper_brake.py [--blocks 5] [--out benchmarks/results/damper_brake.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet as pb

import brhl_gym
from brhl_benchmarks.provenance import cpu_name, save_json
from brhl_benchmarks.scenarios import SCENARIOS
from brhl_gym.knee_actuator import BRAKES, KNEE_INVERSE_INERTIA_BOUND

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import WORKLOADS, make_knee_env as make  # noqa: E402, I001

MODELS = ("bingham", "bouc_wen")
IMPULSE_NM = 5.0




def count_explicit(knee) -> list[int]:
    """Counts [explicit, all] of the damper's physics steps, kept by wrapping ``knee``'s own decision."""
    counts = [0, 0]
    substep, brakes_explicitly = knee.substep, knee.brakes_explicitly

    def counted_substep(rate: float) -> float:
        counts[1] += 1
        return substep(rate)

    def counted_decision(torque: float, rate: float) -> bool:
        explicit = brakes_explicitly(torque, rate)
        counts[0] += explicit
        return explicit

    knee.substep, knee.brakes_explicitly = counted_substep, counted_decision
    return counts


def passivity(infos: list[dict], control_dt: float) -> dict:
    """The positive work of the damper, per trial, as fractions of the trial's dissipated energy (worst trial)."""
    trials, current = [], []
    for info in infos:
        current.append(info)
        if "trial" in info:
            trials.append(current)
            current = []
    worst_step = worst_sum = 0.0
    for trial in trials:
        work = np.array([i["knee_power"] for i in trial]) * control_dt
        dissipated = trial[-1]["damper_energy"]
        positive = np.maximum(work, 0.0)
        worst_step = max(worst_step, float(positive.max() / dissipated))
        worst_sum = max(worst_sum, float(positive.sum() / dissipated))
    return {"trials": len(trials), "max_step_positive_work_fraction": worst_step,
            "positive_work_fraction": worst_sum}


def cost_and_passivity(workload: str, blocks: int) -> dict:
    """Step cost, explicit share and passivity of every variant on one workload."""
    variants = {"ideal": (None, "hybrid")} | {f"{m}_{b}": (m, b) for m in MODELS for b in BRAKES}
    envs = {name: make(model, brake) for name, (model, brake) in variants.items()}
    counts = {name: count_explicit(env.unwrapped.knee) for name, env in envs.items() if variants[name][0]}
    seconds: dict[str, list[float]] = {name: [] for name in envs}
    infos: dict[str, list[dict]] = {name: [] for name in envs}
    for block in range(blocks):
        for name, env in envs.items():
            steps = list(WORKLOADS[workload](env))
            seconds[name].append(sum(t for _, t in steps) / len(steps))
            if block == 0:
                infos[name] = [info for info, _ in steps]
    us = {name: float(np.median(t) * 1e6) for name, t in seconds.items()}
    ideal = np.array(seconds["ideal"])
    result = {}
    for name, env in envs.items():
        # the ratio within each block, then the median: a slow spell of the machine hits both sides of a ratio
        row = {"us_per_step": us[name], "ratio_to_ideal": float(np.median(np.array(seconds[name]) / ideal))}
        if name in counts:
            row["explicit_share"] = counts[name][0] / counts[name][1]
            row |= passivity(infos[name], env.unwrapped.control_dt)
        result[name] = row
        env.close()
    return result


def knee_inverse_inertia(env, workload: str, every: int = 5) -> list[float]:
    """The knee's flexion acceleration per unit knee torque (rad/s^2 per N m) at states along ``workload``.

    From a saved state, one physics step with and one without an extra drive torque of
    :data:`IMPULSE_NM`: the drive rate's difference over the impulse is the drive joint's inverse inertia,
    r^2 times the knee's.
    """
    raw = env.unwrapped
    sim = raw.sim
    cid, body, drive, substeps = sim.client, sim.body, sim.actuated[4], sim.substeps
    values = []
    for n, _ in enumerate(WORKLOADS[workload](env)):
        if n % every:
            continue
        state = sim.save()
        rates = []
        sim.substeps = 1
        try:
            for extra in (0.0, IMPULSE_NM):
                sim.restore(state)
                sim.step([0.0, 0.0, 0.0, 0.0, extra, 0.0])
                rates.append(pb.getJointState(body, drive, physicsClientId=cid)[1])
        finally:
            sim.substeps = substeps
        sim.restore(state)
        sim.remove(state)
        ratio = raw._drive_ratio(raw._state.q[4])
        values.append((rates[1] - rates[0]) / (IMPULSE_NM * sim.physics_dt) / ratio**2)
    return values


def inertia_bound() -> dict:
    """The largest measured knee inverse inertia per rig and plant, against the bound."""
    out = {}
    for env_id in ("BRHL/Track-v0", "BRHL/Walk-v0"):
        for plant in ("nominal", "mismatch"):
            env = gym.make(env_id, disturbances=SCENARIOS[plant].disturbances)
            values = [v for w in WORKLOADS for v in knee_inverse_inertia(env, w)]
            env.close()
            out[f"{env_id} {plant}"] = {"states": len(values), "max": float(np.max(values)),
                                        "median": float(np.median(values))}
    largest = max(v["max"] for v in out.values())
    return {"measured": out, "largest": largest, "bound": KNEE_INVERSE_INERTIA_BOUND,
            "margin": KNEE_INVERSE_INERTIA_BOUND / largest}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the MR-damper knee's brake: cost and passivity")
    parser.add_argument("--blocks", type=int, default=5, help="alternating timing blocks (default 5)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/damper_brake.json"))
    args = parser.parse_args(argv)
    result = {"machine": {"cpu": cpu_name(), "brhl_gym": brhl_gym.__version__},
              "workloads": {w: cost_and_passivity(w, args.blocks) for w in WORKLOADS},
              "inverse_inertia": inertia_bound(),
              "targets": {"bingham_ratio": 1.3, "bouc_wen_ratio": 1.5}}
    for workload, rows in result["workloads"].items():
        print(f"{workload}: ideal knee {rows['ideal']['us_per_step']:.1f} us/step")
        for name, row in rows.items():
            if name == "ideal":
                continue
            print(f"  {name:18s} {row['us_per_step']:7.1f} us/step  {row['ratio_to_ideal']:.2f}x ideal  "
                  f"explicit {row['explicit_share']:5.1%}  positive work: largest step "
                  f"{row['max_step_positive_work_fraction']:.2e}, sum {row['positive_work_fraction']:.2e} "
                  f"of the dissipated")
    bound = result["inverse_inertia"]
    print(f"knee inverse inertia: largest measured {bound['largest']:.1f} rad/s^2 per N m, bound "
          f"{bound['bound']:.0f} (margin {bound['margin']:.2f})")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
