"""Learning gains computed from the model: the paper's law designed automatically, and norm-optimal ILC.

1. Loads the lifted model of the nominal environment, or identifies it (about 10 s, then cached):
   :func:`brhl_baselines.lifted_cache.lifted_model`.
2. Designs the open-closed law (:func:`brhl_baselines.gain_design.design_open_closed`) and writes the best
   design to ``baselines/brhl_baselines/ilc_auto.json``, which ``make_ilc(env, "open_closed", "auto")`` reads.
3. Runs ``open_closed_ilc_auto``, ``norm_optimal_ilc`` and, for comparison, the tuned
   ``open_closed_ilc`` on the leaderboard's seeds, nominal and under white noise, for K iterations. It
   prints each one's predicted E_RMS curve beside the measured mean, and the iterations to 2 deg.
4. Runs norm-optimal ILC with and without its Q-filter in the ``mismatch`` scenario (seed 0): what
   the filter buys against the gap between model and plant.

Everything is saved to ``benchmarks/results/design_ilc.json``.

    python benchmarks/studies/tuning/design_ilc.py [--iterations 30] [--design-iterations 10] [--seeds 0,1,2,3,4]
    [--measure-only]
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.gain_design import design_open_closed
from brhl_baselines.lifted import LiftedILC
from brhl_baselines.lifted_cache import lifted_model
from brhl_baselines.norm_optimal import NormOptimalILC
from brhl_baselines.presets import auto_config, norm_optimal_config, tuned_config, write_preset
from brhl_benchmarks.entries import ENTRIES
from brhl_benchmarks.metrics import iterations_to
from brhl_benchmarks.protocol import DEFAULT_SEEDS
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

ENTRY_NAMES = ("open_closed_ilc_auto", "norm_optimal_ilc", "open_closed_ilc")
SCENARIO_NAMES = ("nominal", "white_noise")
SHOWN = (1, 2, 3, 5, 10, 20, 30)
"""The iterations printed."""


def run(cell: tuple[str, str, int, int]) -> dict:
    """One (entry, scenario, seed) experiment of ``iterations`` trials."""
    entry, scenario, seed, iterations = cell
    env = make_env(scenario)
    records = evaluate(ENTRIES[entry](env), env, iterations, seed=seed)
    env.close()
    curve = [r.rms_deg if r.status == "ok" else float("nan") for r in records]
    return {"entry": entry, "scenario": scenario, "seed": seed, "curve": curve, "reached": iterations_to(curve)}


def predictions(model, iterations: int) -> dict[str, list[float]]:
    """The lifted model's E_RMS curve of each entry (nominal: the model knows no noise)."""
    env = gym.make("BRHL/Track-v0")
    norm_optimal = NormOptimalILC.for_env(env, norm_optimal_config(), model)
    env.close()
    return {
        "open_closed_ilc_auto": LiftedILC(model, auto_config()).predict_rms(iterations).tolist(),
        "norm_optimal_ilc": norm_optimal.predict_rms(iterations).tolist(),
        "open_closed_ilc": LiftedILC(model, tuned_config("open_closed")).predict_rms(iterations).tolist(),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="model-computed ILC gains, predicted beside measured")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--seeds", type=lambda s: tuple(int(x) for x in s.split(",")), default=DEFAULT_SEEDS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--design-iterations", type=int, default=10,
                        help="K of the design's objective, the mean log E_k over k = 1..K (default 10)")
    parser.add_argument("--measure-only", action="store_true", help="keep the committed ilc_auto.json, only measure")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/design_ilc.json"))
    args = parser.parse_args(argv)

    env = gym.make("BRHL/Track-v0")
    start = time.perf_counter()
    model = lifted_model(env)
    env.close()
    print(f"lifted model: {time.perf_counter() - start:.1f} s (identified, or loaded from the cache)")
    if not args.measure_only:
        start = time.perf_counter()
        designs = design_open_closed(model, iterations=args.design_iterations)
        if not designs:
            raise SystemExit("no design converges on the model")
        best = designs[0]
        write_preset("auto", {
            "procedure": "brhl_baselines.gain_design.design_open_closed on the cached lifted model of the nominal "
                         "BRHL/Track-v0; written by python benchmarks/studies/tuning/design_ilc.py",
            "design_seconds": time.perf_counter() - start,
            "best": best.to_dict(),
            "designs": [d.to_dict() for d in designs],
        })
        print(f"designed {len(designs)} configurations in {time.perf_counter() - start:.0f} s; best: {best.config}")
        print(f"  predicted contraction {best.contraction:.3f} per trial, rho {best.spectral_radius:.3f}")

    predicted = predictions(model, args.iterations)
    cells = [(e, s, seed, args.iterations) for e in ENTRY_NAMES for s in SCENARIO_NAMES for seed in args.seeds]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run, cells))
    result = {"iterations": args.iterations, "seeds": list(args.seeds), "predicted": predicted, "runs": rows,
              "summary": {}}
    shown = [k for k in SHOWN if k <= args.iterations]
    print("\nE_RMS (deg), bionic knee: predicted by the lifted model / measured mean over seeds")
    print(f"{'entry':22s} {'scenario':12s} {'to 2 deg':>10s}  " + "  ".join(f"{k:>13d}" for k in shown))
    for entry in ENTRY_NAMES:
        for scenario in SCENARIO_NAMES:
            runs = [r for r in rows if r["entry"] == entry and r["scenario"] == scenario]
            measured = np.mean([r["curve"] for r in runs], axis=0)
            reached = [r["reached"] for r in runs]
            to2 = "not reached" if None in reached else f"{np.mean(reached):.1f}"
            result["summary"][f"{entry}/{scenario}"] = {"measured_mean": measured.tolist(), "reached": reached}
            pred = predicted[entry]
            print(f"{entry:22s} {scenario:12s} {to2:>10s}  "
                  + "  ".join(f"{pred[k - 1]:6.3f}/{measured[k - 1]:6.3f}" for k in shown))
    result["q_filter_on_mismatch"] = q_filter_effect(args.iterations)
    for name, curve in result["q_filter_on_mismatch"].items():
        later = curve[1:]
        print(f"norm-optimal ILC, mismatch seed 0, {name}: E_RMS over iterations 2-{args.iterations} between "
              f"{min(later):.3f} and {max(later):.3f} deg, {curve[-1]:.3f} deg at the end")
    save_json(args.out, result)
    return result


def q_filter_effect(iterations: int, seed: int = 0) -> dict[str, list[float]]:
    """E_RMS curves of norm-optimal ILC in the mismatch scenario, with its Q-filter and without."""
    out = {}
    for name, q_filter_hz in (("with the Q-filter", norm_optimal_config().q_filter_hz), ("without", None)):
        env = make_env("mismatch")
        controller = NormOptimalILC.for_env(env, replace(norm_optimal_config(), q_filter_hz=q_filter_hz))
        out[name] = [r.rms_deg for r in evaluate(controller, env, iterations, seed=seed)]
        env.close()
    return out


if __name__ == "__main__":
    main()
