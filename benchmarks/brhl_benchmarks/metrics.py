"""Metrics of a leaderboard from its raw per-iteration rows, aggregated over seeds per entry and scenario.

Per entry and scenario, over seeds: iterations to E_RMS < 2 deg (the paper's stopping rule; a seed that
never gets there counts as K + 1 and the count of seeds that did is reported), the iteration from which
E_RMS stays below each threshold (its median over all runs, a run that never settles censored at K:
:func:`censored_median`), E_RMS after iterations 1,
10 and K, peak knee error and effort at K, the largest rise of E_RMS from one iteration to the next
(monotonicity), and wall time per iteration. Each as mean +- std and as IQM (the mean of the middle 50 %,
``scipy.stats.trim_mean``) with a 95 % percentile bootstrap interval (``scipy.stats.bootstrap``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from brhl_benchmarks.entries import in_sample

THRESHOLD_DEG = 2.0
"""The paper's stopping rule: E_RMS < 2 deg."""
THRESHOLDS_DEG = (2.0, 1.0, 0.5)
"""The thresholds of the Table 1 section: the paper's and two stricter ones, where the schemes separate."""
PAPER_TABLE1 = {"open_loop_ilc": 15, "closed_loop_ilc": 17, "open_closed_ilc": 9}
"""The paper's Table 1: iterations to E_RMS < 2."""
CELL_COVERAGE_PATH = Path(__file__).resolve().parents[1] / "results" / "cell_coverage.json"
"""The measured coverage of a cell's interval, from ``python benchmarks/studies/stats/cell_coverage.py``.

In a checkout, ``benchmarks/results/cell_coverage.json``; absent from an installed package.
"""
COVERAGE_COMMAND = "python benchmarks/studies/stats/cell_coverage.py"
"""The command that measures the actual coverage of :func:`summary`'s interval (by simulation)."""


def iterations_to(curve, threshold: float = THRESHOLD_DEG) -> int | None:
    """The first iteration (1-based) whose E_RMS is below ``threshold``, or None (not reached): first touch."""
    return next((k for k, v in enumerate(curve, start=1) if v < threshold), None)


def settled_at(curve, threshold: float = THRESHOLD_DEG) -> int | None:
    """The first iteration (1-based) from which E_RMS stays below ``threshold`` to the end, or None.

    Unlike :func:`iterations_to`, a lucky dip below the threshold that does not last is not counted.
    """
    k = None
    for i, v in enumerate(curve, start=1):
        if v < threshold:
            k = i if k is None else k
        else:
            k = None
    return k


def censored_median(values, censored_at: int) -> int | None:
    """The median of settling iterations where a run that never settles (None) is only known to exceed K.

    The Kaplan-Meier median (the smallest t at which at least half the runs have settled), which with
    every censoring at ``censored_at`` = K is the ceil(n/2)-th smallest value: for 5 runs the 3rd, for 10
    the 5th. None when more than half never settle (the median is then only known to be > K). Unlike the
    median over the runs that settle, a run that stops settling moves it by at most one order statistic.
    """
    n = len(values)
    if n == 0:
        return None
    ranked = sorted(v if v is not None else censored_at + 1 for v in values)
    k = ranked[(n + 1) // 2 - 1]
    return int(k) if k <= censored_at else None


def max_rise(curve) -> float:
    """The largest increase of E_RMS from one iteration to the next (0 for a non-increasing curve)."""
    diffs = np.diff(np.asarray(curve, dtype=float))
    return float(max(0.0, np.max(diffs))) if diffs.size else 0.0


def iqm(values, axis: int = -1):
    """Interquartile mean: the mean of the middle 50 % of the values (along ``axis``)."""
    out = stats.trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)
    return float(out) if np.ndim(out) == 0 else out


def summary(values, seed: int = 0) -> dict:
    """mean, sample std, IQM and the IQM's 95 % bootstrap interval of per-seed values (NaN-free).

    The IQM is scipy's ``trim_mean(x, 0.25)``, rliable's definition: a quarter of the values, rounded
    down, cut from each end (the middle 3 of 5 seeds). The std is the sample std (ddof = 1), NaN for one
    value.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": math.nan, "std": math.nan, "iqm": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    out = {"mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if x.size > 1 else math.nan, "iqm": iqm(x),
           "n": int(x.size)}
    if x.size < 2 or np.ptp(x) == 0.0:
        out["ci95"] = [out["iqm"], out["iqm"]]
    else:
        res = stats.bootstrap((x,), iqm, confidence_level=0.95, n_resamples=2000, method="percentile",
                              random_state=np.random.default_rng(seed), vectorized=True)
        out["ci95"] = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    return out


def cell_coverage(runs: int, path: Path = CELL_COVERAGE_PATH) -> dict | None:
    """The measured actual coverage of :func:`summary`'s nominal 95 % interval with ``runs`` runs, or None.

    From :data:`CELL_COVERAGE_PATH` (written by :data:`COVERAGE_COMMAND`): the lowest and highest over its
    populations (``low``, ``high``), each population's (``populations``) and the board cells' mean
    (``board_cells``); None where the file is absent or did not measure ``runs``.
    """
    if not path.is_file():
        return None
    data = json.loads(path.read_text())
    key = str(runs)
    if key not in data.get("summary", {}):
        return None
    method = "percentile_95"
    return {"low": data["summary"][key][method]["low"], "high": data["summary"][key][method]["high"],
            "populations": {name: pop[key][method] for name, pop in data["populations"].items()},
            "board_cells": data["board_cells"][key][method]["mean"], "cells": data["board_cells"]["cells"],
            "trials": data["trials"], "board": data["board"]}


def aggregate(rows: list[dict], iterations: int) -> list[dict]:
    """One record per (entry, scenario) in the order the rows come, from the raw rows."""
    groups: dict[tuple[str, str], dict[int, list[dict]]] = {}
    for r in rows:
        groups.setdefault((r["entry"], r["scenario"]), {}).setdefault(r["seed"], []).append(r)
    out = []
    at = sorted({1, min(10, iterations), iterations})
    for (entry, scenario), seeds in groups.items():
        # a cell that raised is a failure; a trial that terminated (a physics blow-up) is a result
        failed = [s for s, rs in seeds.items() if any(r["status"].startswith("failed") for r in rs)]
        ok = {s: sorted(rs, key=lambda r: r["iteration"]) for s, rs in seeds.items() if s not in failed}
        curves = {s: [r["rms_deg"] for r in rs] for s, rs in ok.items()}
        # a trial that blew up never counts as below the threshold, whatever its partial error
        # a deterministic cell (the environment and the controller draw nothing) gives the same rows for every
        # seed: it is one run, not a sample of them
        signature = {s: tuple((r["rms_deg"], r["status"]) for r in rs) for s, rs in ok.items()}
        deterministic = len(ok) > 1 and len(set(signature.values())) == 1
        if deterministic:
            keep = min(ok)
            ok, curves = {keep: ok[keep]}, {keep: curves[keep]}
        ok_curves = {s: [r["rms_deg"] if r["status"] == "ok" else math.inf for r in rs] for s, rs in ok.items()}
        reached_at = {f"{t:g}": {s: iterations_to(c, t) for s, c in ok_curves.items()} for t in THRESHOLDS_DEG}
        reached = reached_at[f"{THRESHOLD_DEG:g}"]
        settled = {f"{t:g}": {s: settled_at(c, t) for s, c in ok_curves.items()} for t in THRESHOLDS_DEG}
        rec = {
            "entry": entry, "scenario": scenario, "in_sample": in_sample(entry, scenario),
            "seeds": sorted(seeds), "failed_seeds": sorted(failed),
            "deterministic": deterministic, "runs": len(ok),
            # "median": over the runs that settle (one seed can flip it); "median_censored": over all runs
            "settling": {t: {"settled": sum(v is not None for v in d.values()), "of": len(d),
                             "median": float(np.median([v for v in d.values() if v is not None]))
                             if any(v is not None for v in d.values()) else None,
                             "median_censored": censored_median(list(d.values()), iterations),
                             "censored_at": iterations} for t, d in settled.items()},
            "failures": {s: next(r["status"] for r in seeds[s] if r["status"].startswith("failed")) for s in failed},
            "terminated_trials": sum(r["status"].startswith("terminated") for rs in ok.values() for r in rs),
            "iterations_to_2deg": summary([reached[s] or iterations + 1 for s in ok]),
            "reached": sum(v is not None for v in reached.values()),
            "iterations_to": {t: summary([r[s] or iterations + 1 for s in ok]) for t, r in reached_at.items()},
            "reached_at": {t: sum(v is not None for v in r.values()) for t, r in reached_at.items()},
            "rms_deg_at": {k: summary([c[k - 1] for c in curves.values() if len(c) >= k]) for k in at},
            # the area under the learning curve: sum of E_RMS over the K iterations (deg x iterations)
            "auc_deg": summary([float(np.sum(c)) for c in curves.values() if len(c) == iterations]),
            "peak_err_deg": summary([rs[-1]["peak_err_deg"] for rs in ok.values()]),
            "effort_rms_nm": summary([rs[-1]["effort_rms_nm"] for rs in ok.values()]),
            "max_rise_deg": summary([max_rise(c) for c in curves.values()]),
            "wall_s_per_iteration": summary([np.mean([r["wall_s"] for r in rs]) for rs in ok.values()]),
            "mean_curve": np.mean([c for c in curves.values()], axis=0).tolist() if curves else [],
        }
        out.append(rec)
    return out


def settling_text(st: dict) -> str:
    """A settling record as a table cell: the censored median settling iteration and how many runs settle.

    The median is over all runs, those that never settle counted as later than K ('> K' if most never
    settle). A record without the censored median (an older ``leaderboard.json``) shows its median over the runs
    that settle, as it was written.
    """
    if st["settled"] == 0:
        return f"not settled (0/{st['of']})"
    if "median_censored" not in st:
        return f"{st['median']:g} ({st['settled']}/{st['of']})"
    median = f"> {st['censored_at']}" if st["median_censored"] is None else f"{st['median_censored']}"
    return f"{median} ({st['settled']}/{st['of']})"
