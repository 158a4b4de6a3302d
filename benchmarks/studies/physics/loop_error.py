"""How far the bionic knee's four-bar opens, and how far the knee passes its stops, under hard drive.

The four-bar is a tree closed by a point-to-point constraint (:mod:`brhl_gym.sim`); ``info["loop_error"]``
is the gap at the closing pivot D. This script drives the registered environment with families of
actions that reach the knee's stops (flexion 100 deg, extension -5 deg, :func:`brhl_gym.robot.params.bionic_leg`)
and prints, per family, the loop error's maximum and 99th percentile over all steps, the knee's range,
how far it went beyond its stops, and how far ``info["icr"]`` strayed from the linkage's closed-form ICR
at the reported knee angle (:func:`brhl_gym.robot.fourbar.icr`).

| family | actions |
|---|---|
| ``zero`` | all zero, one trial |
| ``random`` | uniform in the action space, 5 trials, seeded |
| ``flexion`` | full flexion torque on the knee, [0, 1, 0], one trial |
| ``extension`` | full extension torque on the knee, [0, -1, 0], one trial |
| ``bang_bang`` | knee +1 and -1 alternating every 40 steps, one trial |
| ``random_all`` | as ``random``, with ``actuated="all"`` (6 actions, no master) |

    python benchmarks/studies/physics/loop_error.py [--out benchmarks/results/loop_error.json] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env
from brhl_gym.robot import fourbar

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

RANDOM_TRIALS = 5
"""Trials of each random family."""
BANG_BANG_STEPS = 40
"""Steps between the knee's sign changes in the ``bang_bang`` family."""
FAMILIES = ("zero", "random", "flexion", "extension", "bang_bang", "random_all")
"""The action families, in the order printed."""


def _policy(family: str, n_actions: int, rng: np.random.Generator):
    """The family's action (float32, shape (n_actions,)) as a function of the step index."""
    def knee(value: float) -> np.ndarray:
        a = np.zeros(n_actions, dtype=np.float32)
        a[1] = value
        return a

    if family == "zero":
        return lambda n: np.zeros(n_actions, dtype=np.float32)
    if family in ("random", "random_all"):
        return lambda n: rng.uniform(-1.0, 1.0, n_actions).astype(np.float32)
    if family == "flexion":
        return lambda n: knee(1.0)
    if family == "extension":
        return lambda n: knee(-1.0)
    if family == "bang_bang":
        return lambda n: knee(1.0 if (n // BANG_BANG_STEPS) % 2 == 0 else -1.0)
    raise ValueError(f"unknown family {family!r}; expected one of {FAMILIES}")


def trials_of(family: str) -> int:
    """How many trials a family runs."""
    return RANDOM_TRIALS if family.startswith("random") else 1


def family_env(family: str):
    """The registered environment that a family drives (``actuated="all"`` for ``random_all``)."""
    return make_env("nominal", actuated="all" if family == "random_all" else "bionic")


def family_steps(env, family: str, seed: int = 0):
    """Drive ``env`` through the family's trials; yield ``(info, terminated)`` after every step.

    While the caller holds a step, the simulator is in that step's state (read PyBullet there if need be).
    """
    policy = _policy(family, env.action_space.shape[0], np.random.default_rng(seed))
    env.reset(seed=seed)
    for k in range(trials_of(family)):
        if k:
            env.reset()
        n = 0
        while True:
            _, _, terminated, truncated, info = env.step(policy(n))
            n += 1
            yield info, terminated
            if terminated or truncated:
                break


def run_family(family: str, seed: int = 0) -> dict:
    """Drive one family's trials and summarize loop error (mm), knee angle (deg) and ICR error (mm)."""
    env = family_env(family)
    leg = env.unwrapped.params.bionic
    lo, hi = leg.joint_limits[1]
    trials = trials_of(family)
    loop, knee, icr_error, reasons = [], [], [], []
    for info, _ in family_steps(env, family, seed):
        phi = info["knee_angle"]
        loop.append(info["loop_error"])
        knee.append(phi)
        icr_error.append(float(np.linalg.norm(info["icr"] - fourbar.icr(leg.fourbar, phi))))
        if "trial" in info:
            reasons.append(info.get("termination_reason"))
    env.close()
    loop_mm, knee_deg = np.array(loop) * 1e3, np.degrees(knee)
    beyond = max(0.0, float(np.max(np.array(knee) - hi)), float(np.max(lo - np.array(knee))))
    return {
        "trials": trials, "steps": len(loop),
        "terminated": sum(r is not None for r in reasons),
        "termination_reasons": sorted({r for r in reasons if r is not None}),
        "loop_error_max_mm": float(loop_mm.max()), "loop_error_p99_mm": float(np.percentile(loop_mm, 99)),
        "knee_min_deg": float(knee_deg.min()), "knee_max_deg": float(knee_deg.max()),
        "beyond_stops_deg": math.degrees(beyond),
        "icr_error_max_mm": float(np.nanmax(icr_error)) * 1e3,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the four-bar's loop error and the knee's stops under hard drive")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/loop_error.json"))
    parser.add_argument("--seed", type=int, default=0, help="seed of the environment and the random actions")
    args = parser.parse_args(argv)
    env = make_env("nominal")
    lo, hi = (math.degrees(x) for x in env.unwrapped.params.bionic.joint_limits[1])
    env.close()
    result = {"seed": args.seed, "knee_stops_deg": [lo, hi], "families": {}}
    print(f"knee stops {lo:.1f} .. {hi:.1f} deg")
    print(f"{'family':<12} {'trials':>6} {'loop max mm':>11} {'p99 mm':>7} {'knee range deg':>15} "
          f"{'beyond deg':>10} {'ICR err mm':>10} {'ended':>5}")
    for family in FAMILIES:
        r = run_family(family, args.seed)
        result["families"][family] = r
        print(f"{family:<12} {r['trials']:>6} {r['loop_error_max_mm']:>11.2f} {r['loop_error_p99_mm']:>7.2f} "
              f"{r['knee_min_deg']:>7.1f}..{r['knee_max_deg']:<6.1f} {r['beyond_stops_deg']:>10.2f} "
              f"{r['icr_error_max_mm']:>10.2f} {r['terminated']:>5}")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
