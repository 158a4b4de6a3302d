"""Retrain the RL models shipped in ``baselines/brhl_baselines/models/`` with their recorded budgets: one command.

    python -m brhl_baselines.ship_models [--only ppo_residual,sac_torque] [--workers 2]

Each model is trained by :func:`brhl_baselines.train_rl.main` with seed 0 and the budget below, saved as
``baselines/brhl_baselines/models/<algo>_<variant>.zip`` with its record (command, budget, learning curve on the ILC
axis, throughput) in the ``.json`` beside it.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from brhl_baselines.rl import MODELS
from brhl_baselines.train_rl import Settings, main

MEMORY = {"steps": 1_000_000, "eval_every": 200, "eval_iterations": 10, "eval_seeds": (100, 101, 102)}
"""The memory variants' budget and evaluation: 1 M steps, 10 mismatch iterations on seeds the benchmark does
not use, every 200 episodes."""
BUDGETS: dict[tuple[str, str], dict] = {
    ("ppo", "torque"): {"steps": 1_000_000, "eval_every": 200},
    ("ppo", "residual"): {"steps": 1_000_000, "eval_every": 200},
    ("sac", "torque"): {"steps": 300_000, "eval_every": 200},
    ("sac", "residual"): {"steps": 300_000, "eval_every": 200},
    ("td3", "torque"): {"steps": 300_000, "eval_every": 200},
    ("td3", "residual"): {"steps": 300_000, "eval_every": 200},
    ("ppo", "memory"): MEMORY, ("ppo", "residual_memory"): MEMORY,
    ("ppo", "increment"): MEMORY | {"steps": 2_000_000},  # 1 M, then resumed to 2 M
    ("ppo", "learned_gain"): MEMORY | {"eval_iterations": 30},
}
"""The training settings of each shipped model (:class:`~brhl_baselines.train_rl.Settings` fields; the
budget in episodes of 160 steps, or in steps)."""


def train_one(key: tuple[str, str]) -> dict:
    """Train and save one shipped model."""
    import torch

    torch.set_num_threads(1)  # one model per core
    algo, variant = key
    settings = {"eval_every": 10} | BUDGETS[key]
    return main(Settings(algo=algo, variant=variant, seed=0, out=Path("runs"), save=MODELS / f"{algo}_{variant}.zip",
                         progress=False, command=f"python -m brhl_baselines.ship_models --only {algo}_{variant}",
                         **settings))


def run(argv: list[str] | None = None) -> list[dict]:
    """Train the selected shipped models, ``workers`` at a time."""
    parser = argparse.ArgumentParser(description="retrain the shipped RL models")
    parser.add_argument("--only", type=lambda s: [tuple(x.split("_", 1)) for x in s.split(",")], default=None,
                        help="comma-separated algo_variant names (default: all)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    keys = args.only or list(BUDGETS)
    unknown = [k for k in keys if k not in BUDGETS]
    if unknown:
        parser.error(f"unknown models {unknown}; known: {['_'.join(k) for k in BUDGETS]}")
    with ProcessPoolExecutor(args.workers) as pool:
        return list(pool.map(train_one, keys))


if __name__ == "__main__":
    run()
