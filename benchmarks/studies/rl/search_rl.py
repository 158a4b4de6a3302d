"""A hyperparameter search for domain-randomized torque PPO with Optuna's TPE, on tuning seeds only.

Issue 30's "tuning on equal terms": the tuned ILC presets came from a grid of 288 configurations (about
4.1 M simulated steps); this search gives the best RL recipe (the table's ``dr`` preset: torque PPO,
``VecNormalize``, domain randomization over ``combined``, the observed early-end penalty) a budget of the
same order: ``--trials`` (24) configurations x ``--steps`` (150 000) steps each. The space (:func:`sample`)
was fixed before the first trial ran; trial 0 is the ``dr`` preset itself, so the search's winner is
compared with the shipped configuration at the same budget, seed and score.

Each trial trains with :func:`brhl_baselines.train_rl.main` on training seed 10 (the shipped models use
0-4) and is scored by the lowest point of its learning curve (the checkpoint ``--keep-best`` would ship):
the mean E_RMS of one trial on the four tuning conditions (nominal, white_noise, mismatch, combined) and
evaluation seeds 50-54 (the board's are 0-4). Every finished trial is saved at once to
``benchmarks/results/search_rl.json``; a rerun resumes from it (its trials are told to the sampler again),
so a search stopped by a session's end goes on where it stood. With ``--workers`` above 1, trials train side
by side; the sampler asks for each new one knowing which are still running (TPE's constant liar). The script
chooses nothing for the shipped models: a winner becomes one only by retraining at the full budget on the
shipped seeds.

    python benchmarks/studies/rl/search_rl.py [--trials 24] [--steps 150000] [--workers 2]
        [--runs runs/search_rl] [--out benchmarks/results/search_rl.json]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import optuna

from brhl_baselines.rl import hyperparameters
from brhl_baselines.train_rl import Settings, main

TRAINING_SEED = 10
EVAL_SEEDS = (50, 51, 52, 53, 54)
CONDITIONS = ("nominal", "white_noise", "mismatch", "combined")
PRESET = "dr"
RESULTS = Path(__file__).resolve().parents[2] / "results" / "search_rl.json"
SPACE = {
    "learning_rate": ("log-uniform", 3e-5, 3e-3),
    "n_steps": ("choice", 800, 1600, 3200),
    "batch_size": ("choice", 80, 160, 320),
    "n_epochs": ("choice", 5, 10, 20),
    "gamma": ("choice", 0.95, 0.98, 0.99, 0.995),
    "gae_lambda": ("choice", 0.9, 0.95, 0.98),
    "clip_range": ("choice", 0.1, 0.2, 0.3),
    "ent_coef": ("choice", 0.0, 1e-4, 1e-3),
    "width": ("choice", 64, 128, 256),
    "log_std_init": ("uniform", -2.0, 0.0),
}
"""The searched values; the learning rate decays linearly from the sampled one (as in the preset)."""


def distributions() -> dict[str, optuna.distributions.BaseDistribution]:
    """Optuna's distribution of every parameter of :data:`SPACE`."""
    out = {}
    for name, (kind, *values) in SPACE.items():
        out[name] = (optuna.distributions.FloatDistribution(*values, log=True) if kind == "log-uniform" else
                     optuna.distributions.FloatDistribution(*values) if kind == "uniform" else
                     optuna.distributions.CategoricalDistribution(values))
    return out


def sample(trial: optuna.Trial) -> dict:
    """One configuration of :data:`SPACE`, as Optuna's trial draws it."""
    out = {}
    for name, (kind, *values) in SPACE.items():
        out[name] = (trial.suggest_float(name, *values, log=True) if kind == "log-uniform" else
                     trial.suggest_float(name, *values) if kind == "uniform" else
                     trial.suggest_categorical(name, values))
    return out


def preset_point() -> dict:
    """The ``dr`` preset as a point of :data:`SPACE` (trial 0)."""
    table = hyperparameters("ppo", "torque", preset=PRESET)
    point = {k: table[k] for k in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
                                   "ent_coef")}
    point["learning_rate"] = float(str(table["learning_rate"]).removeprefix("lin_"))
    point["width"] = table["policy_kwargs"]["net_arch"][0]
    point["log_std_init"] = table["policy_kwargs"]["log_std_init"]
    return point


def overrides(point: dict) -> dict:
    """The hyperparameters that a point puts over the ``dr`` preset (``train_rl``'s ``extra``)."""
    extra = {k: point[k] for k in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range",
                                   "ent_coef")}
    extra["learning_rate"] = f"lin_{point['learning_rate']:.6g}"
    extra["policy_kwargs"] = {"net_arch": [point["width"]] * 2, "log_std_init": point["log_std_init"]}
    return extra


def train(point: dict, number: int, steps: int, runs: Path) -> dict:
    """Train one configuration; its score (the lowest mean E_RMS on its curve), curve and cost."""
    settings = Settings(algo="ppo", variant="torque", seed=TRAINING_SEED, steps=steps, eval_every=200,
                        eval_seeds=EVAL_SEEDS, eval_conditions=CONDITIONS, keep_best=True, preset=PRESET,
                        out=runs, save=runs / f"trial_{number}.zip", progress=False, threads=1,
                        extra=overrides(point), command="python benchmarks/studies/rl/search_rl.py")
    rec = main(settings)
    return {"number": number, "params": point, "score_rms_deg": rec["best_rms_deg"],
            "final_rms_deg": rec["final_rms_deg"], "steps": rec["total_steps"], "wall_s": rec["wall_s"],
            "curve": [{"steps": c["steps"], "rms_deg": c["rms_deg"]} for c in rec["curve"]]}


def save(path: Path, steps: int, trials: list[dict]) -> dict:
    """Write the search so far: every finished trial, the best, the preset's, and the steps spent."""
    best = min(trials, key=lambda t: t["score_rms_deg"]) if trials else None
    preset = next((t for t in trials if t["number"] == 0), None)
    report = {"command": "python benchmarks/studies/rl/search_rl.py", "preset": PRESET,
              "steps_per_trial": steps, "training_seed": TRAINING_SEED, "eval_seeds": list(EVAL_SEEDS),
              "conditions": list(CONDITIONS), "space": {k: list(v) for k, v in SPACE.items()},
              "score": "lowest mean E_RMS (deg) on the learning curve over the conditions and evaluation seeds",
              "trials_done": len(trials), "steps_spent": sum(t["steps"] for t in trials),
              "best": best, "preset_trial": preset, "trials": trials}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n")
    return report


def run(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=24, help="configurations in all (trial 0: the preset)")
    parser.add_argument("--steps", type=int, default=150_000, help="training steps per configuration")
    parser.add_argument("--runs", type=Path, default=Path("runs/search_rl"), help="folder of the trained agents")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--workers", type=int, default=1, help="trials trained at once (one core each)")
    args = parser.parse_args(argv)
    if args.trials < 1 or args.steps < 1 or args.workers < 1:
        parser.error(f"--trials, --steps and --workers must be positive integers; got {args.trials}, {args.steps}, "
                     f"{args.workers}")
    done: list[dict] = []
    if args.out.is_file():
        before = json.loads(args.out.read_text())
        if before.get("steps_per_trial") != args.steps:
            parser.error(f"{args.out} holds a search at {before.get('steps_per_trial')} steps per trial; "
                         f"use --steps {before.get('steps_per_trial')} to resume it, or another --out")
        done = before["trials"]
    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=0, n_startup_trials=6, constant_liar=True))
    for t in done:  # the finished trials, told again
        study.add_trial(optuna.trial.create_trial(params=t["params"], distributions=distributions(),
                                                  value=t["score_rms_deg"]))
    if not done:
        study.enqueue_trial(preset_point())
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    start = time.perf_counter()
    asked = len(done)
    with ProcessPoolExecutor(args.workers) as pool:
        running = {}
        while len(done) < args.trials:
            while len(running) < args.workers and asked < args.trials:  # the sampler knows the running ones
                trial = study.ask()
                point = sample(trial)
                running[pool.submit(train, point, asked, args.steps, args.runs)] = trial
                asked += 1
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                trial = running.pop(future)
                result = future.result()
                study.tell(trial, result["score_rms_deg"])
                done.append(result)
                report = save(args.out, args.steps, sorted(done, key=lambda t: t["number"]))
                print(f"trial {result['number']:2d}: {result['score_rms_deg']:.3f} deg (best so far "
                      f"{report['best']['score_rms_deg']:.3f}, trial {report['best']['number']}); "
                      f"{time.perf_counter() - start:.0f} s", flush=True)
    return save(args.out, args.steps, sorted(done, key=lambda t: t["number"]))


if __name__ == "__main__":
    run()
