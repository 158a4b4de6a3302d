"""Score the shipped RL models with the common evaluator, nominal and under white noise.

A model trained on Walk-v0 (``train_rl --env walk``) is scored on ``walk_nominal`` and ``walk_white_noise``
(``env`` in its row), the others on Track-v0's ``nominal`` and ``white_noise``.

For each model in ``baselines/brhl_baselines/models/``: its training record (budget, throughput, episodes to E_RMS <
2 deg during training, best E_RMS on the training curve) and the E_RMS of the saved policy, mean over
the leaderboard's seeds, in the nominal and the white-noise scenario; for the memory agents also E_RMS
at iterations 1 and 30 of the mismatch scenario. Saves ``benchmarks/results/rl_models.json`` and
``benchmarks/results/fig_rl_training.png`` (the training curves against environment steps, with the
tuned open-closed ILC's curve on the same axis: its iteration k at k x 160 steps).

    python benchmarks/studies/rl/rl_report.py [--only ppo_memory,ppo_torque] [--out benchmarks/results/rl_models.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.rl import MODELS, RLController, uses_memory
from brhl_benchmarks.protocol import DEFAULT_SEEDS as LEADERBOARD_SEEDS
from brhl_benchmarks.report.intervals import two_level_intervals
from brhl_benchmarks.scenarios import make_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

MEMORY_ITERATIONS = 30
"""Iterations of the memory agents' experiments (the leaderboard's K)."""


def score_memory(path: Path, variant: str) -> dict:
    """A memory agent over K iterations of the mismatch plant, seeds 0-4: E@1, E@K and their ratio."""
    env = make_env("mismatch")
    controller = RLController.load(path, variant, env)
    curves = [[r.rms_deg for r in evaluate(controller, env, MEMORY_ITERATIONS, seed=s)] for s in LEADERBOARD_SEEDS]
    env.close()
    first, last = np.array([c[0] for c in curves]), np.array([c[-1] for c in curves])
    return {"mismatch_rms_deg_at_1": float(first.mean()),
            f"mismatch_rms_deg_at_{MEMORY_ITERATIONS}": float(last.mean()),
            "mismatch_ratio_first_to_last": float(np.mean(first / last)),
            "mismatch_curve": np.mean(curves, 0).tolist()}


def figure(rows: list[dict], out: Path) -> Path:
    """Training curves against environment steps, with the tuned ILC's on the same axis (k x 160 steps)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from brhl_baselines.presets import make_ilc

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    for ax, memory in zip(axes, (False, True), strict=True):
        for row in rows:
            if uses_memory(row["variant"]) != memory:
                continue
            curve = json.loads(Path(row["record"]).read_text())["curve"]
            steps = [max(c["steps"], 1) for c in curve]
            ax.plot(steps, [c["rms_deg"] for c in curve], label=f"{row['model']} (seed {row['training_seed']})")
            if memory:
                ax.plot(steps, [c["rms_deg_first"] for c in curve], ls=":", color=ax.lines[-1].get_color(),
                        label=f"{row['model']}, iteration 1")
        scenario = "mismatch" if memory else "nominal"
        env = make_env(scenario)
        ilc = [r.rms_deg for r in evaluate(make_ilc(env, "open_closed", "tuned"), env, 30, seed=0)]
        env.close()
        ax.plot(np.arange(1, 31) * 160, ilc, "k--", label=f"open_closed_ilc (tuned), {scenario}, k x 160 steps")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(2.0, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("environment steps (ILC: iteration k at k x 160)")
        ax.set_ylabel("E_RMS (deg)")
        ax.set_title("memory agents, mismatch seeds 100-102: E@10 solid, E@1 dotted" if memory
                     else "torque and residual agents: one trial, nominal, seeds 0-4")
        ax.legend(fontsize=7)
    path = out.parent / "fig_rl_training.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


SEEDS_DIR = MODELS / "seeds"
"""Further training seeds of a shipped model: ``<model>__seed<k>.zip`` (the shipped model is seed 0)."""


def last_fifth_change(curve: list[dict], total_steps: int) -> float | None:
    """Relative change of the mean evaluated E_RMS over the last 20 % of training against the 20 % before.

    The issue's "flattened" test: under 5 % of improvement (> -0.05) means the curve has flattened.
    """
    last = [c["rms_deg"] for c in curve if c["steps"] > 0.8 * total_steps]
    before = [c["rms_deg"] for c in curve if 0.6 * total_steps < c["steps"] <= 0.8 * total_steps]
    if not last or not before:
        return None
    return float(np.mean(last) / np.mean(before) - 1.0)


def score(path: Path) -> dict:
    """One saved model: its record's figures, and E_RMS nominal and under white noise on seeds 0-4."""
    record = json.loads(path.with_suffix(".json").read_text())
    variant = record["settings"]["variant"]
    model = path.stem.split("__")[0]
    row = {"model": model, "training_seed": record["settings"]["seed"], "variant": variant,
           "record": str(path.with_suffix(".json")), "size_mb": path.stat().st_size / 1e6,
           "episodes": record["episodes"], "steps": record["total_steps"],
           "steps_per_second": record["steps_per_second"], "complete": record.get("complete", True),
           "training_episodes_to_2deg": record["episodes_to_2deg"], "training_best_rms_deg": record["best_rms_deg"],
           "training_last_fifth_change": last_fifth_change(record["curve"], record["total_steps"]),
           "command": record["command"]}
    walk = record["settings"].get("env", "track") == "walk"  # a Walk-v0 agent: its walking twins
    row["env"] = "walk" if walk else "track"
    for scenario in ("nominal", "white_noise"):
        env = make_env(f"walk_{scenario}" if walk else scenario)
        controller = RLController.load(path, variant, env)
        rms = [evaluate(controller, env, 1, seed=s)[0].rms_deg for s in LEADERBOARD_SEEDS]
        row[f"{scenario}_rms_deg"] = float(np.mean(rms))
        row[f"{scenario}_rms_deg_seeds"] = rms
        env.close()
    if uses_memory(variant):
        row |= score_memory(path, variant)
    return row


def across_seeds(rows: list[dict]) -> list[dict]:
    """IQM and two-level 95 % bootstrap interval of E_RMS per model with more than one training seed.

    Over all (training seed, evaluation seed) runs, nominal and under white noise; each replication draws
    the training seeds, then each drawn seed's evaluation seeds (:func:`two_level_intervals`).
    """
    out = []
    for model in sorted({r["model"] for r in rows}):
        mine = [r for r in rows if r["model"] == model]
        if len(mine) < 2:
            continue
        rec = {"model": model, "training_seeds": sorted(r["training_seed"] for r in mine)}
        for scenario in ("nominal", "white_noise"):
            stack = np.array([r[f"{scenario}_rms_deg_seeds"] for r in mine], dtype=float)[:, :, None]
            two = two_level_intervals(stack)
            rec[scenario] = {"iqm": two["iqm"], "ci95": two["iqm_ci95"], "runs": int(stack.size),
                             "interval": "two-level bootstrap: training seeds, then evaluation seeds"}
        if uses_memory(mine[0]["variant"]):  # the improvement from trial to trial, per training seed
            rec["mismatch_ratio_first_to_last"] = [r["mismatch_ratio_first_to_last"] for r in mine]
            rec[f"mismatch_rms_deg_at_{MEMORY_ITERATIONS}"] = [r[f"mismatch_rms_deg_at_{MEMORY_ITERATIONS}"]
                                                               for r in mine]
        out.append(rec)
        print(f"{model:20s} over training seeds {rec['training_seeds']} x evaluation seeds: IQM E_RMS nominal "
              f"{rec['nominal']['iqm']:.2f} deg [{rec['nominal']['ci95'][0]:.2f}, {rec['nominal']['ci95'][1]:.2f}], "
              f"white noise {rec['white_noise']['iqm']:.2f} deg")
    return out


def main(argv: list[str] | None = None) -> dict:
    """Score every shipped model (and its further training seeds); write the JSON and the figure."""
    parser = argparse.ArgumentParser(description="score the shipped RL models")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/rl_models.json"))
    parser.add_argument("--only", type=lambda s: set(s.split(",")), default=None, help="model names, e.g. ppo_memory")
    args = parser.parse_args(argv)
    paths = sorted(MODELS.glob("*.zip")) + sorted(SEEDS_DIR.glob("*.zip"))
    rows = []
    for path in paths:
        if args.only and path.stem.split("__")[0] not in args.only:
            continue
        row = score(path)
        rows.append(row)
        memory = (f"; mismatch E@1 {row['mismatch_rms_deg_at_1']:.2f}, E@{MEMORY_ITERATIONS} "
                  f"{row[f'mismatch_rms_deg_at_{MEMORY_ITERATIONS}']:.2f} deg" if uses_memory(row["variant"]) else "")
        print(f"{row['model']:20s} seed {row['training_seed']}  {row['steps']:8d} steps  "
              f"{row['steps_per_second']:6.0f} steps/s  E_RMS nominal {row['nominal_rms_deg']:6.2f} deg, "
              f"white noise {row['white_noise_rms_deg']:6.2f} deg  (best on the training curve "
              f"{row['training_best_rms_deg']:.2f}, below 2 deg from episode {row['training_episodes_to_2deg']})"
              + memory)
    result = {"models": rows, "across_training_seeds": across_seeds(rows)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"saved {args.out} and {figure(rows, args.out)}")
    return result


if __name__ == "__main__":
    main()
