"""Select the leaderboard's norm-optimal ILC (its Q-filter and input weight) on tuning seeds.

Grid: Q-filter cutoff in {10, 20, 30, 50 Hz, none} x input weight Rw in {1e-8, 1e-7, 1e-6} / (N m)^2,
with the tuned open-closed ILC's feedback gains (both laws start from the same first trial). Every
configuration runs K = 30 iterations on the tuning runs: ``nominal`` (seed 1000), ``white_noise`` (1001,
1002) and ``mismatch`` (1000, 1001: the Q-filter is there for the plant the model does not know); the
leaderboard's seeds are 0-4. Selection: the fewest mean iterations to settle below 2 deg (stay below to
iteration K; K + 1 when a run does not settle), ties broken by the lower mean E_RMS at iteration K. The
best goes to ``baselines/brhl_baselines/norm_optimal_tuned.json``, which
:func:`brhl_baselines.presets.norm_optimal_config` reads; every score and curve to
``benchmarks/results/tune_norm_optimal.json``.

    python benchmarks/studies/tuning/tune_norm_optimal.py [--workers 2] [--iterations 30]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from brhl_baselines.norm_optimal import NormOptimalConfig, NormOptimalILC
from brhl_baselines.presets import NORM_OPTIMAL_TUNED_PATH, tuned_config, write_preset
from brhl_benchmarks.metrics import settled_at

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import tuning_curves  # noqa: E402, I001

TUNING_RUNS = (("nominal", 1000), ("white_noise", 1001), ("white_noise", 1002), ("mismatch", 1000), ("mismatch", 1001))
"""(scenario, seed) of every tuning run; the leaderboard's seeds are 0-4."""
Q_FILTERS_HZ = (10.0, 20.0, 30.0, 50.0, None)
R_WEIGHTS = (1e-8, 1e-7, 1e-6)
RESULTS = Path(__file__).resolve().parents[1] / "results" / "tune_norm_optimal.json"


def grid() -> list[NormOptimalConfig]:
    """The configurations searched, with the tuned open-closed ILC's feedback."""
    tuned = tuned_config("open_closed")
    base = NormOptimalConfig(gamma=tuned.gamma, gamma_d=tuned.gamma_d)
    return [replace(base, q_filter_hz=q, r_weight=rw) for q, rw in itertools.product(Q_FILTERS_HZ, R_WEIGHTS)]


def score(config: NormOptimalConfig, iterations: int) -> dict:
    """Run ``config`` on every tuning run; its curves and score (a blown-up trial never counts as below)."""
    curves = tuning_curves(lambda env: NormOptimalILC.for_env(env, config), TUNING_RUNS, iterations)
    settled = [settled_at(c) or iterations + 1 for c in curves]
    return {"config": asdict(config), "iterations_to_settle": float(np.mean(settled)),
            "final_rms_deg": float(np.mean([c[-1] for c in curves])), "curves": curves}


def select(scores: list[dict]) -> list[dict]:
    """``scores`` ordered best first by the rule of the module docstring."""
    return sorted(scores, key=lambda s: (s["iterations_to_settle"], s["final_rms_deg"]))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--out", type=Path, default=NORM_OPTIMAL_TUNED_PATH)
    parser.add_argument("--all-out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error(f"--iterations must be a positive integer; got {args.iterations}")
    start = time.perf_counter()
    configs = grid()
    with ProcessPoolExecutor(args.workers) as pool:
        scores = select(list(pool.map(score, configs, [args.iterations] * len(configs))))
    best = scores[0]
    keys = ("config", "iterations_to_settle", "final_rms_deg")
    result = {"procedure": __doc__.split("\n\n")[1].replace("\n", " "), "runs": TUNING_RUNS,
              "iterations": args.iterations, "best": best["config"], "searched": len(configs),
              "ranking": [{k: s[k] for k in keys} for s in scores], "wall_s": time.perf_counter() - start}
    write_preset("norm_optimal", result, args.out)
    args.all_out.parent.mkdir(parents=True, exist_ok=True)
    args.all_out.write_text(json.dumps(scores) + "\n")
    for s in scores:
        c = s["config"]
        print(f"Q {c['q_filter_hz'] or 'none'!s:>5} Hz, Rw {c['r_weight']:g}: settles at "
              f"{s['iterations_to_settle']:.1f}, final {s['final_rms_deg']:.3f} deg")
    print(f"best: Q {best['config']['q_filter_hz']} Hz, Rw {best['config']['r_weight']:g} "
          f"({result['wall_s']:.0f} s); saved {args.out} and {args.all_out}")
    return result


if __name__ == "__main__":
    main()
