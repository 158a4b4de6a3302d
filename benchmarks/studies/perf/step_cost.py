"""Cost of ``env.step`` against the raw PyBullet work it wraps, measured as ratios in one run.

Raw work = what one control step asks of PyBullet on the same model and client: the torque command and
``stepSimulation`` for each substep, then the joint and link state reads, with no Python around them
beyond the calls. The env is timed unwrapped and through ``gym.make`` (Gymnasium's default wrappers).
Blocks of trials alternate between the three so that machine noise hits them alike; the ratios are
medians over blocks. Targets: unwrapped at most 1.15x the raw cost, through ``gym.make`` at most 1.25x.

    python benchmarks/studies/perf/step_cost.py [--blocks 15] [--out benchmarks/results/step_cost.json]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet as pb

import brhl_gym
from brhl_benchmarks.overhead import raw_trial, recorded_torques
from brhl_benchmarks.provenance import cpu_name, save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py


def env_trial(env, actions: np.ndarray) -> float:
    """Seconds per ``step`` call over one trial (the reset is not timed).

    A trial that ends early (a fall on the walking rig) ends the timing there.
    """
    env.reset()
    steps = 0
    start = time.perf_counter()
    for a in actions:
        steps += 1
        if any(env.step(a)[2:4]):
            break
    return (time.perf_counter() - start) / steps


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="env.step cost against raw PyBullet")
    parser.add_argument("--blocks", type=int, default=15, help="alternating measurement blocks (default 15)")
    parser.add_argument("--trials", type=int, default=3, help="trials per block and variant (default 3)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/step_cost.json"))
    args = parser.parse_args(argv)

    wrapped = gym.make("BRHL/Track-v0")
    env = wrapped.unwrapped
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (env.n_steps, 3)).astype(np.float32)
    torques = recorded_torques(env, actions)
    n = env.n_steps
    times = {"raw": [], "unwrapped": [], "wrapped": []}
    for _ in range(args.blocks):
        for name in times:
            total = 0.0
            for _ in range(args.trials):
                if name == "raw":
                    env.reset()
                    total += raw_trial(env.sim, torques) / n
                elif name == "unwrapped":
                    total += env_trial(env, actions)
                else:
                    total += env_trial(wrapped, actions)
            times[name].append(total / args.trials)
    raw = np.array(times["raw"])
    result = {
        "machine": {"cpu": cpu_name(), "cores": os.cpu_count(), "python": platform.python_version(),
                    "brhl_gym": brhl_gym.__version__, "pybullet": pb.getAPIVersion()},
        "steps_per_trial": n,
        "us_per_step": {k: float(np.median(v) * 1e6) for k, v in times.items()},
        "ratio_unwrapped": float(np.median(np.array(times["unwrapped"]) / raw)),
        "ratio_wrapped": float(np.median(np.array(times["wrapped"]) / raw)),
        "target_unwrapped": 1.15,
        "target_wrapped": 1.25,
    }
    wrapped.close()
    print(f"raw PyBullet    {result['us_per_step']['raw']:8.1f} us/step")
    print(f"env (unwrapped) {result['us_per_step']['unwrapped']:8.1f} us/step  ratio {result['ratio_unwrapped']:.3f}")
    print(f"env (gym.make)  {result['us_per_step']['wrapped']:8.1f} us/step  ratio {result['ratio_wrapped']:.3f}")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
