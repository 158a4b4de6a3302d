"""Torque PPO on gaits outside its training, against PD: issue 30's second target for ``ppo_dr``.

``ppo_dr`` trained on Winter's gait alone, under the combined scenario's disturbances; ``ppo`` on Winter's
gait, nominal. Every gait of :data:`common.OUT_OF_DISTRIBUTION` (time warps, amplitudes and offsets beyond
the experiment distribution's, fixed with the learned ILC law's study) lies outside both. Each entry runs
K = 30 trials on each of those gaits, on the nominal and the 10 % mismatched plant family, experiment seeds
0-2 (:func:`common.ood_curve`); the training seeds of an agent (``<agent>__seed<k>``) are its replicates.

Per entry: E@K per gait, the mean over the 24 experiments per training seed, the two-level 95 % interval
of that mean (training seeds x experiments), and its ratio to PD's mean. The target: ``ppo_dr``'s mean
E@K at most half PD's. The tuned open-closed ILC is shown beside them. Nothing here chooses anything.
Saves ``benchmarks/results/ood_gaits.json``.

    python benchmarks/studies/evaluation/ood_gaits.py [--workers 2] [--iterations 30] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from brhl_benchmarks.entries import ENTRIES, base_entry
from brhl_benchmarks.provenance import save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import OOD_PLANTS, OOD_SEEDS, OUT_OF_DISTRIBUTION, RESULTS, ood_curve, two_level_mean  # noqa: E402,I001

AGENTS = ("ppo_dr", "ppo")
"""The RL agents, each with every shipped training seed."""
REFERENCES = ("pd", "open_closed_ilc")
ITERATIONS = 30
TARGET_RATIO = 0.5
"""``ppo_dr``'s mean E@K over PD's, at most."""


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--iterations", type=int, default=ITERATIONS, help="trials K of each experiment")
    p.add_argument("--out", type=Path, default=RESULTS / "ood_gaits.json")
    args = p.parse_args(argv)
    if args.iterations < 1 or args.workers < 1:
        p.error(f"--iterations and --workers must be positive integers; got {args.iterations}, {args.workers}")
    entries = [e for e in ENTRIES if base_entry(e) in AGENTS] + list(REFERENCES)
    experiments = [(g, plant, s) for g in OUT_OF_DISTRIBUTION for plant in OOD_PLANTS for s in OOD_SEEDS]
    jobs = [(e, *x) for e in entries for x in experiments]
    with ProcessPoolExecutor(args.workers) as pool:
        curves = list(pool.map(ood_curve, *zip(*jobs, strict=True), [args.iterations] * len(jobs), chunksize=4))
    final = {job: curve[-1] for job, curve in zip(jobs, curves, strict=True)}
    stacks: dict[str, list[list[float]]] = {}
    for e in entries:  # (training seeds x experiments) per agent, seed 0 first
        stacks.setdefault(base_entry(e), []).append([final[(e, *x)] for x in experiments])
    pd_mean = float(np.mean(stacks["pd"]))
    out = {}
    for name, rows in stacks.items():
        stack = np.array(rows)
        out[name] = {"training_seeds": len(stack), "eK_deg_mean": round(float(stack.mean()), 4),
                     "eK_deg_ci95": [round(v, 4) for v in two_level_mean(stack)] if len(stack) > 1 else None,
                     "eK_deg_per_training_seed": stack.mean(axis=1).round(4).tolist(),
                     "eK_deg_per_gait": {g: round(float(stack[:, [i for i, x in enumerate(experiments) if x[0] == g]]
                                                         .mean()), 4) for g in OUT_OF_DISTRIBUTION},
                     "ratio_to_pd": round(float(stack.mean()) / pd_mean, 3)}
        ci = out[name]["eK_deg_ci95"]
        print(f"{name:16s} E@{args.iterations} {out[name]['eK_deg_mean']:.3f} deg {ci or ''} over {len(stack)} "
              f"training seed(s) x {len(experiments)} experiments; / PD {out[name]['ratio_to_pd']:.3f}")
    met = out["ppo_dr"]["ratio_to_pd"] <= TARGET_RATIO
    print(f"ppo_dr's E@{args.iterations} / PD's: {out['ppo_dr']['ratio_to_pd']:.3f} "
          f"(target <= {TARGET_RATIO}): {met}")
    result = {"command": "python benchmarks/studies/evaluation/ood_gaits.py", "iterations": args.iterations,
              "gaits": list(OUT_OF_DISTRIBUTION), "plants": list(OOD_PLANTS), "seeds": list(OOD_SEEDS),
              "target": f"ppo_dr's mean E@K <= {TARGET_RATIO} x PD's", "met": bool(met), "entries": out}
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
