"""Retrain the RL models shipped in ``baselines/brhl_baselines/models/`` with their recorded budgets: one command.

    python -m brhl_baselines.ship_models [--only ppo_residual,sac_torque] [--workers 2]
    python -m brhl_baselines.ship_models --recipe field --out runs/field [--seed 1]

Each model is trained by :func:`brhl_baselines.train_rl.main` with seed 0 and the budget below, saved as
``baselines/brhl_baselines/models/<algo>_<variant>.zip`` with its record (command, budget, learning curve on the ILC
axis, throughput) in the ``.json`` beside it.

``--recipe field`` trains instead as the field trains (issue 30): PPO with the table's ``dr`` preset (domain
randomization over the combined scenario's disturbances, normalized observations, a linearly decaying learning
rate, an initial log-std of -1); SAC and TD3 with rl-zoo3's PyBullet settings (the table's
``zoo`` preset) for 1 M steps; every one with the blow-up penalty, and the checkpoint chosen on the tuning seeds
and conditions (:data:`FIELD_EVALUATION`). It saves to ``--out`` (default ``runs/field``), never over the
shipped models.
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
FIELD_EVALUATION = {"eval_every": 200, "eval_seeds": (100, 101, 102),
                    "eval_conditions": ("nominal", "white_noise", "mismatch", "combined"), "keep_best": True}
"""How the field recipe evaluates and chooses: every 200 episodes, on seeds the benchmark does not use and four
tuning conditions (what the shipped ``ppo_dr`` used)."""
FIELD: dict[tuple[str, str], dict] = {
    **{("ppo", v): FIELD_EVALUATION | {"steps": 1_000_000, "preset": "dr"} for v in ("torque", "residual")},
    **{(a, v): FIELD_EVALUATION | {"steps": 1_000_000, "preset": "zoo", "extra": {"early_end_penalty": "observed"}}
       for a in ("sac", "td3") for v in ("torque", "residual")},
}
"""The field recipe's settings per model (the issue's "training as the field trains"). Its PPO torque model is the
shipped ``ppo_dr`` (``models/ppo_torque_dr``, trained by ``train_rl --preset dr`` with these settings)."""
RECIPES = {"shipped": BUDGETS, "field": FIELD}


def train_one(key: tuple[str, str], recipe: str = "shipped", out: Path | None = None, seed: int = 0) -> dict:
    """Train and save one model of ``recipe`` (the shipped ones into ``models/``, others into ``out``)."""
    import torch

    torch.set_num_threads(1)  # one model per core
    algo, variant = key
    settings = {"eval_every": 10} | RECIPES[recipe][key]
    name = f"{algo}_{variant}" if seed == 0 else f"{algo}_{variant}__seed{seed}"
    folder = MODELS if recipe == "shipped" and out is None else (out or Path("runs") / recipe)
    command = f"python -m brhl_baselines.ship_models --only {algo}_{variant}"
    if recipe != "shipped":
        command += f" --recipe {recipe} --out {folder} --seed {seed}"
    return main(Settings(algo=algo, variant=variant, seed=seed, out=Path("runs"), save=folder / f"{name}.zip",
                         progress=False, command=command, **settings))


def run(argv: list[str] | None = None) -> list[dict]:
    """Train the selected models of a recipe, ``workers`` at a time."""
    parser = argparse.ArgumentParser(description="retrain the shipped RL models")
    parser.add_argument("--only", type=lambda s: [tuple(x.split("_", 1)) for x in s.split(",")], default=None,
                        help="comma-separated algo_variant names (default: all)")
    parser.add_argument("--recipe", choices=tuple(RECIPES), default="shipped")
    parser.add_argument("--out", type=Path, default=None, help="folder of the models (not for the shipped recipe)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (the shipped recipe: 0)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    table = RECIPES[args.recipe]
    keys = args.only or list(table)
    unknown = [k for k in keys if k not in table]
    if unknown:
        parser.error(f"unknown models {unknown}; known: {['_'.join(k) for k in table]}")
    if args.recipe == "shipped" and (args.out is not None or args.seed != 0):
        parser.error("the shipped recipe trains seed 0 into models/: --out and --seed are for the other recipes")
    with ProcessPoolExecutor(args.workers) as pool:
        return list(pool.map(train_one, keys, [args.recipe] * len(keys), [args.out] * len(keys),
                             [args.seed] * len(keys)))


if __name__ == "__main__":
    run()
