"""The paper's Table 1 from our runs: iterations of each ILC scheme to E_RMS < 2 deg, and why.

Runs the tuned and the paper presets of open-loop, closed-loop and open-closed ILC for K iterations on
the leaderboard's seeds, nominal and under the white-noise disturbance (the paper's Fig. 4), and prints
the iterations to E_RMS < 2 deg (mean +- std over seeds; "not reached" counts as K + 1 in the mean and
is reported), with E_RMS after 1, 10 and K iterations. Then it identifies the lifted model of the
nominal environment and prints, per preset, the paper's condition rho[(I + G D)^-1 (I - G' D)] with the
identified first Markov parameter as D, the lifted map's spectral radius and norm, and the predicted
E_RMS curve beside the measured one. Everything is saved to ``benchmarks/results/table1.json``.

    python -m brhl_benchmarks.table1 [--iterations 30] [--seeds 0,1,2,3,4]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.analysis import LiftedILC, identify, nominal_input, paper_condition
from brhl_baselines.contract import evaluate
from brhl_baselines.feedback import ComputedTorqueController, PDController
from brhl_baselines.ilc import gain_matrix
from brhl_baselines.presets import make_ilc, paper_config, tuned_config
from brhl_benchmarks.report import PAPER_TABLE1 as REPORT_TABLE1
from brhl_benchmarks.report import THRESHOLD_DEG, iterations_to
from brhl_benchmarks.run import DEFAULT_SEEDS
from brhl_benchmarks.scenarios import make_env

SCHEMES = ("open_loop", "closed_loop", "open_closed")
PAPER_TABLE1 = {scheme: REPORT_TABLE1[f"{scheme}_ilc"] for scheme in SCHEMES}
"""The paper's Table 1 (iterations to E_RMS < 2) by scheme."""


def run(cell: tuple[str, str, str, int, int]) -> dict:
    """One (scheme, preset, scenario, seed) experiment of ``iterations`` trials."""
    scheme, preset, scenario, seed, iterations = cell
    env = make_env(scenario)
    records = evaluate(make_ilc(env, scheme, preset), env, iterations, seed=seed)
    env.close()
    curve = [r.rms_deg if r.status == "ok" else float("nan") for r in records]
    return {"scheme": scheme, "preset": preset, "scenario": scenario, "seed": seed, "curve": curve,
            "status": [r.status for r in records], "reached": iterations_to(curve)}


def _mean_std(values: list[float]) -> str:
    return f"{np.mean(values):.1f} ± {np.std(values):.1f}"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the paper's Table 1 from our runs")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--seeds", type=lambda s: tuple(int(x) for x in s.split(",")), default=DEFAULT_SEEDS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/table1.json"))
    args = parser.parse_args(argv)
    k = args.iterations
    cells = [(s, p, sc, seed, k) for p in ("tuned", "paper") for sc in ("nominal", "white_noise") for s in SCHEMES
             for seed in args.seeds]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(run, cells))
    print(f"{len(runs)} experiments of {k} iterations in {time.perf_counter() - start:.0f} s\n")
    rows = []
    for preset in ("tuned", "paper"):
        for scenario in ("nominal", "white_noise"):
            print(f"Table 1, {preset} presets, {scenario}: iterations to E_RMS < {THRESHOLD_DEG} deg "
                  f"(mean ± std over seeds {list(args.seeds)}; not reached = {k + 1})")
            print(f"{'scheme':14s} {'paper':>5s} {'ours':>12s} {'reached':>8s} {'E_RMS@1':>8s} {'@10':>7s} "
                  f"{'@' + str(k):>7s}")
            for scheme in SCHEMES:
                mine = [r for r in runs if (r["scheme"], r["preset"], r["scenario"]) == (scheme, preset, scenario)]
                its = [r["reached"] or k + 1 for r in mine]
                at = {i: float(np.nanmean([r["curve"][i - 1] for r in mine])) for i in (1, min(10, k), k)}
                row = {"preset": preset, "scenario": scenario, "scheme": scheme, "iterations_mean": float(np.mean(its)),
                       "iterations_std": float(np.std(its)), "reached": sum(r["reached"] is not None for r in mine),
                       "seeds": len(mine), "rms_at": at}
                rows.append(row)
                print(f"{scheme:14s} {PAPER_TABLE1[scheme]:5d} {_mean_std(its):>12s} "
                      f"{row['reached']:>3d}/{len(mine):<4d} {at[1]:8.2f} {at[min(10, k)]:7.2f} {at[k]:7.2f}")
            print()

    # the feedback baselines, for scale (no learning: every iteration is the same)
    env = gym.make("BRHL/Track-v0")
    feedback = {name: evaluate(cls.for_env(env), env, 1, seed=args.seeds[0])[0].rms_deg
                for name, cls in (("pd", PDController), ("computed_torque", ComputedTorqueController))}
    print("Feedback baselines, nominal: " + ", ".join(f"{k} {v:.2f} deg" for k, v in feedback.items()) + "\n")

    # the lifted analysis of the nominal environment
    model = identify(env, nominal_input(env))
    d = model.feedthrough_deg()
    analysis = []
    print("Convergence analysis on the identified lifted model (nominal): paper's condition with D = first "
          "Markov parameter, lifted map's spectral radius and norm (on the learned input)")
    print(f"{'preset':22s} {'paper rho':>9s} {'lifted rho':>10s} {'norm':>9s}  predicted / measured E_RMS, "
          "iterations 1, 2, 5, 10")
    for preset in ("tuned", "paper"):
        for scheme in SCHEMES:
            cfg = tuned_config(scheme) if preset == "tuned" else paper_config(scheme)
            lifted = LiftedILC(model, cfg)
            em = lifted.error_map()
            pred = lifted.predict_rms(k)
            meas = next(r["curve"] for r in runs if (r["scheme"], r["preset"], r["scenario"], r["seed"])
                        == (scheme, preset, "nominal", args.seeds[0]))
            gains = gain_matrix("gamma", cfg.gamma), gain_matrix("gamma_prime", cfg.gamma_prime)
            rho_paper = paper_condition(*gains, d)
            analysis.append({"preset": preset, "scheme": scheme, "paper_rho": rho_paper,
                             "lifted_rho": em.spectral_radius, "lifted_norm": em.norm,
                             "lifted_error_norm": em.error_norm, "predicted": pred.tolist(), "measured": meas})
            pick = [0, 1, 4, min(9, k - 1)]
            pm = "  ".join(f"{pred[i]:.3g}/{meas[i]:.3g}" for i in pick)
            label = f"{scheme} ({preset})"
            print(f"{label:22s} {rho_paper:9.3f} {em.spectral_radius:10.3f} {em.norm:9.3g}  {pm}")
    env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"iterations": k, "seeds": list(args.seeds), "rows": rows, "runs": runs,
                                    "feedback_rms_deg": feedback,
                                    "analysis": analysis, "feedthrough_deg_per_nm": d.tolist()}, indent=1) + "\n")
    print(f"\nsaved {args.out}")
    return {"rows": rows, "analysis": analysis}


if __name__ == "__main__":
    main()
