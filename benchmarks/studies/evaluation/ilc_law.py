"""The learned ILC law against the tuned open-closed ILC it starts from: the issue's targets, seed by seed.

``ppo_ilc_law`` (:mod:`brhl_baselines.ilc_law`) is the tuned open-closed ILC whose per-joint learning
gains, Q-filter cutoff and leakage a PPO policy sets after every trial; each training seed of the
policy is an entry (``ppo_ilc_law__seed<k>``). This study runs them and ``open_closed_ilc`` through
``brhl-bench`` (in a subprocess, as a user runs it) on the eight Track-v0 scenarios of the board's first
protocol and the Track-v0 tasks of the held-out suite, the board's evaluation seeds 0-4, K = 30. Per
scenario: E@1, E@K, the lowest E over the K trials and AUC = sum over k of E_RMS(k) (deg x iterations),
each as the mean over evaluation seeds per training seed and the two-level 95 % interval of the mean.
The targets it checks, for every training seed:

- under ``mismatch``: E@K <= E@1 / 20, and no climb: E@K <= 1.2 x the lowest E over the K trials (of
  the mean curve over evaluation seeds);
- on each held-out task: AUC below the tuned open-closed ILC's (mean over evaluation seeds);
- on gaits outside the training distribution (:data:`OUT_OF_DISTRIBUTION`: time warps stronger, amplitudes
  and offsets beyond the training ranges, on the nominal and the mismatched plant, seeds 0-2): E@K within
  2x the tuned law's (mean over those experiments). These run through ``brhl_baselines.contract.evaluate``
  on ``BRHL/Track-v0`` built on each gait.

It evaluates on the held-out suite, so it lives apart from the studies that tune, train or select
(``tests/test_heldout.py``): nothing here chooses anything. Saves ``benchmarks/results/ilc_law.json``.

    python benchmarks/studies/evaluation/ilc_law.py [--out runs/ilc_law] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import brhl_gym  # noqa: F401  (registers the environments)
from brhl_benchmarks.entries import ENTRIES, base_entry
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.report.intervals import training_seed_stacks
from brhl_benchmarks.results import parse_rows
from brhl_benchmarks.scenarios import HELD_OUT_SUITE

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import OOD_PLANTS, OOD_SEEDS, OUT_OF_DISTRIBUTION, RESULTS, board_curves, ood_curve, two_level_mean  # noqa: E402,I001

LAW, TUNED = "ppo_ilc_law", "open_closed_ilc"
SEEDS = (0, 1, 2, 3, 4)
ITERATIONS = 30
TRACK_EIGHT = ("nominal", "white_noise", "white_noise_high", "sensor_noise", "initial_error", "mismatch",
               "combined", "mr_damper")
HELD_OUT_TRACK = tuple(s.name for s in HELD_OUT_SUITE if s.env_id == "BRHL/Track-v0")
"""The held-out suite's Track-v0 tasks, on which the AUC target is counted."""
CONVERGENCE, CLIMB, OOD_RATIO = 20.0, 1.2, 2.0
"""Under mismatch: E@K <= E@1 / CONVERGENCE and E@K <= CLIMB x the lowest E of the curve; out of distribution:
E@K <= OOD_RATIO x the tuned law's."""


def entries() -> list[str]:
    """The learned law with every shipped training seed, and the tuned law."""
    return [e for e in ENTRIES if base_entry(e) == LAW] + [TUNED]


def measures(found: dict, scenario: str) -> dict:
    """E@1, E@K, lowest E and AUC of every entry (training seeds stacked) in ``scenario``."""
    curves_of = {e: np.array([found[(e, scenario, s)] for s in SEEDS]) for e in entries()}  # (n, K) each
    out = {}
    for entry, stack in training_seed_stacks(curves_of)[0].items():  # (t, n, K)
        mean_curve = stack.mean(axis=1)  # (t, K): over evaluation seeds
        out[entry] = {"training_seeds": len(stack), "mean_curve_deg": mean_curve.mean(axis=0).round(4).tolist()}
        for key, values in (("e1_deg", stack[..., 0]), ("eK_deg", stack[..., -1]), ("auc", stack.sum(axis=-1))):
            out[entry][key] = {"per_training_seed": values.mean(axis=1).round(4).tolist(),
                               "mean": round(float(values.mean()), 4),
                               "ci95": [round(v, 4) for v in two_level_mean(values)]}
        out[entry]["lowest_deg"] = {"per_training_seed": mean_curve.min(axis=1).round(4).tolist()}
    return out


def out_of_distribution(workers: int) -> dict:
    """E@K of every entry on every out-of-distribution experiment, and each law seed's ratio to the tuned law."""
    jobs = [(e, g, p, s) for e in entries() for g in OUT_OF_DISTRIBUTION for p in OOD_PLANTS for s in OOD_SEEDS]
    with ProcessPoolExecutor(workers) as pool:
        found = dict(zip(jobs, pool.map(ood_curve, *zip(*jobs, strict=True), [ITERATIONS] * len(jobs)),
                         strict=True))
    final = {e: np.array([found[(e, g, p, s)][-1] for g in OUT_OF_DISTRIBUTION for p in OOD_PLANTS
                          for s in OOD_SEEDS]) for e in entries()}
    tuned = float(final[TUNED].mean())
    ratios = {e: round(float(v.mean()) / tuned, 3) for e, v in final.items() if e != TUNED}
    per_gait = {g: {e: round(float(np.mean([found[(e, g, p, s)][-1] for p in OOD_PLANTS for s in OOD_SEEDS])), 4)
                    for e in entries()} for g in OUT_OF_DISTRIBUTION}
    return {"gaits": {g: {"rates": v.rates, "phases": v.phases, "amplitude": v.amplitude,
                          "offset_deg": [round(math.degrees(o), 3) for o in v.offset_rad]}
                      for g, v in OUT_OF_DISTRIBUTION.items()},
            "plants": list(OOD_PLANTS), "seeds": list(OOD_SEEDS), "tuned_eK_deg": round(tuned, 4),
            "eK_deg_per_gait": per_gait, "eK_ratio_to_tuned": ratios,
            "within": bool(all(r <= OOD_RATIO for r in ratios.values()))}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/ilc_law"), help="the board's folder")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    scenarios = TRACK_EIGHT + HELD_OUT_TRACK
    board = ["--entries", ",".join(entries()), "--scenarios", ",".join(scenarios),
             "--seeds", ",".join(map(str, SEEDS)), "--iterations", str(ITERATIONS), "--out", str(args.out),
             "--workers", str(args.workers), "--resume", "--no-progress"]
    subprocess.run([sys.executable, "-m", "brhl_benchmarks", *board], check=True, stdout=subprocess.DEVNULL)
    found = board_curves(parse_rows((args.out / "results.csv").read_text()))
    per_scenario = {s: measures(found, s) for s in scenarios}
    for s in scenarios:
        law, tuned = per_scenario[s][LAW], per_scenario[s][TUNED]
        print(f"{s:18s} AUC law {law['auc']['mean']:8.3f} {law['auc']['ci95']}  tuned {tuned['auc']['mean']:8.3f}"
              f"  E@1 {law['e1_deg']['mean']:.3f} / {tuned['e1_deg']['mean']:.3f}"
              f"  E@30 {law['eK_deg']['mean']:.3f} {law['eK_deg']['ci95']} / {tuned['eK_deg']['mean']:.3f}")
    mis = per_scenario["mismatch"][LAW]
    e1, ek = np.array(mis["e1_deg"]["per_training_seed"]), np.array(mis["eK_deg"]["per_training_seed"])
    lowest = np.array(mis["lowest_deg"]["per_training_seed"])
    converges = bool(np.all(ek <= e1 / CONVERGENCE))
    no_climb = bool(np.all(ek <= CLIMB * lowest))
    below = [s for s in HELD_OUT_TRACK if np.all(np.array(per_scenario[s][LAW]["auc"]["per_training_seed"])
                                                  < per_scenario[s][TUNED]["auc"]["mean"])]
    print(f"mismatch: E@1 / E@30 per training seed {np.round(e1 / ek, 1).tolist()} (target >= {CONVERGENCE}): "
          f"{converges}; E@30 / lowest E {np.round(ek / lowest, 3).tolist()} (target <= {CLIMB}): {no_climb}")
    print(f"held-out AUC below the tuned law's (every training seed) on {len(below)} of {len(HELD_OUT_TRACK)}: "
          f"{', '.join(below) or 'none'}")
    ood = out_of_distribution(args.workers)
    print(f"out of distribution: E@30 over {len(OUT_OF_DISTRIBUTION) * len(OOD_PLANTS) * len(OOD_SEEDS)} "
          f"experiments, tuned law {ood['tuned_eK_deg']:.3f} deg; law / tuned per training seed "
          f"{list(ood['eK_ratio_to_tuned'].values())} (target <= {OOD_RATIO}): {ood['within']}")
    save_json(RESULTS / "ilc_law.json", {
        "command": "python benchmarks/studies/evaluation/ilc_law.py", "board": "brhl-bench " + " ".join(board[:-5]),
        "seeds": list(SEEDS), "iterations": ITERATIONS, "auc": "sum over k = 1..K of E_RMS(k), deg x iterations",
        "targets": {"mismatch_convergence": f"E@K <= E@1 / {CONVERGENCE} for every training seed",
                    "mismatch_no_climb": f"E@K <= {CLIMB} x lowest E for every training seed",
                    "held_out_auc": "AUC below the tuned open-closed ILC's on the held-out Track-v0 tasks",
                    "out_of_distribution": f"E@K <= {OOD_RATIO} x the tuned law's on gaits outside training"},
        "mismatch_converges": converges, "mismatch_no_climb": no_climb,
        "held_out_auc_below_tuned_on": below, "held_out_tasks": list(HELD_OUT_TRACK),
        "out_of_distribution": ood, "scenarios": per_scenario})


if __name__ == "__main__":
    main()
