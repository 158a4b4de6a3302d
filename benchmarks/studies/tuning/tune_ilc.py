"""Search the ``tuned`` presets of the three ILC schemes on tuning seeds, reproducibly.

For each scheme the same procedure: every configuration of a fixed grid runs K = 30 iterations on the
nominal environment (seed 1000) and under the white-noise scenario (seeds 1001 and 1002, never used by
the leaderboard). Selection, the same for every scheme: among the configurations whose inner feedback
loop is stable on the identified lifted model of the nominal environment (a preset must not rely on
torque saturation to stay bounded; see :meth:`brhl_baselines.lifted.LiftedILC.inner_loop_stable`), the
paper's own measure decides: the fewest mean iterations to E_RMS < 2 deg (K + 1 when not reached), ties
broken by the lower mean E_RMS at iteration K. The best configuration of each scheme is written to
``baselines/brhl_baselines/ilc_tuned.json``, which :mod:`brhl_baselines.presets` reads; every score and curve to
``benchmarks/results/tune_ilc.json`` (``--from-scores`` re-applies the selection to that file without
running anything).

Grids (gains as multiples of the PD base gains G0 = (10.5, 5.2, 1.05) N m/deg and D0 = (0.52, 0.17,
0.052) N m s/deg, the demo PD's 600, 300, 60 N m/rad and 30, 10, 3 N m s/rad):

- open-closed: feedback a in {0.5, 1, 2}, learning b in {0.25, 0.5, 1, 2}, lead in {1, 2, 3}, Q-filter in
  {4, 8, 12, 20 Hz}, architecture in {accumulated (Eq. 2), parallel}: 288 configurations;
- open-loop (a = 0): learning b in {0.01, 0.02, 0.05, 0.1, 0.25, 0.5}, lead in {1, 3, 5}, Q in {2, 4, 8,
  12 Hz}: 72;
- closed-loop (b = 0, feedback accumulated): a in {0.5, 1, 2, 4}, Q in {2, 4, 8, 12, 20 Hz, none}: 24.

With ``--initial-input model`` every configuration starts from the nominal model's feed-forward
(``ILCConfig.initial_input``) and the results go to ``ilc_tuned_model_input.json`` and
``benchmarks/results/tune_ilc_model_input.json`` instead.

    python benchmarks/studies/tuning/tune_ilc.py [--workers 2] [--iterations 30] [--initial-input zero|model]
        [--from-scores benchmarks/results/tune_ilc.json]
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

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import INITIAL_INPUTS, ILCConfig
from brhl_baselines.lifted import LiftedILC, identify, nominal_input
from brhl_baselines.presets import tuned_path, write_preset
from brhl_benchmarks.metrics import iterations_to

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import tuning_curves  # noqa: E402, I001

G0 = np.array([10.5, 5.2, 1.05])
D0 = np.array([0.52, 0.17, 0.052])
TUNING_RUNS = (("nominal", 1000), ("white_noise", 1001), ("white_noise", 1002))
"""(scenario, seed) of every tuning run; the leaderboard's seeds are 0-4."""


def _config(a: float, b: float, lead: int, q: float | None, accumulate: bool) -> ILCConfig:
    return ILCConfig(gamma=tuple(a * G0), gamma_d=tuple(a * D0), gamma_prime=tuple(b * G0),
                     gamma_prime_d=tuple(b * D0), lead=lead, q_filter_hz=q, accumulate_feedback=accumulate)


def grid(scheme: str) -> list[ILCConfig]:
    """The configurations searched for ``scheme``."""
    if scheme == "open_closed":
        return [_config(a, b, m, q, acc) for a, b, m, q, acc in
                itertools.product((0.5, 1, 2), (0.25, 0.5, 1, 2), (1, 2, 3), (4.0, 8.0, 12.0, 20.0), (True, False))]
    if scheme == "open_loop":
        return [_config(0.0, b, m, q, True) for b, m, q in
                itertools.product((0.01, 0.02, 0.05, 0.1, 0.25, 0.5), (1, 3, 5), (2.0, 4.0, 8.0, 12.0))]
    if scheme == "closed_loop":
        return [_config(a, 0.0, 0, q, True)
                for a, q in itertools.product((0.5, 1, 2, 4), (2.0, 4.0, 8.0, 12.0, 20.0, None))]
    raise ValueError(f"scheme must be one of open_closed, open_loop, closed_loop; got {scheme!r}")


def score(config: ILCConfig, iterations: int) -> dict:
    """Run ``config`` on every tuning run; its score and curves."""
    curves = tuning_curves(lambda env: OpenClosedILC.for_env(env, config), TUNING_RUNS, iterations)
    reached = [iterations_to(c) or iterations + 1 for c in curves]
    final = [c[-1] for c in curves]
    return {"config": asdict(config), "iterations_to_2deg": float(np.mean(reached)),
            "final_rms_deg": float(np.mean(final)), "curves": curves}


def select(scores: list[dict]) -> list[dict]:
    """``scores`` ordered best first by the selection rule of the module docstring."""
    return sorted(scores, key=lambda s: (not s["inner_loop_stable"], s["iterations_to_2deg"], s["final_rms_deg"]))


def mark_stability(scores: list[dict], model) -> None:
    """Add ``inner_loop_stable`` to every score, from the lifted model."""
    for s in scores:
        s["inner_loop_stable"] = LiftedILC(model, ILCConfig.from_dict(s["config"])).inner_loop_stable()


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="search the tuned ILC presets")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--initial-input", choices=INITIAL_INPUTS, default="zero",
                        help="the first trial's feed-forward of every configuration")
    parser.add_argument("--out", type=Path, default=None, help="the presets file (default: by --initial-input)")
    parser.add_argument("--all-out", type=Path, default=None, help="every score (default: by --initial-input)")
    parser.add_argument("--from-scores", type=Path, default=None, help="select from a saved --all-out file")
    args = parser.parse_args(argv)
    suffix = "" if args.initial_input == "zero" else f"_{args.initial_input}_input"
    args.out = args.out or tuned_path(args.initial_input)
    args.all_out = args.all_out or Path(f"benchmarks/results/tune_ilc{suffix}.json")
    result = {"procedure": __doc__.split("\n\n")[1].replace("\n", " "), "runs": TUNING_RUNS,
              "iterations": args.iterations, "initial_input": args.initial_input, "schemes": {}}
    saved = json.loads(args.from_scores.read_text()) if args.from_scores else None
    env = gym.make("BRHL/Track-v0")
    model = identify(env, nominal_input(env))
    env.close()
    everything = {}
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        for scheme in ("open_closed", "open_loop", "closed_loop"):
            configs = [replace(c, initial_input=args.initial_input) for c in grid(scheme)]
            if saved is not None:
                scores = saved[scheme]
            else:
                scores = list(pool.map(score, configs, [args.iterations] * len(configs)))
            mark_stability(scores, model)
            scores = select(scores)
            everything[scheme] = scores
            best = scores[0]
            keys = ("config", "inner_loop_stable", "iterations_to_2deg", "final_rms_deg")
            result["schemes"][scheme] = {"best": best["config"], "iterations_to_2deg": best["iterations_to_2deg"],
                                         "final_rms_deg": best["final_rms_deg"], "searched": len(configs),
                                         "stable": sum(s["inner_loop_stable"] for s in scores),
                                         "top5": [{k: s[k] for k in keys} for s in scores[:5]]}
            print(f"{scheme:12s} best: {best['iterations_to_2deg']:.2f} iterations to < 2 deg, "
                  f"final {best['final_rms_deg']:.3f} deg ({len(configs)} configurations, "
                  f"{time.perf_counter() - start:.0f} s)")
    write_preset("tuned" if args.initial_input == "zero" else "tuned_model_input", result, args.out)
    args.all_out.parent.mkdir(parents=True, exist_ok=True)
    args.all_out.write_text(json.dumps(everything) + "\n")
    print(f"saved {args.out} and {args.all_out}")
    return result


if __name__ == "__main__":
    main()
