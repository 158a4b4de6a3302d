"""What PyBullet's constraint solver costs per physics step, by workload and solver setting (a script).

The leaderboard's overhead factor divides by a raw control-step cost measured on a trial of small random
actions (:func:`brhl_benchmarks.step_cost.raw_step_seconds`), while its cells track the gait. This
measures why the two differ: ``stepSimulation``'s time per control step on Track-v0 with the ideal knee,

* ``random``: the runner's raw-cost workload, uniformly random actions in [-0.3, 0.3];
* ``tracking``: the tuned open-closed ILC learning the gait for 5 iterations (``damper_brake``'s),

at the environment's defaults (``solver_iterations`` 200, ``solver_residual`` 1e-7, PyBullet's) and with
fewer iterations or a coarser residual, the velocity error at which the solver stops before its last
iteration. What a setting costs in accuracy: the four-bar's largest loop-closure error, the tracking
workload's E_RMS at its first and last iteration, how many of its trials ended early (the first block's),
and how far its joint angles and E_RMS lie from a converged solve of the same workload (1000 iterations,
residual 1e-12; PyBullet is deterministic, so one run of each suffices). Blocks alternate between the
settings so that machine noise hits them alike; times are medians over blocks, ratios medians of the
blocks' ratios. Also the runner's raw control-step cost on this machine, the scale of the absolute times.

    python benchmarks/studies/perf/solver_cost.py [--blocks 7] [--iterations 200,100,50] [--residuals 1e-5,1e-4,1e-3]
        [--out benchmarks/results/solver_cost.json]

A setting's key is its iteration count, with ``@residual`` where the residual is not the default
(``"200@0.0001"``); residuals are tried at the first iteration count.
"""

from __future__ import annotations

import argparse
import math
import sys
from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym
from brhl_benchmarks.overhead import raw_step_seconds
from brhl_benchmarks.provenance import cpu_name, save_json
from brhl_gym.sim import SOLVER_RESIDUAL

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import make_knee_env as make, random_trials, step_simulation_timer, tracking_trials, workload_cost  # noqa: E402, I001

DEFAULT_ITERATIONS = (200, 100, 50)
DEFAULT_RESIDUALS = (1e-5, 1e-4, 1e-3)
CONVERGED = (1000, 1e-12)
"""(iterations, residual) of the converged solve that the settings' accuracy is measured against."""
WORKLOADS = {"random": partial(random_trials, amplitude=0.3), "tracking": tracking_trials}


def run_workload(env, workload: str, physics: dict[str, float]) -> dict:
    """One pass of ``workload`` on ``env``: us per control step of ``env.step`` and of ``stepSimulation``.

    ``physics``: the running sums of :func:`brhl_benchmarks.step_split.step_simulation_timer`. Also the
    largest loop error, every trial's E_RMS and joint angles (rad, stacked, for the comparison with the
    converged solve) and how many trials ended early.
    """
    cost, infos = workload_cost(WORKLOADS[workload](env), physics)
    trials = [info for info in infos if "trial" in info]
    return {**cost, "loop_error_max_mm": max(info["loop_error"] for info in infos) * 1e3,
            "rms_deg": [info["trial"]["rms_deg"] for info in trials],
            "terminated_trials": sum("termination_reason" in info for info in trials),
            "q": np.concatenate([info["trial"]["q"] for info in trials])}


def setting_key(iterations: int, residual: float) -> str:
    """The setting's key in the results: ``"200"``, or ``"200@0.0001"`` off the default residual."""
    return str(iterations) if residual == SOLVER_RESIDUAL else f"{iterations}@{residual:g}"


def settings_of(counts: tuple[int, ...], residuals: tuple[float, ...]) -> list[tuple[int, float]]:
    """(iterations, residual) pairs: each count at the default residual, then each residual at the first count."""
    pairs = [(n, SOLVER_RESIDUAL) for n in counts] + [(counts[0], r) for r in residuals]
    return list(dict.fromkeys(pairs))


def deviation(run: dict, converged: dict) -> dict:
    """How far a run's joint angles (deg, all 6, every step) and E_RMS (deg) lie from the converged solve's."""
    n = min(len(run["q"]), len(converged["q"]))
    m = min(len(run["rms_deg"]), len(converged["rms_deg"]))
    return {"max_joint_deviation_deg": float(np.degrees(np.abs(run["q"][:n] - converged["q"][:n]).max())),
            "max_rms_deviation_deg": float(np.abs(np.subtract(run["rms_deg"][:m], converged["rms_deg"][:m])).max())}


def measure(settings: list[tuple[int, float]], blocks: int) -> dict:
    """Per workload and solver setting: times, their ratio to the first setting's, and accuracy."""
    keys = [setting_key(n, r) for n, r in settings]
    envs = {k: make(None, solver_iterations=n, solver_residual=r) for k, (n, r) in zip(keys, settings, strict=True)}
    runs: dict[str, dict[str, list[dict]]] = {w: {k: [] for k in keys} for w in WORKLOADS}
    with step_simulation_timer() as physics:
        for _ in range(blocks):
            for workload in WORKLOADS:
                for k, env in envs.items():
                    runs[workload][k].append(run_workload(env, workload, physics))
        reference = make(None, solver_iterations=CONVERGED[0], solver_residual=CONVERGED[1])
        converged = {w: run_workload(reference, w, physics) for w in WORKLOADS}
        reference.close()
    for env in envs.values():
        env.close()
    out: dict[str, dict] = {"converged": {"solver_iterations": CONVERGED[0], "solver_residual": CONVERGED[1],
                                          "loop_error_max_mm": {w: converged[w]["loop_error_max_mm"]
                                                                for w in WORKLOADS}}}
    for workload, by_setting in runs.items():
        base = np.array([r["step_simulation_us"] for r in by_setting[keys[0]]])
        rows = {}
        for k, samples in by_setting.items():
            sim = np.array([r["step_simulation_us"] for r in samples])
            rows[k] = {
                "env_step_us": float(np.median([r["env_step_us"] for r in samples])),
                "step_simulation_us": float(np.median(sim)),
                "step_simulation_ratio": float(np.median(sim / base)),
                "loop_error_max_mm": max(r["loop_error_max_mm"] for r in samples),
                "rms_deg_first_last": [samples[0]["rms_deg"][0], samples[0]["rms_deg"][-1]],
                "terminated_trials": samples[0]["terminated_trials"],
                **deviation(samples[0], converged[workload]),
            }
        out[workload] = rows
    out["tracking_over_random"] = {  # per block: both workloads ran in it, on the same env
        k: float(np.median([t["step_simulation_us"] / r["step_simulation_us"]
                            for t, r in zip(runs["tracking"][k], runs["random"][k], strict=True)]))
        for k in keys}
    return out


def _counts(text: str) -> tuple[int, ...]:
    try:
        counts = tuple(int(v) for v in text.split(","))
    except ValueError:
        counts = ()
    if not counts or min(counts) < 1:
        raise argparse.ArgumentTypeError(f"expected comma-separated positive integers such as 200,100,50; got {text!r}")
    return counts


def _residuals(text: str) -> tuple[float, ...]:
    refusal = argparse.ArgumentTypeError(f"expected comma-separated positive velocity errors in m/s such as "
                                         f"1e-5,1e-4 (or nothing); got {text!r}")
    try:
        values = tuple(float(v) for v in text.split(",")) if text else ()
    except ValueError:
        raise refusal from None
    if any(not (math.isfinite(v) and v > 0) for v in values):
        raise refusal
    return values


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="PyBullet's solver cost by workload and solver setting")
    parser.add_argument("--blocks", type=int, default=7, help="alternating timing blocks (default 7)")
    parser.add_argument("--iterations", type=_counts, default=DEFAULT_ITERATIONS,
                        help="solver iteration counts, the first the reference (default 200,100,50)")
    parser.add_argument("--residuals", type=_residuals, default=DEFAULT_RESIDUALS,
                        help="solver residuals (m/s) tried at the first count (default 1e-5,1e-4,1e-3; '' none)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/solver_cost.json"))
    args = parser.parse_args(argv)
    if args.blocks < 1:
        parser.error(f"--blocks must be a positive integer; got {args.blocks}")
    reference = gym.make("BRHL/Track-v0")
    raw_us = raw_step_seconds(reference) * 1e6  # the runner's raw cost, for the absolute times' scale
    reference.close()
    result = {"machine": {"cpu": cpu_name(), "brhl_gym": brhl_gym.__version__}, "raw_step_us": raw_us,
              "blocks": args.blocks, **measure(settings_of(args.iterations, args.residuals), args.blocks)}
    print(f"raw Track-v0 control step (the runner's measurement): {raw_us:.1f} us")
    for workload in WORKLOADS:
        for k, row in result[workload].items():
            first, last = row["rms_deg_first_last"]
            learned = (f"; E_RMS {first:.2f} -> {last:.2f} deg, {row['terminated_trials']} trial(s) ended early"
                       if workload == "tracking" else "")
            print(f"{workload:8s} {k:>10s}: stepSimulation {row['step_simulation_us']:6.1f} us "
                  f"({row['step_simulation_ratio']:.2f}x), env.step {row['env_step_us']:6.1f} us per control "
                  f"step; loop error up to {row['loop_error_max_mm']:.2f} mm{learned}; from the converged solve: "
                  f"joints {row['max_joint_deviation_deg']:.3f} deg, E_RMS {row['max_rms_deviation_deg']:.4f} deg")
    for k, ratio in result["tracking_over_random"].items():
        print(f"{k}: tracking's stepSimulation is {ratio:.2f}x random actions'")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
