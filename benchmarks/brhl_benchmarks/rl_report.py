"""Score the shipped RL models with the common evaluator, nominal and under white noise.

For each model in ``baselines/brhl_baselines/models/``: its training record (budget, throughput, episodes to E_RMS <
2 deg during training, best E_RMS on the training curve) and the E_RMS of the saved policy, mean over
the leaderboard's seeds, in the nominal and the white-noise scenario. Saves
``benchmarks/results/rl_models.json``.

    python -m brhl_benchmarks.rl_report
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.rl import MODELS, RLController
from brhl_benchmarks.run import DEFAULT_SEEDS as LEADERBOARD_SEEDS
from brhl_benchmarks.scenarios import make_env


def main(out: Path = Path("benchmarks/results/rl_models.json")) -> list[dict]:
    rows = []
    for path in sorted(MODELS.glob("*.zip")):
        record = json.loads(path.with_suffix(".json").read_text())
        variant = record["settings"]["variant"]
        row = {"model": path.stem, "size_mb": path.stat().st_size / 1e6, "episodes": record["episodes"],
               "steps": record["total_steps"], "steps_per_second": record["steps_per_second"],
               "training_episodes_to_2deg": record["episodes_to_2deg"], "training_best_rms_deg": record["best_rms_deg"],
               "command": record["command"]}
        for scenario in ("nominal", "white_noise"):
            env = make_env(scenario)
            controller = RLController.load(path, variant, env)
            rms = [evaluate(controller, env, 1, seed=s)[0].rms_deg for s in LEADERBOARD_SEEDS]
            row[f"{scenario}_rms_deg"] = float(np.mean(rms))
            env.close()
        rows.append(row)
        print(f"{row['model']:14s} {row['size_mb']:5.2f} MB  {row['episodes']:5d} episodes  "
              f"{row['steps_per_second']:6.0f} steps/s  E_RMS nominal {row['nominal_rms_deg']:6.2f} deg, "
              f"white noise {row['white_noise_rms_deg']:6.2f} deg  (best on the training curve "
              f"{row['training_best_rms_deg']:.2f}, below 2 deg from episode {row['training_episodes_to_2deg']})")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"saved {out}")
    return rows


if __name__ == "__main__":
    main()
