"""RL-warm-started ILC against its two parents: the area under the learning curve, scenario by scenario.

``ppo_warm_started_ilc`` is the tuned open-closed ILC whose first trial the torque PPO policy runs
(:mod:`brhl_benchmarks.entries`). Its parents are that policy (``ppo``, the same every trial) and the
tuned open-closed ILC started from zero input (``open_closed_ilc``). This study runs the three on the
eight Track-v0 scenarios of the board's first protocol, the board's evaluation seeds 0-4, K = 30, the
hybrid and PPO with every shipped training seed of the policy, through ``brhl-bench`` itself (in a
subprocess, as a user runs it). Per scenario it reports each entry's E@1, E@30 and area under the
curve, AUC = sum over k = 1..K of E_RMS(k) (deg x iterations): the mean over evaluation seeds per
training seed, and the two-level 95 % interval of the mean (training seeds, then evaluation seeds,
resampled); and whether the hybrid's AUC is below both parents' for every training seed. Saves
``benchmarks/results/warm_started_ilc.json``.

    python benchmarks/studies/rl/warm_started_ilc.py [--out runs/warm_started_ilc] [--workers 2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

from brhl_benchmarks.entries import ENTRIES, base_entry
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.report.intervals import training_seed_stacks
from brhl_benchmarks.results import parse_rows

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import RESULTS, board_curves, two_level_mean  # noqa: E402

HYBRID, POLICY, LAW = "ppo_warm_started_ilc", "ppo", "open_closed_ilc"
SEEDS = (0, 1, 2, 3, 4)
ITERATIONS = 30
TRACK_EIGHT = ("nominal", "white_noise", "white_noise_high", "sensor_noise", "initial_error", "mismatch",
               "combined", "mr_damper")
"""The eight Track-v0 scenarios on which the target is counted (at least 5 of them); none is held out."""


def entries() -> list[str]:
    """The hybrid and PPO with every shipped training seed, and the zero-started law."""
    return [e for e in ENTRIES if base_entry(e) in (HYBRID, POLICY)] + [LAW]


def measures(found: dict, scenario: str) -> dict:
    """E@1, E@K and AUC of every entry (training seeds stacked) in ``scenario``: per training seed and pooled."""
    curves_of = {e: np.array([found[(e, scenario, s)] for s in SEEDS]) for e in entries()}  # (n, K) each
    out = {}
    for entry, stack in training_seed_stacks(curves_of)[0].items():  # (t, n, K)
        out[entry] = {"training_seeds": len(stack)}
        for key, values in (("e1_deg", stack[..., 0]), ("eK_deg", stack[..., -1]), ("auc", stack.sum(axis=-1))):
            out[entry][key] = {"per_training_seed": values.mean(axis=1).round(4).tolist(),
                               "mean": round(float(values.mean()), 4),
                               "ci95": [round(v, 4) for v in two_level_mean(values)]}
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/warm_started_ilc"), help="the board's folder")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    board = ["--entries", ",".join(entries()), "--scenarios", ",".join(TRACK_EIGHT),
             "--seeds", ",".join(map(str, SEEDS)), "--iterations", str(ITERATIONS), "--out", str(args.out),
             "--workers", str(args.workers), "--resume", "--no-progress"]
    subprocess.run([sys.executable, "-m", "brhl_benchmarks", *board], check=True)
    found = board_curves(parse_rows((args.out / "results.csv").read_text()))
    per_scenario, below = {}, []
    for scenario in TRACK_EIGHT:
        m = measures(found, scenario)
        hybrid_auc = np.array(m[HYBRID]["auc"]["per_training_seed"])
        policy_auc = np.array(m[POLICY]["auc"]["per_training_seed"])
        wins = bool(np.all(hybrid_auc < policy_auc) and np.all(hybrid_auc < m[LAW]["auc"]["mean"]))
        per_scenario[scenario] = m | {"auc_below_both_parents": wins}
        if wins:
            below.append(scenario)
        print(f"{scenario:18s} AUC hybrid {m[HYBRID]['auc']['mean']:8.3f} {m[HYBRID]['auc']['ci95']}  "
              f"ppo {m[POLICY]['auc']['mean']:8.3f}  ilc {m[LAW]['auc']['mean']:8.3f}  "
              f"E@30 {m[HYBRID]['eK_deg']['mean']:.3f} / {m[POLICY]['eK_deg']['mean']:.3f} / "
              f"{m[LAW]['eK_deg']['mean']:.3f}  below both: {wins}")
    print(f"AUC below both parents (every training seed) on {len(below)} of the {len(TRACK_EIGHT)} "
          f"Track-v0 scenarios: {', '.join(below) or 'none'}")
    save_json(RESULTS / "warm_started_ilc.json", {
        "command": "python benchmarks/studies/rl/warm_started_ilc.py", "board": "brhl-bench " + " ".join(board[:-5]),
        "seeds": list(SEEDS), "iterations": ITERATIONS, "auc": "sum over k = 1..K of E_RMS(k), deg x iterations",
        "target": "AUC below both parents on at least 5 of the 8 Track-v0 scenarios",
        "below_both_on": below, "scenarios": per_scenario})


if __name__ == "__main__":
    main()
