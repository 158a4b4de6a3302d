"""Where a control step's time goes: the parts of a leaderboard cell, and of a damper-knee step.

Two measurements, each timed per call with ``time.perf_counter`` around the methods (a wrapper adds
well under a microsecond per call):

* ``cells``: one nominal cell of each of a few entries, as the leaderboard runs it (30 iterations by
  default): the wrapped ``env.step``, and inside it the simulator's ``step`` (torque and motor commands,
  ``stepSimulation``) and ``read``; the controller's ``predict``, ``env.reset``, and ``end_trial``;
  each in us per control step.
* ``damper``: ``damper_brake``'s tracking workload (the tuned open-closed ILC, 5 iterations) with the
  ideal knee and the MR damper of each model, hybrid brake: ``env.step`` and the ``stepSimulation``
  calls inside it, in us per control step, the median over rounds.

Also how much slower the observation is right after the physics of a step than when called again at once
(``obs_after_physics_us`` / ``obs_again_us``): the caches that ``stepSimulation`` evicted; and for each
entry's cell the PyBullet calls timed inside its trials against their replay (:func:`physics_in_trial`),
with the raw Track-v0 step of the same run (``raw_step_us``).

    python benchmarks/studies/perf/step_split.py [--entries pd,open_closed_ilc,ppo,ppo_learned_gain]
        [--rounds 5] [--out benchmarks/results/step_split.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from brhl_benchmarks.overhead import raw_step_seconds
from brhl_benchmarks.provenance import cpu_name, save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import make_knee_env as make, step_simulation_timer, timed, tracking_trials, workload_cost  # noqa: E402, I001

DEFAULT_ENTRIES = ("pd", "open_closed_ilc", "ppo", "ppo_learned_gain")


def cell_split(entry: str, iterations: int = 30, scenario: str = "nominal", seed: int = 0) -> dict:
    """The time of each part of one cell, in us per control step (see the module docstring)."""
    from brhl_baselines.contract import evaluate
    from brhl_benchmarks.entries import resolve
    from brhl_benchmarks.scenarios import make_env

    env = make_env(scenario)
    controller = resolve(entry)(env)
    totals: dict[str, float] = defaultdict(float)
    raw = env.unwrapped
    timed(env, "step", totals, "env.step (wrapped)")
    timed(env, "reset", totals, "env.reset")
    timed(raw.sim, "step", totals, "sim.step")
    timed(raw.sim, "read", totals, "sim.read")
    timed(controller, "predict", totals, "predict")
    if hasattr(controller, "end_trial"):
        timed(controller, "end_trial", totals, "end_trial")
    start = time.perf_counter()
    records = evaluate(controller, env, iterations, seed=seed)
    wall = time.perf_counter() - start
    env.close()
    steps = sum(r.trial["steps"] for r in records)
    return {"steps": steps, "evaluate_us": wall / steps * 1e6} | {k: v / steps * 1e6 for k, v in totals.items()}


def physics_in_trial(entry: str, iterations: int = 30, scenario: str = "nominal", seed: int = 0) -> dict:
    """One board cell (:func:`brhl_benchmarks.execute.run_cell`) with every PyBullet call it records timed.

    ``in_trial_us``: the recorded calls' time inside the cell's trials, per control step; ``replayed_us``: the
    same calls replayed raw after the last trial (the board's measure of the cell's own physics, through the
    same timers); ``cell_us``: the whole cell's time per control step. In-trial above replayed is physics
    slowed by the Python between the calls; the cell above in-trial is the Python itself.
    """
    import pybullet as pb

    from brhl_benchmarks.execute import run_cell
    from brhl_benchmarks.overhead import RECORDED
    from brhl_benchmarks.protocol import Cell

    cell = Cell(entry, scenario, seed, iterations)
    run_cell(cell)  # warm: imports, caches
    spent: dict[str, float] = defaultdict(float)
    originals = {name: timed(pb, name, spent, "pybullet") for name in RECORDED}
    try:
        start = time.perf_counter()
        _, arrays, physics = run_cell(cell)
        wall = time.perf_counter() - start
    finally:
        for name, function in originals.items():
            setattr(pb, name, function)
    steps_per_trial = len(arrays["first_time"])
    replayed = physics["physics_step_s"]
    in_trial = (spent["pybullet"] - replayed * steps_per_trial) / (iterations * steps_per_trial)
    return {"in_trial_us": in_trial * 1e6, "replayed_us": replayed * 1e6,
            "cell_us": wall / (iterations * steps_per_trial) * 1e6}


def damper_split(rounds: int = 5) -> dict:
    """``env.step`` and its ``stepSimulation`` calls (us per control step) along the damper's tracking workload."""
    variants = {"ideal": None, "bingham": "bingham", "bouc_wen": "bouc_wen"}
    samples: dict[str, list[tuple[float, float]]] = {name: [] for name in variants}
    with step_simulation_timer() as physics:
        for _ in range(rounds):
            for name, model in variants.items():
                env = make(model)
                cost, _ = workload_cost(tracking_trials(env), physics)
                samples[name].append((cost["env_step_us"], cost["step_simulation_us"]))
                env.close()
    out = {}
    for name, values in samples.items():
        v = np.array(values)
        out[name] = {"env_step_us": float(np.median(v[:, 0])), "step_simulation_us": float(np.median(v[:, 1])),
                     "rest_us": float(np.median(v[:, 0] - v[:, 1]))}
    return out


def observation_after_physics(trials: int = 10) -> tuple[float, float]:
    """The observation's cost (us) right after the physics of a step and when called again at once (medians).

    Timed inside ``env.step``, between the simulator's step and its state read (the observation there is the
    previous step's: the cost, not the value, is what counts).
    """
    import gymnasium as gym

    import brhl_gym  # noqa: F401

    env = gym.make("BRHL/Track-v0").unwrapped
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (env.n_steps, 3)).astype(np.float32)
    after, again = [], []
    sim_step = env.sim.step

    def step_then_observe(*args, **kwargs):
        sim_step(*args, **kwargs)
        start = time.perf_counter()
        env._get_obs()
        middle = time.perf_counter()
        env._get_obs()
        after.append(middle - start)
        again.append(time.perf_counter() - middle)

    env.sim.step = step_then_observe
    for _ in range(trials):
        env.reset()
        for action in actions:
            env.step(action)
    env.close()
    return float(np.median(after) * 1e6), float(np.median(again) * 1e6)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="where a control step's time goes")
    parser.add_argument("--entries", default=",".join(DEFAULT_ENTRIES), help="comma-separated leaderboard entries")
    parser.add_argument("--iterations", type=int, default=30, help="iterations of each cell (default 30)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of the damper workload (default 5)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/step_split.json"))
    args = parser.parse_args(argv)
    entries = [e for e in args.entries.split(",") if e]
    if not entries or args.iterations < 1 or args.rounds < 1:
        parser.error("--entries must name at least one entry; --iterations and --rounds must be positive")
    after, again = observation_after_physics()
    import gymnasium as gym

    raw_env = gym.make("BRHL/Track-v0")
    raw_us = raw_step_seconds(raw_env) * 1e6
    raw_env.close()
    result = {"machine": {"cpu": cpu_name()}, "raw_step_us": raw_us, "iterations": args.iterations,
              "cells": {e: cell_split(e, args.iterations) for e in entries},
              "physics_in_trial": {e: physics_in_trial(e, args.iterations) for e in entries},
              "damper": damper_split(args.rounds), "obs_after_physics_us": after, "obs_again_us": again}
    print(f"raw Track-v0 step {raw_us:.1f} us")
    for entry, parts in result["cells"].items():
        print(f"{entry}: " + ", ".join(f"{k} {v:.1f}" for k, v in parts.items() if k != "steps") + " us/step")
    for entry, parts in result["physics_in_trial"].items():
        print(f"{entry}: PyBullet calls {parts['in_trial_us']:.1f} us/step in the trials, {parts['replayed_us']:.1f} "
              f"replayed; the cell {parts['cell_us']:.1f} us/step")
    for name, parts in result["damper"].items():
        print(f"damper {name}: env.step {parts['env_step_us']:.1f} us, stepSimulation "
              f"{parts['step_simulation_us']:.1f} us, rest {parts['rest_us']:.1f} us per control step")
    print(f"observation: {after:.1f} us right after a physics step, {again:.1f} us again")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
