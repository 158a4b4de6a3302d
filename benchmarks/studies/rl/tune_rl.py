"""A small grid search of the RL hyperparameters on tuning seeds that no reported result uses.

Each configuration of the grid trains one agent with :func:`brhl_baselines.train_rl.main` for a short
budget on training seed 10 (the shipped models use 0-2) and is scored by the last point of its learning
curve, on evaluation seeds 50-54 (the leaderboard's are 0-4; the memory variants' training evaluation
uses 100-102): E_RMS of the trial (for the variants that see the previous trial: at the last of
``eval_iterations`` mismatch iterations). The table of ``rl_hyperparameters.yaml`` is the centre of the
grid; every configuration is that table with the grid's values put in. Results, with every curve, go to
``benchmarks/results/tune_rl.json``; the script prints the ranking and does not change the YAML table
(a winner becomes a shipped configuration only by retraining at the full budget).

Grid: learning rate in {1e-4, 3e-4, 1e-3} x network width in {64, 128} (two hidden layers).

    python benchmarks/studies/rl/tune_rl.py [--algo ppo] [--variant torque] [--steps 100000] [--workers 1]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from brhl_baselines.rl import ALGORITHMS, VARIANTS, hyperparameters, uses_memory

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

TUNING_TRAINING_SEED = 10
TUNING_EVAL_SEEDS = (50, 51, 52, 53, 54)
LEARNING_RATES = (1e-4, 3e-4, 1e-3)
WIDTHS = (64, 128)
RESULTS = Path(__file__).resolve().parents[1] / "results" / "tune_rl.json"


def grid(algo: str, variant: str) -> list[dict]:
    """The configurations searched: the YAML table's, with each grid point's values put in."""
    base = hyperparameters(algo, variant)
    out = []
    for lr, width in itertools.product(LEARNING_RATES, WIDTHS):
        policy_kwargs = dict(base.get("policy_kwargs", {})) | {"net_arch": [width, width]}
        out.append({"learning_rate": lr, "policy_kwargs": policy_kwargs})
    return out


def train_one(job: tuple[str, str, int, int, dict, str]) -> dict:
    """Train one configuration on the tuning seeds; its settings, curve and score."""
    import torch

    from brhl_baselines.train_rl import Settings, main

    torch.set_num_threads(1)
    algo, variant, steps, eval_every, extra, out = job
    settings = Settings(algo=algo, variant=variant, seed=TUNING_TRAINING_SEED, steps=steps, eval_every=eval_every,
                        eval_seeds=TUNING_EVAL_SEEDS, eval_iterations=10, out=Path(out), progress=False,
                        extra=extra, command="python benchmarks/studies/rl/tune_rl.py")
    rec = main(settings)
    return {"extra": extra, "score_rms_deg": rec["final_rms_deg"], "best_rms_deg": rec["best_rms_deg"],
            "wall_s": rec["wall_s"], "curve": rec["curve"]}


def label(extra: dict) -> str:
    """A short name of a configuration."""
    return f"lr {extra['learning_rate']:g}, net {extra['policy_kwargs']['net_arch']}"


def run(argv: list[str] | None = None) -> dict:
    """Search the grid for one algorithm and variant; save and print the ranking."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo")
    parser.add_argument("--variant", choices=VARIANTS, default="torque")
    parser.add_argument("--steps", type=int, default=100_000, help="training steps per configuration")
    parser.add_argument("--eval-every", type=int, default=125, help="episodes between evaluations")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--runs", type=Path, default=Path("runs/tune_rl"), help="folder of the trained agents")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be a positive integer; got {args.steps}")
    start = time.perf_counter()
    jobs = [(args.algo, args.variant, args.steps, args.eval_every, extra, str(args.runs))
            for extra in grid(args.algo, args.variant)]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(train_one, jobs))
    results.sort(key=lambda r: r["score_rms_deg"])
    report = {"algo": args.algo, "variant": args.variant, "steps": args.steps,
              "training_seed": TUNING_TRAINING_SEED, "eval_seeds": list(TUNING_EVAL_SEEDS),
              "score": ("E_RMS at the last of 10 mismatch iterations" if uses_memory(args.variant)
                        else "E_RMS of one nominal trial") + ", mean over the evaluation seeds, end of training",
              "table": {"learning_rate": hyperparameters(args.algo, args.variant)["learning_rate"],
                        "net_arch": hyperparameters(args.algo, args.variant).get("policy_kwargs", {}).get("net_arch")},
              "wall_s": time.perf_counter() - start, "results": results}
    previous = json.loads(args.out.read_text()) if args.out.is_file() else {}
    previous[f"{args.algo}_{args.variant}"] = report
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(previous, indent=1) + "\n")
    print(f"{args.algo} {args.variant}, {args.steps} steps per configuration, {report['wall_s']:.0f} s; "
          f"the YAML table: lr {report['table']['learning_rate']:g}, net {report['table']['net_arch']}")
    for r in results:
        print(f"  {label(r['extra']):28s} E_RMS {r['score_rms_deg']:.2f} deg "
              f"(best on the curve {r['best_rms_deg']:.2f})")
    print(f"saved {args.out}")
    return report


if __name__ == "__main__":
    run()
