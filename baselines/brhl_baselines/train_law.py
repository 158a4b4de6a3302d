"""Train a learned ILC law with PPO on :class:`~brhl_baselines.ilc_law_env.ILCLawEnv` (one step per trial).

Reads top to bottom: settings, environments, model, evaluation on tuning tasks, training loop with
checkpoints, saving. Training as the field trains: ``VecNormalize`` on observations and rewards (its
observation statistics carried into the numpy export), an initial log-std of -1, a learning rate decaying
linearly to 0, experiments drawn from the training distribution
(:data:`~brhl_gym.experiment_distribution.TRAINING_DISTRIBUTION`, no kind of the board's held-out suite).
Every ``eval_every`` steps the current policy's numpy export (what ships) runs the tuning tasks: the
experiments the training distribution draws from :data:`TUNING_SEEDS`, seeds the board never uses; the
export with the best mean return there is shipped (``--save``), the last iterate kept beside it for
``--resume``. The record (``.json`` beside the model) holds the command, the budget, the hyperparameters,
the evaluation curve and its flatness.

    python -m brhl_baselines.train_law --seed 0 --steps 12000 --save runs/law/ppo_ilc_law.zip
    python -m brhl_baselines.train_law --seed 0 --steps 24000 --save runs/law/ppo_ilc_law.zip --resume
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from brhl_baselines.ilc_law import ACTION_NAMES
from brhl_baselines.ilc_law_env import ILCLawEnv
from brhl_baselines.numpy_policy import NumpyPolicy, export
from brhl_baselines.rl_options import LinearSchedule, flatness

TUNING_SEEDS = (1000, 1001, 1002, 1003, 1004, 1005)
"""Seeds of the tuning experiments that choose the shipped checkpoint (drawn from the training distribution)."""
HYPERPARAMETERS = {"n_envs": 4, "n_steps": 64, "batch_size": 64, "n_epochs": 10, "gamma": 0.99, "gae_lambda": 0.95,
                   "learning_rate": 3e-4, "clip_range": 0.2, "ent_coef": 0.0, "log_std_init": -1.0,
                   "net_arch": [64, 64]}
"""PPO's settings (``learning_rate`` decays linearly to 0 over the budget); 4 experiments side by side."""


def make_vec(n_envs: int, seed: int):
    """``n_envs`` law environments in one process, seeded seed, seed + 1, ...; normalized observations and rewards."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    vec = make_vec_env(ILCLawEnv, n_envs=n_envs, seed=seed)
    return VecNormalize(vec, norm_obs=True, norm_reward=True, gamma=HYPERPARAMETERS["gamma"])


class ZeroAction:
    """The tuned law with anti-windup: action 0 in every trial (the record's reference point)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Action 0 (8,)."""
        return np.zeros(len(ACTION_NAMES), dtype=np.float32), None


def evaluate_policy(policy, seeds=TUNING_SEEDS) -> dict:
    """The policy's deterministic experiments on ``seeds``: mean return, mean ln E over trials 2..K, E@1, E@K."""
    env = ILCLawEnv()
    returns, first, last = [], [], []
    try:
        for seed in seeds:
            summary, info = env.reset(seed=seed)
            first.append(info["trial_rms_deg"])
            total, done = 0.0, False
            while not done:
                action, _ = policy.predict(summary, deterministic=True)
                summary, reward, done, _, info = env.step(action)
                total += reward
            returns.append(total)
            last.append(info["trial_rms_deg"])
    finally:
        env.close()
    return {"return": float(np.mean(returns)), "rms_deg": float(np.exp(-np.mean(returns) / (env.trials - 1))),
            "first_rms_deg": float(np.mean(first)), "last_rms_deg": float(np.mean(last))}


def save_export(model, path: Path) -> NumpyPolicy:
    """Export ``model`` behind its normalizer's current statistics to ``path`` and load it back."""
    export(model, path, normalizer=model.get_vec_normalize_env())
    return NumpyPolicy(path)


def main(argv: list[str] | None = None) -> int:
    """Train, evaluate on the tuning tasks every ``--eval-every`` steps, ship the best export."""
    parser = argparse.ArgumentParser(prog="python -m brhl_baselines.train_law", description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="the training seed (agent and environments)")
    parser.add_argument("--steps", type=int, default=12_000, help="budget in trials (environment steps)")
    parser.add_argument("--eval-every", type=int, default=1024, help="steps between evaluations")
    parser.add_argument("--save", type=Path, required=True, help="where to save the shipped model (.zip)")
    parser.add_argument("--resume", action="store_true", help="continue the last iterate kept beside --save")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--tuning-seeds", default=",".join(map(str, TUNING_SEEDS)),
                        help="comma-separated seeds of the tuning experiments (default %(default)s)")
    args = parser.parse_args(argv)
    try:
        tuning = tuple(int(s) for s in args.tuning_seeds.split(","))
    except ValueError:
        parser.error(f"--tuning-seeds must be comma-separated integers; got {args.tuning_seeds!r}")
    if args.steps < 1 or args.eval_every < 1:
        parser.error(f"--steps and --eval-every must be positive; got {args.steps} and {args.eval_every}")
    if args.save.suffix != ".zip":
        parser.error(f"--save must name a .zip; got {args.save}")

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(args.threads)
    save = args.save
    save.parent.mkdir(parents=True, exist_ok=True)
    last = save.parent / "last" / save.name
    last.parent.mkdir(exist_ok=True)
    record_path = save.with_suffix(".json")
    hp = HYPERPARAMETERS
    vec = make_vec(hp["n_envs"], args.seed)
    if args.resume:
        record = json.loads(record_path.read_text())
        vec = VecNormalize.load(str(last.with_suffix(".pkl")), vec.venv)
        model = PPO.load(last, env=vec, learning_rate=LinearSchedule(hp["learning_rate"]))
        done, curve, best = record["steps"], record["curve"], record["best"]
    else:
        model = PPO("MlpPolicy", vec, seed=args.seed, verbose=0, n_steps=hp["n_steps"], batch_size=hp["batch_size"],
                    n_epochs=hp["n_epochs"], gamma=hp["gamma"], gae_lambda=hp["gae_lambda"],
                    learning_rate=LinearSchedule(hp["learning_rate"]), clip_range=hp["clip_range"],
                    ent_coef=hp["ent_coef"],
                    policy_kwargs={"log_std_init": hp["log_std_init"], "net_arch": hp["net_arch"]})
        done, curve, best = 0, [], None
        record = {"command": "python -m brhl_baselines.train_law " + " ".join(sys.argv[1:] if argv is None else argv),
                  "algo": "ppo", "variant": "ilc_law", "seed": args.seed, "hyperparameters": hp,
                  "normalize": {"observations": True, "rewards": True},
                  "tuning_seeds": list(tuning), "wall_s": 0.0,
                  "zero_action": evaluate_policy(ZeroAction(), tuning)}
    record["budget_steps"] = args.steps
    start, wall0 = time.perf_counter(), record["wall_s"]

    def checkpoint() -> None:
        """Evaluate the current export on the tuning experiments, save it, ship it if it is the best."""
        nonlocal best
        steps = int(model.num_timesteps)
        point = {"steps": steps, **evaluate_policy(save_export(model, last.with_suffix(".npz")), tuning)}
        curve.append(point)
        model.save(last)
        vec.save(str(last.with_suffix(".pkl")))
        if best is None or point["return"] > best["return"]:
            best = point
            for suffix in (".zip", ".npz", ".pkl"):
                shutil.copyfile(last.with_suffix(suffix), save.with_suffix(suffix))
        record.update(steps=steps, curve=curve, best=best, complete=steps >= args.steps,
                      wall_s=round(wall0 + time.perf_counter() - start, 1),
                      flatness=flatness(curve), selection="the evaluated export with the best mean return on the "
                      "tuning experiments (tuning_seeds of the training distribution)")
        record_path.write_text(json.dumps(record, indent=1) + "\n")
        print(f"steps {steps}: tuning return {point['return']:.2f} (geometric mean E over trials 2-K "
              f"{point['rms_deg']:.3f} deg, E@K {point['last_rms_deg']:.3f}), best {best['return']:.2f}", flush=True)

    class Every(BaseCallback):
        """Calls :func:`checkpoint` every ``eval_every`` steps and at the budget's end."""

        def _on_step(self) -> bool:
            n, previous = self.model.num_timesteps, self.model.num_timesteps - self.training_env.num_envs
            if n // args.eval_every > previous // args.eval_every or (n >= args.steps > previous):
                checkpoint()
            return True

    if done < args.steps:
        # one learn() over the rest of the budget: the learning rate decays linearly over the whole budget
        model.learn(args.steps - done, reset_num_timesteps=False, callback=Every(), progress_bar=False)
    vec.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
