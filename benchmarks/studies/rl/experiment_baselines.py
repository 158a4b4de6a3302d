"""What the fixed controllers score on ``BRHL/Experiment-v0``: the marks a meta-RL agent must beat.

Draws experiments from the default training distribution (``TRAINING_DISTRIBUTION``, seeds 3000 on:
training seeds that no board cell or tuning run uses) and runs each controller through the experiment
env itself, K = 30 trials an episode: the tuned open-closed ILC (learning from trial to trial through its
``end_trial`` hook, fed the env's ``info["trial"]``), PD feedback and zero torque (neither learns). Per
experiment: the drawn task, each controller's E_RMS curve (``trial_rms_deg``, deg) and its return (the
experiment env's, the sum over all K trials). Saves ``benchmarks/results/experiment_baselines.json``.

    python benchmarks/studies/rl/experiment_baselines.py [--experiments 12] [--trials 30]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import brhl_gym  # noqa: F401  (registers BRHL/Experiment-v0)
from brhl_baselines.feedback import PDController
from brhl_baselines.presets import make_ilc
from brhl_gym.envs.experiment import BRHLExperimentEnv

RESULTS = Path(__file__).resolve().parents[2] / "results"
FIRST_SEED = 3000
"""The first experiment seed: above the board's seeds (0-9) and the tuning seeds (1000-1002)."""


class _Zero:
    """No torque at all: the return of doing nothing."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(3, np.float32), None


def controllers(env: BRHLExperimentEnv) -> dict:
    """The controllers for the experiment under way, sized for its Track-v0 environment."""
    return {"ilc_open_closed_tuned": make_ilc(env.track, "open_closed", "tuned"),
            "pd": PDController.for_env(env.track), "zero": _Zero()}


def run(env: BRHLExperimentEnv, name: str, seed: int) -> dict:
    """One experiment of ``seed`` with controller ``name``: its curve, blow-ups and return."""
    obs, _ = env.reset(seed=seed)
    ctrl = controllers(env)[name]
    for hook in ("forget", "begin_trial"):
        if hasattr(ctrl, hook):
            getattr(ctrl, hook)()
    curve, blown, total, start = [], 0, 0.0, time.perf_counter()
    while True:
        action, _ = ctrl.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        if "trial" in info:
            curve.append(info["trial_rms_deg"])
            blown += info["trial_blown_up"]
            if hasattr(ctrl, "end_trial"):
                ctrl.end_trial(info["trial"])
                ctrl.begin_trial()
        if terminated or truncated:
            break
    return {"rms_deg": curve, "blown_up": blown, "return": total, "wall_s": time.perf_counter() - start}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiments", type=int, default=12, help="experiments drawn (seeds 3000 on)")
    parser.add_argument("--trials", type=int, default=30, help="trials per experiment, K")
    parser.add_argument("--out", type=Path, default=RESULTS / "experiment_baselines.json")
    args = parser.parse_args(argv)
    env = BRHLExperimentEnv(trials=args.trials)
    names = ("ilc_open_closed_tuned", "pd", "zero")
    rows = []
    for seed in range(FIRST_SEED, FIRST_SEED + args.experiments):
        task = env.reset(seed=seed)[1]["task"]
        row = {"seed": seed, "task": task, **{name: run(env, name, seed) for name in names}}
        rows.append(row)
        print(seed, task["plant"], task["gait"], " ".join(
            f"{n}: E@1 {row[n]['rms_deg'][0]:.2f} E@K {row[n]['rms_deg'][-1]:.2f} R {row[n]['return']:.1f}"
            for n in names), flush=True)
    env.close()
    summary = {}
    for name in names:
        curves = np.array([r[name]["rms_deg"] for r in rows])
        summary[name] = {"median_rms_deg_at_1": float(np.median(curves[:, 0])),
                         "median_rms_deg_at_10": float(np.median(curves[:, min(9, args.trials - 1)])),
                         "median_rms_deg_at_K": float(np.median(curves[:, -1])),
                         "mean_return": float(np.mean([r[name]["return"] for r in rows])),
                         "blown_up_trials": int(sum(r[name]["blown_up"] for r in rows))}
    out = {"command": "python benchmarks/studies/rl/experiment_baselines.py "
                      f"--experiments {args.experiments} --trials {args.trials}",
           "distribution": env.distribution.name, "trials": args.trials, "summary": summary, "experiments": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
