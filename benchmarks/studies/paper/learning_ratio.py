"""Who learns across iterations: E_RMS at iteration 1 over E_RMS at iteration K, per entry and scenario.

Reads the ``results.csv`` of one or more ``brhl-bench`` runs (a leaderboard folder, or runs with other
``--env-kwargs`` such as another gait period) and prints, for every entry and scenario, the mean over
seeds of E_RMS@1 and E_RMS@K and the ratio E@1 / E@K per seed (its mean and range): above 1, later
trials are better than the first. A controller without memory has a ratio of 1 up to noise. Saves the
table as JSON.

    python benchmarks/studies/paper/learning_ratio.py benchmarks/results/leaderboard [more folders]
        [--scenarios mismatch,combined] [--entries ppo_memory,open_closed_ilc] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from brhl_benchmarks.results import parse_rows

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py


def read_rows(folder: Path) -> list[dict]:
    """The rows of ``folder/results.csv`` with numbers parsed."""
    path = folder / "results.csv"
    if not path.is_file():
        raise SystemExit(f"learning_ratio: {path} does not exist (give a brhl-bench --out folder)")
    return parse_rows(path.read_text())


def ratios(rows: list[dict], entries: set[str] | None, scenarios: set[str] | None) -> list[dict]:
    """One record per (entry, scenario): E@1, E@K and E@1 / E@K over seeds."""
    curves: dict[tuple[str, str], dict[int, dict[int, dict]]] = {}
    for r in rows:
        if (entries and r["entry"] not in entries) or (scenarios and r["scenario"] not in scenarios):
            continue
        curves.setdefault((r["entry"], r["scenario"]), {}).setdefault(r["seed"], {})[r["iteration"]] = r
    out = []
    for (entry, scenario), seeds in curves.items():
        if any(r["status"].startswith("failed") for c in seeds.values() for r in c.values()):
            out.append({"entry": entry, "scenario": scenario, "failed": True})
            continue
        k = min(max(c) for c in seeds.values())
        first = np.array([c[1]["rms_deg"] for c in seeds.values()])
        last = np.array([c[k]["rms_deg"] for c in seeds.values()])
        blown = sum(r["status"] != "ok" for c in seeds.values() for r in c.values())
        ratio = first / last
        out.append({"entry": entry, "scenario": scenario, "iterations": k, "seeds": sorted(seeds),
                    "rms_first_deg": float(first.mean()), "rms_last_deg": float(last.mean()),
                    "ratio_mean": float(ratio.mean()), "ratio_min": float(ratio.min()),
                    "ratio_max": float(ratio.max()), "terminated_trials": blown})
    return sorted(out, key=lambda r: (r["scenario"], -r.get("ratio_mean", -math.inf)))


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description="E_RMS@1 / E_RMS@K per entry and scenario")
    parser.add_argument("folders", nargs="+", type=Path, help="brhl-bench --out folders")
    parser.add_argument("--entries", type=lambda s: set(s.split(",")), default=None)
    parser.add_argument("--scenarios", type=lambda s: set(s.split(",")), default=None)
    parser.add_argument("--out", type=Path, default=None, help="JSON file (default: FOLDER/learning_ratio.json)")
    args = parser.parse_args(argv)
    result = []
    for folder in args.folders:
        table = ratios(read_rows(folder), args.entries, args.scenarios)
        print(f"{folder}:")
        print(f"  {'scenario':18s} {'entry':24s} {'E@1':>7s} {'E@K':>7s} {'E@1/E@K':>8s}  range over seeds")
        for r in table:
            if r.get("failed"):
                print(f"  {r['scenario']:18s} {r['entry']:24s} failed (see the run's results.csv)")
                continue
            note = f"  ({r['terminated_trials']} trials blew up)" if r["terminated_trials"] else ""
            print(f"  {r['scenario']:18s} {r['entry']:24s} {r['rms_first_deg']:7.2f} {r['rms_last_deg']:7.2f} "
                  f"{r['ratio_mean']:8.2f}  [{r['ratio_min']:.2f}, {r['ratio_max']:.2f}] (K = {r['iterations']})"
                  + note)
        out = args.out or folder / "learning_ratio.json"
        out.write_text(json.dumps({"folder": str(folder), "rows": table}, indent=1,
                                  default=lambda x: None if isinstance(x, float) and not math.isfinite(x) else x)
                       + "\n")
        print(f"  saved {out}")
        result.append({"folder": str(folder), "rows": table})
    return result


if __name__ == "__main__":
    main()
