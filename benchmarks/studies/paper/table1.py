"""The paper's Table 1 from our runs, read every way the paper allows: iterations of each ILC scheme to E_RMS < 2 deg.

Runs open-loop, closed-loop and open-closed ILC for K iterations on the leaderboard's seeds, nominal and
under the white-noise disturbance (the paper's Fig. 4), for every reading of :data:`READINGS`: the tuned
presets and the paper's gains under both readings of their units, each from u_0 = 0 and from the
nominal model's feed-forward (``initial_input="model"``). It prints the iterations to settle below 2,
1 and 0.5 deg (the first iteration from which E_RMS stays below to iteration K; mean +- sample std over
the seeds that settle, and how many do; first touch is saved too), with E_RMS after 1, 10 and K
iterations. A trial that blew up scores with its last error held and never counts as below. Then it
identifies the lifted model of the nominal environment and prints, per reading and scheme, the paper's condition
rho[(I + G D)^-1 (I - G' D)] with the identified first Markov parameter as D, the lifted map's spectral
radius and norm, and the predicted E_RMS curve beside the measured one. Everything is saved to
``benchmarks/results/table1.json``. The model-input tuned presets come from
``python benchmarks/studies/tuning/tune_ilc.py --initial-input model``.

    python benchmarks/studies/paper/table1.py [--iterations 30] [--seeds 0,1,2,3,4]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.feedback import ComputedTorqueController, PDController, model_feedforward
from brhl_baselines.ilc_config import ILCConfig, gain_matrix
from brhl_baselines.lifted import LiftedILC, identify, nominal_input, paper_condition
from brhl_baselines.presets import SCHEMES as SCHEMES_BY_NAME
from brhl_baselines.presets import paper_config, tuned_config
from brhl_benchmarks.metrics import PAPER_TABLE1 as REPORT_TABLE1
from brhl_benchmarks.metrics import THRESHOLDS_DEG, iterations_to, settled_at
from brhl_benchmarks.protocol import DEFAULT_SEEDS
from brhl_benchmarks.scenarios import make_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

SCHEMES = ("open_loop", "closed_loop", "open_closed")
PAPER_TABLE1 = {scheme: REPORT_TABLE1[f"{scheme}_ilc"] for scheme in SCHEMES}
"""The paper's Table 1 (iterations to E_RMS < 2) by scheme."""


READINGS = (("tuned", "zero"), ("tuned", "model"), ("paper", "zero"), ("paper_rad", "zero"), ("paper", "model"),
            ("paper_rad", "model"))
"""(gains, initial input) of every row: the tuned presets (from u_0 = 0, and tuned again from the model's
input), and the paper's Gamma = 1, Gamma' = 25 read in N m per degree (``paper``) and per radian
(``paper_rad``), each from both initial inputs."""


def config_of(scheme: str, gains: str, initial_input: str) -> ILCConfig:
    """The configuration of one reading: ``gains`` tuned, paper or paper_rad; ``initial_input`` zero or model."""
    if gains == "tuned":
        return tuned_config(scheme, initial_input)
    return replace(paper_config(scheme, "rad" if gains == "paper_rad" else "deg"), initial_input=initial_input)


def run(cell: tuple[str, str, str, str, int, int]) -> dict:
    """One (scheme, gains, initial input, scenario, seed) experiment of ``iterations`` trials."""
    scheme, gains, initial_input, scenario, seed, iterations = cell
    env = make_env(scenario)
    records = evaluate(SCHEMES_BY_NAME[scheme].for_env(env, config_of(scheme, gains, initial_input)), env,
                       iterations, seed=seed)
    env.close()
    curve = [r.rms_deg for r in records]  # a blown-up trial: its last error held (the evaluator's rule)
    scored = [r.rms_deg if r.status == "ok" else math.inf for r in records]  # never below a threshold
    return {"scheme": scheme, "gains": gains, "initial_input": initial_input, "scenario": scenario, "seed": seed,
            "curve": curve, "status": [r.status for r in records],
            "reached": {f"{t:g}": iterations_to(scored, t) for t in THRESHOLDS_DEG},
            "settled": {f"{t:g}": settled_at(scored, t) for t in THRESHOLDS_DEG}}


def _iterations(its: list[int | None], k: int) -> str:
    """Mean ± sample std of the settling iterations of the seeds that settle, and how many of how many."""
    done = [i for i in its if i is not None]
    if not done:
        return "never"
    spread = f" ± {np.std(done, ddof=1):.1f}" if len(done) > 1 else ""
    return f"{np.mean(done):.1f}{spread} ({len(done)}/{len(its)})"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the paper's Table 1 from our runs, read every way")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--seeds", type=lambda s: tuple(int(x) for x in s.split(",")), default=DEFAULT_SEEDS)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/table1.json"))
    args = parser.parse_args(argv)
    k = args.iterations
    cells = [(s, g, i, sc, seed, k) for g, i in READINGS for sc in ("nominal", "white_noise") for s in SCHEMES
             for seed in args.seeds]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(run, cells))
    print(f"{len(runs)} experiments of {k} iterations in {time.perf_counter() - start:.0f} s\n")
    rows = []
    for gains, initial_input in READINGS:
        for scenario in ("nominal", "white_noise"):
            print(f"Table 1, {gains} gains, initial input {initial_input}, {scenario}: iterations to settle below "
                  f"{', '.join(f'{t:g}' for t in THRESHOLDS_DEG)} deg (E_RMS stays below from there to iteration "
                  f"{k}; mean ± sample std over the seeds {list(args.seeds)} that settle, how many in brackets)")
            print(f"{'scheme':12s} {'paper':>5s} " + " ".join(f"{'< ' + f'{t:g}':>16s}" for t in THRESHOLDS_DEG)
                  + f" {'E_RMS@1':>8s} {'@10':>7s} {'@' + str(k):>7s}")
            for scheme in SCHEMES:
                mine = [r for r in runs if (r["scheme"], r["gains"], r["initial_input"], r["scenario"])
                        == (scheme, gains, initial_input, scenario)]
                its = {f"{t:g}": [r["settled"][f"{t:g}"] for r in mine] for t in THRESHOLDS_DEG}
                first = {f"{t:g}": [r["reached"][f"{t:g}"] for r in mine] for t in THRESHOLDS_DEG}
                at = {i: float(np.nanmean([r["curve"][i - 1] for r in mine])) for i in (1, min(10, k), k)}
                blown = sum(s != "ok" for r in mine for s in r["status"])
                row = {"gains": gains, "initial_input": initial_input, "scenario": scenario, "scheme": scheme,
                       "settled": {t: {"iterations": [i for i in v if i is not None],
                                       "settled": sum(i is not None for i in v)} for t, v in its.items()},
                       "first_below": dict(first.items()),
                       "seeds": len(mine), "rms_at": at, "terminated_trials": blown}
                rows.append(row)
                print(f"{scheme:12s} {PAPER_TABLE1[scheme]:5d} "
                      + " ".join(f"{_iterations(v, k):>16s}" for v in its.values())
                      + f" {at[1]:8.2f} {at[min(10, k)]:7.2f} {at[k]:7.2f}"
                      + (f"  ({blown} trials blew up)" if blown else ""))
            print()

    # the feedback baselines, for scale (no learning: every iteration is the same)
    env = gym.make("BRHL/Track-v0")
    feedback = {name: evaluate(cls.for_env(env), env, 1, seed=args.seeds[0])[0].rms_deg
                for name, cls in (("pd", PDController), ("computed_torque", ComputedTorqueController))}
    print("Feedback baselines, nominal: " + ", ".join(f"{k} {v:.2f} deg" for k, v in feedback.items()) + "\n")

    # the lifted analysis of the nominal environment
    model = identify(env, nominal_input(env))
    initial = model_feedforward(env)
    d = model.feedthrough_deg()
    analysis = []
    print("Convergence analysis on the identified lifted model (nominal): paper's condition with D = first "
          "Markov parameter, lifted map's spectral radius and norm (on the learned input)")
    print(f"{'reading':30s} {'paper rho':>9s} {'lifted rho':>10s} {'norm':>9s}  predicted / measured E_RMS, "
          "iterations 1, 2, 5, 10")
    for gains, initial_input in READINGS:
        for scheme in SCHEMES:
            cfg = config_of(scheme, gains, initial_input)
            lifted = LiftedILC(model, cfg)
            em = lifted.error_map()
            pred = lifted.predict_rms(k, initial=initial if initial_input == "model" else None)
            meas = next(r["curve"] for r in runs if (r["scheme"], r["gains"], r["initial_input"], r["scenario"],
                                                     r["seed"]) == (scheme, gains, initial_input, "nominal",
                                                                    args.seeds[0]))
            matrices = gain_matrix("gamma", cfg.gamma), gain_matrix("gamma_prime", cfg.gamma_prime)
            rho_paper = paper_condition(*matrices, d)
            analysis.append({"gains": gains, "initial_input": initial_input, "scheme": scheme,
                             "paper_rho": rho_paper, "lifted_rho": em.spectral_radius, "lifted_norm": em.norm,
                             "lifted_error_norm": em.error_norm, "inner_loop_stable": lifted.inner_loop_stable(),
                             "predicted": pred.tolist(), "measured": meas,
                             "predicted_iterations": {f"{t:g}": settled_at(pred, t) for t in THRESHOLDS_DEG}})
            pick = [i for i in (0, 1, 4, 9) if i < k]
            pm = "  ".join(f"{pred[i]:.3g}/{meas[i]:.3g}" for i in pick)
            label = f"{scheme} ({gains}, {initial_input})"
            print(f"{label:30s} {rho_paper:9.3f} {em.spectral_radius:10.3f} {em.norm:9.3g}  {pm}")
    env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"iterations": k, "seeds": list(args.seeds), "thresholds_deg": THRESHOLDS_DEG,
                                    "readings": READINGS, "rows": rows, "runs": runs,
                                    "feedback_rms_deg": feedback, "analysis": analysis,
                                    "feedthrough_deg_per_nm": d.tolist()}, indent=1) + "\n")
    print(f"\nsaved {args.out}")
    return {"rows": rows, "analysis": analysis}


if __name__ == "__main__":
    main()
