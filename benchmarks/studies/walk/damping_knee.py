"""The damper knee braked by finite-state damping against the tracking ILC, and the choice of its defaults.

The tracking ILC (the tuned open-closed law, walking preset) asks the MR damper for torques that often need
power, which a brake cannot give. :class:`~brhl_baselines.damping_knee.DampingKnee` only ever asks for
damping. Both control hip and ankle alike (the tuned ILC); they differ in the bionic knee only.

1. Choice, on tuning seeds: a grid of the stance and pre-swing dampings, then the
   terminal-extension damping on the grid's best, each run ``--strides`` strides from the same start on
   the damper knee with ``walk_white_noise``'s torque noise, seeds 1000-1002; the score is the knee's
   E_RMS averaged over strides and seeds (the dynamics are chaotic: one noise-free run per setting ranks
   neighbours by chance). The best goes to the preset file ``damping_knee_tuned.json``
   (:func:`brhl_baselines.presets.damping_knee_schedule`, the leaderboard's ``damping_knee``), or to
   ``--preset``.
2. Check, on seeds that chose nothing: the chosen schedule and the tracking ILC with the same noise on
   seeds 1003-1007, per seed and as mean and spread, and on the noise-free ``walk_mr_damper`` (the
   board's scenario); with the knee's functional measures (swing peak, angle at heel strike, stance
   flexion, against the reference's) and the damper's work.

    python benchmarks/studies/walk/damping_knee.py [--strides 20] [--out benchmarks/results/damping_knee.json]
        [--preset PATH]
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from brhl_baselines.contract import evaluate
from brhl_baselines.damping_knee import DampingKnee, DampingSchedule
from brhl_baselines.presets import PRESET_FILES, make_ilc, write_preset
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import DAMPER, make_env

GRID = {"stance_flexion": (40.0, 80.0), "stance_extension": (10.0, 40.0), "pre_swing": (30.0, 45.0, 70.0, 100.0)}
"""The first stage's settings (N m s/rad), every combination; the swing-flexion damping starts at its default
(it is adapted from stride to stride)."""
TERMINAL = ({"terminal_extension": 0.0}, {"terminal_extension": 30.0, "terminal_angle_deg": 20.0},
            {"terminal_extension": 30.0, "terminal_angle_deg": 30.0})
"""The second stage's terminal-extension settings, on the first stage's best."""
TUNING_SEEDS = (1000, 1001, 1002)
CHECK_SEEDS = (1003, 1004, 1005, 1006, 1007)


def run(env, schedule: DampingSchedule | None, strides: int, seed: int) -> dict:
    """``strides`` strides of the damping knee (``schedule``) or, with None, the tracking ILC alone."""
    ilc = make_ilc(env, "open_closed", "tuned")
    controller = ilc if schedule is None else DampingKnee.for_env(env, ilc, schedule)
    records = evaluate(controller, env, strides, seed=seed)
    last = records[-1].trial
    return {"rms_deg": [r.rms_deg for r in records], "mean_rms_deg": float(np.mean([r.rms_deg for r in records])),
            "status": [r.status for r in records],
            "knee_function_deg": np.round(last["knee_function_deg"][1], 2).tolist(),
            "knee_function_reference_deg": np.round(last["knee_function_reference_deg"], 2).tolist(),
            "knee_work_j": [float(last["knee_work_negative"]), float(last["knee_work_positive"])]}


def line(name: str, r: dict) -> str:
    kf, ref = r["knee_function_deg"], r["knee_function_reference_deg"]
    bad = sum(s != "ok" for s in r["status"])
    return (f"{name:<58} mean E {r['mean_rms_deg']:6.2f}  last {r['rms_deg'][-1]:6.2f} deg  knee swing peak "
            f"{kf[0]:5.1f} (ref {ref[0]:5.1f}) at heel strike {kf[1]:5.1f} ({ref[1]:5.1f}) stance {kf[2]:5.1f} "
            f"({ref[2]:5.1f})  work {r['knee_work_j'][0]:6.1f} J" + (f"  {bad} strides ended early" if bad else ""))


def over_seeds(env, schedule: DampingSchedule | None, strides: int, seeds) -> dict:
    """:func:`run` on each seed, and the mean over seeds of its E_RMS averaged over strides."""
    per_seed = {seed: run(env, schedule, strides, seed) for seed in seeds}
    return {"mean_rms_deg": float(np.mean([r["mean_rms_deg"] for r in per_seed.values()])), "seeds": per_seed}


def spread(name: str, per_seed: dict) -> str:
    means = [r["mean_rms_deg"] for r in per_seed.values()]
    lasts = [r["rms_deg"][-1] for r in per_seed.values()]
    return (f"{name}: E averaged over strides {np.mean(means):.2f} +- {np.std(means, ddof=1):.2f} deg, last stride "
            f"{np.mean(lasts):.2f} +- {np.std(lasts, ddof=1):.2f} deg (mean +- sd over {len(means)} seeds)")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="finite-state damping against the tracking ILC on the damper knee")
    parser.add_argument("--strides", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/damping_knee.json"))
    parser.add_argument("--preset", type=Path, default=PRESET_FILES["damping_knee"],
                        help="where the chosen schedule goes (default: the preset file the leaderboard reads)")
    args = parser.parse_args(argv)
    result: dict = {"strides": args.strides, "tuning_seeds": TUNING_SEEDS, "check_seeds": CHECK_SEEDS,
                    "grid": {}, "terminal": {}}
    noisy = make_env("walk_white_noise", **DAMPER)
    try:
        def choose(stage: str, settings) -> dict:
            for setting in settings:
                key = " ".join(f"{k}={v:g}" for k, v in setting.items())
                result[stage][key] = over_seeds(noisy, DampingSchedule(**setting), args.strides, TUNING_SEEDS)
                result[stage][key]["setting"] = setting
                print(f"{key:<66} E averaged over strides and seeds {result[stage][key]['mean_rms_deg']:6.2f} deg")
            return min(result[stage].values(), key=lambda r: r["mean_rms_deg"])["setting"]

        best = choose("grid", [dict(zip(GRID, v, strict=True)) for v in itertools.product(*GRID.values())])
        chosen = choose("terminal", [best | terminal for terminal in TERMINAL])
        schedule = replace(DampingSchedule(), **chosen)
        result["chosen"] = asdict(schedule)
        searched = len(result["grid"]) + len(result["terminal"])
        write_preset("damping_knee", {"best": result["chosen"], "searched": searched, "tuning_seeds": TUNING_SEEDS,
                                      "strides": args.strides, "scenario": "walk_white_noise with the damper knee",
                                      "command": "python benchmarks/studies/walk/damping_knee.py"}, args.preset)
        print(f"chosen {chosen} of {searched} settings, written to {args.preset}")
        result["check"] = {name: over_seeds(noisy, s, args.strides, CHECK_SEEDS)
                           for name, s in (("tracking_ilc", None), ("damping_knee", schedule))}
    finally:
        noisy.close()
    for name, check in result["check"].items():
        for seed, r in check["seeds"].items():
            print(line(f"{name}, torque noise, seed {seed}", r))
        print(spread(name, check["seeds"]))
    env = make_env("walk_mr_damper")
    try:
        result["noise_free"] = {"tracking_ilc": run(env, None, args.strides, 0),
                                "damping_knee": run(env, schedule, args.strides, 0)}
    finally:
        env.close()
    for name, r in result["noise_free"].items():
        print(line(f"{name}, walk_mr_damper", r))
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
