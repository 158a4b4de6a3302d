"""What a board cell's "IQM [95 % CI]" covers: its actual coverage at n = 5 and n = 10 runs, by simulation.

A cell's interval (:func:`brhl_benchmarks.metrics.summary`) is scipy's percentile bootstrap (2000
resamples) of the IQM (``trim_mean(x, 0.25)``: with 5 runs the middle 3, with 10 the middle 6). Its
target is the population IQM, the mean of the population between its quartiles. Each trial draws n runs
from a population, computes the interval exactly as the board does (scipy's bootstrap, batched over the
trials), and counts whether it holds the population IQM. Beside the board's interval, two others on the
same draws:

* ``percentile_99``: the same bootstrap at a nominal 99 %, a wider level: how far widening goes (with
  5 runs no percentile interval reaches past the runs' range, which misses a symmetric population's
  centre with probability 2 / 2^5 = 6.25 %);
* ``tukey_mclaughlin_95``: the trimmed mean's t interval of Tukey & McLaughlin (1963, Sankhya A 25,
  331-352; as in Wilcox, "Introduction to Robust Estimation and Hypothesis Testing", sec. 4.4.1), with
  the same trimming: IQM +- t(0.975, h - 1) s_w sqrt(n) / h, h the runs kept and s_w the winsorized
  sample std.

Populations: normal; lognormal (sigma 0.5 and 1, right-skewed as errors are); ``board_shapes``, the
pooled shapes of the board's cells (each non-deterministic cell's E_RMS@K over its median); and
``board_cells``, each non-deterministic cell's own runs as a population of its own (a discrete one: a
draw repeats runs), summarized over the cells. The board's rows come from ``--board``'s results.csv.

    python benchmarks/studies/stats/cell_coverage.py [--board benchmarks/results/leaderboard] [--trials 2000]
        [--cell-trials 200] [--sizes 5,10] [--seed 0] [--out benchmarks/results/cell_coverage.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

from brhl_benchmarks.metrics import iqm
from brhl_benchmarks.provenance import cpu_name, git_commit, save_json
from brhl_benchmarks.results import parse_rows

RESAMPLES = 2000
"""Bootstrap resamples per interval, as the board's (:func:`brhl_benchmarks.metrics.summary`)."""
CHUNK = 250
"""Trials bootstrapped per scipy call (memory: CHUNK x RESAMPLES x n values)."""
METHODS = ("percentile_95", "percentile_99", "tukey_mclaughlin_95")
"""The intervals measured: the board's, the same at a wider level, and the trimmed-mean t interval."""


def percentile_intervals(samples: np.ndarray, level: float, rng: np.random.Generator) -> np.ndarray:
    """(trials x 2) percentile bootstrap intervals of each row's IQM, as the board computes one (scipy).

    A row whose runs are all equal has the point interval, as in :func:`~brhl_benchmarks.metrics.summary`.
    """
    out = np.empty((samples.shape[0], 2))
    for start in range(0, samples.shape[0], CHUNK):
        block = samples[start:start + CHUNK]
        res = stats.bootstrap((block,), iqm, confidence_level=level, n_resamples=RESAMPLES, method="percentile",
                              random_state=rng, vectorized=True, axis=-1)
        out[start:start + CHUNK] = np.column_stack([res.confidence_interval.low, res.confidence_interval.high])
    flat = np.ptp(samples, axis=1) == 0.0
    if flat.any():
        out[flat] = iqm(samples[flat], axis=1)[:, None]
    return out


def tukey_mclaughlin_intervals(samples: np.ndarray, level: float = 0.95) -> np.ndarray:
    """(trials x 2) Tukey-McLaughlin intervals of each row's trimmed mean, a quarter cut from each end."""
    n = samples.shape[1]
    g = int(0.25 * n)
    h = n - 2 * g
    x = np.sort(samples, axis=1)
    centre = x[:, g:n - g].mean(axis=1)
    winsorized = np.clip(x, x[:, [g]], x[:, [n - 1 - g]])
    se = winsorized.std(axis=1, ddof=1) * np.sqrt(n) / h
    half = stats.t.ppf(0.5 + level / 2, h - 1) * se
    return np.column_stack([centre - half, centre + half])


def coverage(samples: np.ndarray, target: float, rng: np.random.Generator) -> dict[str, float]:
    """The fraction of rows whose interval holds ``target``, per method of :data:`METHODS`."""
    intervals = {"percentile_95": percentile_intervals(samples, 0.95, rng),
                 "percentile_99": percentile_intervals(samples, 0.99, rng),
                 "tukey_mclaughlin_95": tukey_mclaughlin_intervals(samples)}
    return {m: float(np.mean((ci[:, 0] <= target) & (target <= ci[:, 1]))) for m, ci in intervals.items()}


def discrete_iqm(values) -> float:
    """The IQM of the population that puts equal mass on each value: its mean between its quartiles."""
    v = np.sort(np.asarray(values, dtype=float))
    edges = np.arange(v.size + 1) / v.size
    mass = np.clip(np.minimum(edges[1:], 0.75) - np.maximum(edges[:-1], 0.25), 0.0, None)
    return float(np.sum(v * mass) / 0.5)


def lognormal_iqm(sigma: float) -> float:
    """The IQM of lognormal(0, sigma): E[X; q25 < X < q75] / 0.5, E[X; X < b] = e^(s^2/2) Phi((ln b - s^2) / s)."""
    z = stats.norm.ppf(0.75)
    mass = stats.norm.cdf(z - sigma) - stats.norm.cdf(-z - sigma)
    return float(np.exp(sigma ** 2 / 2) * mass / 0.5)


def board_cells(folder: Path) -> list[np.ndarray]:
    """Each non-deterministic cell's E_RMS at the board's last iteration, over its seeds, from results.csv."""
    rows = parse_rows((folder / "results.csv").read_text())
    last = max(r["iteration"] for r in rows)
    cells: dict[tuple[str, str], dict[int, float]] = {}
    failed: set[tuple[str, str, int]] = {(r["entry"], r["scenario"], r["seed"]) for r in rows
                                         if r["status"].startswith("failed")}
    for r in rows:
        if r["iteration"] == last and (r["entry"], r["scenario"], r["seed"]) not in failed:
            cells.setdefault((r["entry"], r["scenario"]), {})[r["seed"]] = r["rms_deg"]
    out = [np.array(list(c.values())) for c in cells.values()]
    return [v for v in out if v.size > 1 and np.ptp(v) > 0.0]


def measure(board: Path, trials: int, cell_trials: int, sizes: list[int], seed: int) -> dict:
    """Coverage per population, size and method (see the module docstring)."""
    rng = np.random.default_rng(seed)
    cells = board_cells(board)
    shapes = np.concatenate([v / np.median(v) for v in cells])
    populations = {
        "normal": (lambda size: rng.standard_normal(size), 0.0),
        "lognormal_0.5": (lambda size: rng.lognormal(0.0, 0.5, size), lognormal_iqm(0.5)),
        "lognormal_1": (lambda size: rng.lognormal(0.0, 1.0, size), lognormal_iqm(1.0)),
        "board_shapes": (lambda size: rng.choice(shapes, size), discrete_iqm(shapes)),
    }
    result: dict = {"populations": {}, "board_cells": {"cells": len(cells)}}
    for name, (draw, target) in populations.items():
        result["populations"][name] = {"target_iqm": target} | {
            str(n): coverage(draw((trials, n)), target, rng) for n in sizes}
    for n in sizes:
        per_cell = [coverage(rng.choice(v, (cell_trials, n)), discrete_iqm(v), rng) for v in cells]
        result["board_cells"][str(n)] = {
            m: {"mean": float(np.mean([c[m] for c in per_cell])),
                "p10": float(np.percentile([c[m] for c in per_cell], 10)),
                "p90": float(np.percentile([c[m] for c in per_cell], 90))} for m in METHODS}
    result["summary"] = {str(n): {m: {"low": min([p[str(n)][m] for p in result["populations"].values()]
                                                 + [result["board_cells"][str(n)][m]["mean"]]),
                                      "high": max([p[str(n)][m] for p in result["populations"].values()]
                                                  + [result["board_cells"][str(n)][m]["mean"]])}
                                  for m in METHODS} for n in sizes}
    return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the actual coverage of a board cell's IQM interval")
    parser.add_argument("--board", type=Path, default=Path("benchmarks/results/leaderboard"),
                        help="a board folder with results.csv, whose cells are populations")
    parser.add_argument("--trials", type=int, default=2000, help="trials per parametric population and size")
    parser.add_argument("--cell-trials", type=int, default=200, help="trials per board cell and size")
    parser.add_argument("--sizes", default="5,10", help="comma-separated runs per cell")
    parser.add_argument("--seed", type=int, default=0, help="the simulation's seed")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/cell_coverage.json"))
    args = parser.parse_args(argv)
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s]
    except ValueError:
        parser.error(f"--sizes must be comma-separated integers, not {args.sizes!r}")
    if not sizes or min(sizes) < 4 or args.trials < 1 or args.cell_trials < 1:
        parser.error("--sizes must name sizes of at least 4 runs; --trials and --cell-trials must be positive")
    if not (args.board / "results.csv").is_file():
        parser.error(f"{args.board / 'results.csv'} does not exist (give a board folder)")
    start = time.perf_counter()
    result = measure(args.board, args.trials, args.cell_trials, sizes, args.seed)
    command = "python benchmarks/studies/stats/cell_coverage.py " + " ".join(argv if argv is not None
                                                                            else sys.argv[1:])
    result = {"machine": {"cpu": cpu_name()}, "commit": git_commit(), "command": command.strip(),
              "board": str(args.board), "trials": args.trials, "cell_trials": args.cell_trials,
              "resamples": RESAMPLES, "seed": args.seed, "methods": list(METHODS),
              "target": "the population IQM (mean between the quartiles)", **result,
              "wall_s": round(time.perf_counter() - start, 1)}
    for n in sizes:
        print(f"n = {n}:")
        for name, pop in result["populations"].items():
            print(f"  {name:14s} " + ", ".join(f"{m} {pop[str(n)][m]:.3f}" for m in METHODS))
        cells = result["board_cells"][str(n)]
        print(f"  board cells ({result['board_cells']['cells']}) " + ", ".join(
            f"{m} {c['mean']:.3f} [{c['p10']:.2f}-{c['p90']:.2f}]" for m, c in cells.items()))
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
