"""Speed and memory of brhl-gym, measured as ratios in one run and saved as JSON (a script, not a test).

1. ``env.step`` against the raw PyBullet work it wraps (:mod:`brhl_benchmarks.step_cost`), unwrapped and
   through ``gym.make``; targets 1.15x and 1.25x.
2. One ILC iteration with the tuned open-closed ILC: the controller's own work (``predict`` and
   ``end_trial``) as a fraction of the iteration; target at most 10 %.
3. ``gym.make_vec`` throughput (steps/s) with 1 and 2 async workers.
4. The benchmark runner on one small protocol with 1 and 2 workers; target a speed-up of at least 1.8.
5. Resident memory over 1000 episodes in one environment; target growth under 20 MB.
6. ``env.step`` with the MR-damper knee (Bingham and Bouc-Wen) against the ideal knee, under random actions
   and under the leaderboard's ILC tracking the gait (:mod:`brhl_benchmarks.damper_brake`); targets 1.3x
   (Bingham) and 1.5x (Bouc-Wen).
7. A Walk-v0 step against a Track-v0 step.

    python benchmarks/studies/perf/perf.py [--out benchmarks/results/perf.json] [--episodes 1000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym
from brhl_baselines.presets import make_ilc
from brhl_benchmarks.execute import run_cells
from brhl_benchmarks.protocol import Protocol
from brhl_benchmarks.provenance import cpu_name, save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import study  # noqa: E402, I001

step_cost, damper_brake = study("perf/step_cost"), study("physics/damper_brake")


def rss_mb() -> float:
    """Resident set size of this process (MB), from /proc."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def ilc_overhead(iterations: int = 10) -> dict:
    """Wall time of tuned open-closed ILC iterations and the share spent in the controller."""
    env = gym.make("BRHL/Track-v0")
    ctrl = make_ilc(env, "open_closed", "tuned")
    obs, _ = env.reset(seed=0)
    total = controller = 0.0
    for k in range(iterations):
        if k:
            obs, _ = env.reset()
        ctrl.begin_trial()
        start = time.perf_counter()
        while True:
            t = time.perf_counter()
            action, _ = ctrl.predict(obs)
            controller += time.perf_counter() - t
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        t = time.perf_counter()
        ctrl.end_trial(info["trial"])
        controller += time.perf_counter() - t
        total += time.perf_counter() - start
    env.close()
    return {"iteration_s": total / iterations, "controller_share": controller / total, "target": 0.10}


def vector_throughput(num_envs: int, steps: int = 3200) -> float:
    """Environment steps per second of ``gym.make_vec`` in async mode with ``num_envs`` workers."""
    envs = gym.make_vec("BRHL/Track-v0", num_envs=num_envs, vectorization_mode="async")
    envs.reset(seed=0)
    actions = np.zeros((num_envs, 3), np.float32)
    for _ in range(20):
        envs.step(actions)
    start = time.perf_counter()
    for _ in range(steps // num_envs):
        envs.step(actions)
    rate = (steps // num_envs) * num_envs / (time.perf_counter() - start)
    envs.close()
    return rate


def runner_speedup() -> dict:
    """The same small protocol with 1 and 2 workers."""
    protocol = Protocol(("pd", "open_closed_ilc"), ("nominal", "white_noise"), (0, 1, 2, 3), 10)
    times = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            run_cells(protocol.cells(), Path(out), workers=workers, progress=False)
            times[workers] = time.perf_counter() - start
    return {"cells": len(protocol.cells()), "seconds_1_worker": times[1], "seconds_2_workers": times[2],
            "speedup": times[1] / times[2], "target": 1.8}


def memory_growth(episodes: int) -> dict:
    """RSS after a warm-up of 20 episodes and after ``episodes`` more, in one environment."""
    env = gym.make("BRHL/Track-v0")
    zero = np.zeros(3, np.float32)

    def episode() -> None:
        env.reset()
        while not any(env.step(zero)[2:4]):
            pass

    env.reset(seed=0)
    for _ in range(20):
        episode()
    before = rss_mb()
    for _ in range(episodes):
        episode()
    after = rss_mb()
    env.close()
    return {"episodes": episodes, "rss_before_mb": before, "rss_after_mb": after, "growth_mb": after - before,
            "target_mb": 20.0}


RIGS = {"track": ("BRHL/Track-v0", {}), "walk": ("BRHL/Walk-v0", {})}
"""The rigs timed by :func:`variant_cost`: the fixed crotch and the walking boom."""


def variant_cost(variants: dict[str, tuple[str, dict]], blocks: int = 5, scale: float = 0.5) -> dict:
    """``env.step`` (us) of each variant (env id, arguments) under the same random actions, blocks alternating."""
    envs = {name: gym.make(env_id, **kwargs) for name, (env_id, kwargs) in variants.items()}
    actions = np.random.default_rng(0).uniform(-scale, scale, (160, 3)).astype(np.float32)
    times: dict[str, list[float]] = {name: [] for name in envs}
    for env in envs.values():
        env.reset(seed=0)
    for _ in range(blocks):
        for name, env in envs.items():
            times[name].append(step_cost.env_trial(env, actions))
    for env in envs.values():
        env.close()
    us = {name: float(np.median(t) * 1e6) for name, t in times.items()}
    first = next(iter(us))
    return {"us_per_step": us, f"ratio_to_{first}": {name: us[name] / us[first] for name in us}}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="speed and memory of brhl-gym")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/perf.json"))
    parser.add_argument("--episodes", type=int, default=1000, help="episodes of the memory run")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        step = step_cost.main(["--blocks", "10", "--out", str(Path(tmp) / "step.json")])
    result = {
        "machine": {"cpu": cpu_name(), "brhl_gym": brhl_gym.__version__},
        "step": {"us_per_step": step["us_per_step"], "ratio_unwrapped": step["ratio_unwrapped"],
                 "ratio_wrapped": step["ratio_wrapped"], "target_unwrapped": 1.15, "target_wrapped": 1.25},
        "ilc": ilc_overhead(),
        "make_vec_steps_per_s": {"1": vector_throughput(1), "2": vector_throughput(2)},
        "runner": runner_speedup(),
        "memory": memory_growth(args.episodes),
        "knee_actuator": {w: damper_brake.cost_and_passivity(w, blocks=5) for w in damper_brake.WORKLOADS},
        "rig": variant_cost(RIGS, scale=0.1) | {"target_walk_ratio": 1.5},
    }
    ilc, runner, mem = result["ilc"], result["runner"], result["memory"]
    print(f"ILC iteration {ilc['iteration_s'] * 1e3:.1f} ms, controller share {ilc['controller_share']:.1%} "
          f"(target <= 10 %)")
    print(f"make_vec async: {result['make_vec_steps_per_s']['1']:.0f} steps/s with 1 worker, "
          f"{result['make_vec_steps_per_s']['2']:.0f} with 2")
    print(f"runner: {runner['seconds_1_worker']:.1f} s with 1 worker, {runner['seconds_2_workers']:.1f} s with 2: "
          f"speed-up {runner['speedup']:.2f} (target >= 1.8)")
    print(f"memory: {mem['rss_before_mb']:.1f} MB -> {mem['rss_after_mb']:.1f} MB over {mem['episodes']} episodes "
          f"(growth {mem['growth_mb']:.1f} MB, target < 20 MB)")
    for workload, rows in result["knee_actuator"].items():
        print(f"knee actuator, {workload}: MR damper step {rows['bingham_hybrid']['ratio_to_ideal']:.2f}x the ideal "
              f"knee's (Bingham, target <= 1.3), {rows['bouc_wen_hybrid']['ratio_to_ideal']:.2f}x (Bouc-Wen, <= 1.5)")
    rig = result["rig"]["ratio_to_track"]
    print(f"rig: a Walk-v0 step {rig['walk']:.2f}x a Track-v0 step (target <= 1.5)")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
