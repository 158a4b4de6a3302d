"""What PyBullet's constraint solver costs per physics step, by workload and iteration count (a script).

The leaderboard's overhead factor divides by a raw control-step cost measured on a trial of small random
actions (:func:`brhl_benchmarks.step_cost.raw_step_seconds`), while its cells track the gait. This
measures why the two differ: ``stepSimulation``'s time per control step on Track-v0 with the ideal knee,

* ``random``: the runner's raw-cost workload, uniformly random actions in [-0.3, 0.3];
* ``tracking``: the tuned open-closed ILC learning the gait for 5 iterations (``damper_brake``'s),

at the environment's default of 200 solver iterations (``solver_iterations``) and at fewer, with what the
fewer cost in accuracy: the four-bar's largest loop-closure error, the tracking workload's E_RMS at its
first and last iteration and how many of its trials ended early (the first block's). Blocks alternate
between the iteration counts so that machine noise hits them alike; times are medians over blocks,
ratios medians of the blocks' ratios. Also the runner's raw control-step cost on this machine, the scale
of the absolute times.

    python -m brhl_benchmarks.solver_cost [--blocks 7] [--iterations 200,100,50]
        [--out benchmarks/results/solver_cost.json]
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym
from brhl_benchmarks.damper_brake import make, random_trials, tracking_trials
from brhl_benchmarks.report import cpu_name, save_json
from brhl_benchmarks.step_cost import raw_step_seconds
from brhl_benchmarks.step_split import step_simulation_timer

DEFAULT_ITERATIONS = (200, 100, 50)
WORKLOADS = {"random": partial(random_trials, amplitude=0.3), "tracking": tracking_trials}


def run_workload(env, workload: str, physics: dict[str, float]) -> dict:
    """One pass of ``workload`` on ``env``: us per control step of ``env.step`` and of ``stepSimulation``.

    ``physics``: the running sums of :func:`brhl_benchmarks.step_split.step_simulation_timer`.
    """
    physics["stepSimulation"], total, steps, loop_error, rms, ended = 0.0, 0.0, 0, 0.0, [], 0
    for info, seconds in WORKLOADS[workload](env):
        total, steps = total + seconds, steps + 1
        loop_error = max(loop_error, info["loop_error"])
        if "trial" in info:
            rms.append(info["trial"]["rms_deg"])
            ended += "termination_reason" in info
    return {"env_step_us": total / steps * 1e6, "step_simulation_us": physics["stepSimulation"] / steps * 1e6,
            "loop_error_max_mm": loop_error * 1e3, "rms_deg": rms, "terminated_trials": ended}


def measure(counts: tuple[int, ...], blocks: int) -> dict:
    """Per workload and solver iteration count: times, their ratio to the first count's, and accuracy."""
    envs = {n: make(None, solver_iterations=n) for n in counts}
    runs: dict[str, dict[int, list[dict]]] = {w: {n: [] for n in counts} for w in WORKLOADS}
    with step_simulation_timer() as physics:
        for _ in range(blocks):
            for workload in WORKLOADS:
                for n, env in envs.items():
                    runs[workload][n].append(run_workload(env, workload, physics))
    for env in envs.values():
        env.close()
    out: dict[str, dict] = {}
    for workload, by_count in runs.items():
        base = np.array([r["step_simulation_us"] for r in by_count[counts[0]]])
        rows = {}
        for n, samples in by_count.items():
            sim = np.array([r["step_simulation_us"] for r in samples])
            rows[str(n)] = {
                "env_step_us": float(np.median([r["env_step_us"] for r in samples])),
                "step_simulation_us": float(np.median(sim)),
                "step_simulation_ratio": float(np.median(sim / base)),
                "loop_error_max_mm": max(r["loop_error_max_mm"] for r in samples),
                "rms_deg_first_last": [samples[0]["rms_deg"][0], samples[0]["rms_deg"][-1]],
                "terminated_trials": samples[0]["terminated_trials"],
            }
        out[workload] = rows
    out["tracking_over_random"] = {  # per block: both workloads ran in it, on the same env
        str(n): float(np.median([t["step_simulation_us"] / r["step_simulation_us"]
                                 for t, r in zip(runs["tracking"][n], runs["random"][n], strict=True)]))
        for n in counts}
    return out


def _counts(text: str) -> tuple[int, ...]:
    try:
        counts = tuple(int(v) for v in text.split(","))
    except ValueError:
        counts = ()
    if not counts or min(counts) < 1:
        raise argparse.ArgumentTypeError(f"expected comma-separated positive integers such as 200,100,50; got {text!r}")
    return counts


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="PyBullet's solver cost by workload and iteration count")
    parser.add_argument("--blocks", type=int, default=7, help="alternating timing blocks (default 7)")
    parser.add_argument("--iterations", type=_counts, default=DEFAULT_ITERATIONS,
                        help="solver iteration counts, the first the reference (default 200,100,50)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/solver_cost.json"))
    args = parser.parse_args(argv)
    if args.blocks < 1:
        parser.error(f"--blocks must be a positive integer; got {args.blocks}")
    reference = gym.make("BRHL/Track-v0")
    raw_us = raw_step_seconds(reference) * 1e6  # the runner's raw cost, for the absolute times' scale
    reference.close()
    result = {"machine": {"cpu": cpu_name(), "brhl_gym": brhl_gym.__version__}, "raw_step_us": raw_us,
              "blocks": args.blocks, **measure(args.iterations, args.blocks)}
    print(f"raw Track-v0 control step (the runner's measurement): {raw_us:.1f} us")
    for workload in WORKLOADS:
        for n, row in result[workload].items():
            first, last = row["rms_deg_first_last"]
            learned = (f"; E_RMS {first:.2f} -> {last:.2f} deg, {row['terminated_trials']} trial(s) ended early"
                       if workload == "tracking" else "")
            print(f"{workload:8s} {n:>4s} iterations: stepSimulation {row['step_simulation_us']:6.1f} us "
                  f"({row['step_simulation_ratio']:.2f}x), env.step {row['env_step_us']:6.1f} us per control "
                  f"step; loop error up to {row['loop_error_max_mm']:.2f} mm{learned}")
    for n, ratio in result["tracking_over_random"].items():
        print(f"{n} iterations: tracking's stepSimulation is {ratio:.2f}x random actions'")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
