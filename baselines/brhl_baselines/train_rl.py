"""Train a stable-baselines3 agent on ``BRHL/Track-v0`` and record its learning curve on the ILC axis.

Reads top to bottom: settings, environments, model, the evaluation callback, training, saving. The
iteration axis of RL is the training episode: every ``eval_every`` episodes the current policy runs one
trial per evaluation seed through :func:`brhl_baselines.contract.evaluate` (the evaluator of the ILC
controllers), so RL and ILC curves of E_RMS share one axis. The budget is given in episodes (trials) or
steps. Models are saved as SB3 zip files with a JSON record (command, budget, curve) beside them.

    python -m brhl_baselines.train_rl --algo ppo --variant residual --episodes 500
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

import brhl_gym  # noqa: F401  (registers BRHL/Track-v0)
from brhl_baselines.contract import evaluate
from brhl_baselines.rl import ALGORITHMS, VARIANTS, RLController, algorithm_class, check_choice, hyperparameters
from brhl_baselines.rl import make_training_env as make_env
from brhl_gym.errors import ArgumentError


@dataclass
class Settings:
    """What to train and how long."""

    algo: str = "ppo"
    """ppo, sac or td3"""
    variant: str = "torque"
    """torque (the agent outputs the torque) or residual (the agent corrects the PD baseline)"""
    seed: int = 0
    """seed of the agent and of the training environment"""
    episodes: int | None = 200
    """budget in training episodes (trials of 160 steps); ignored when steps is given"""
    steps: int | None = None
    """budget in environment steps"""
    eval_every: int = 20
    """training episodes between evaluations of the current policy"""
    eval_seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    """seeds of the evaluation trials (the leaderboard's)"""
    out: Path = Path("runs")
    """folder of the run (model, record, TensorBoard logs)"""
    save: Path | None = None
    """where to save the model zip (default: OUT/RUN_NAME/model.zip)"""
    tensorboard: bool = False
    """log to TensorBoard (needs the tensorboard package)"""
    progress: bool = True
    """show a progress bar (needs tqdm and rich)"""
    extra: dict = field(default_factory=dict)
    """hyperparameters overriding the YAML table (for tests)"""
    command: str | None = None
    """the command to record beside the model (default: this script's command line)"""


def budget_steps(settings: Settings, steps_per_episode: int) -> int:
    """The step budget: ``steps`` if given, else ``episodes`` trials."""
    if settings.steps is not None:
        if settings.steps < 1:
            raise ArgumentError(f"steps must be a positive integer; got {settings.steps}")
        return settings.steps
    if settings.episodes is None or settings.episodes < 1:
        raise ArgumentError(f"episodes must be a positive integer (or give steps); got {settings.episodes}")
    return settings.episodes * steps_per_episode


def make_callback(settings: Settings, eval_env, curve: list[dict]):
    """An SB3 callback that evaluates the policy every ``eval_every`` finished training episodes.

    Each point is the policy as it stood when that episode ended; the last point is the saved model.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class EvaluateOnTheILCAxis(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = 0

        def _evaluate(self) -> None:
            controller = RLController(self.model, settings.variant, eval_env.unwrapped.params.bionic.torque_limits)
            rms = [evaluate(controller, eval_env, 1, seed=s)[0].rms_deg for s in settings.eval_seeds]
            curve.append({"episode": self.episodes, "steps": self.num_timesteps, "rms_deg": float(np.mean(rms)),
                          "rms_deg_seeds": rms})
            self.logger.record("eval/rms_deg", float(np.mean(rms)))

        def _on_training_start(self) -> None:
            self._evaluate()  # episode 0: the untrained policy

        def _on_training_end(self) -> None:
            # the saved model: it replaces a point taken at the same episode before the last update
            self._evaluate()
            if len(curve) > 1 and curve[-2]["episode"] == curve[-1]["episode"]:
                del curve[-2]

        def _on_step(self) -> bool:
            for done in self.locals["dones"]:
                if done:
                    self.episodes += 1
                    if self.episodes % settings.eval_every == 0:
                        self._evaluate()
            return True

    return EvaluateOnTheILCAxis()


def main(args: Settings | list[str] | None = None) -> dict:
    """Train, evaluate along the way, save; returns the run's record."""
    settings = args if isinstance(args, Settings) else parse(args)
    check_choice("algo", settings.algo, ALGORITHMS)
    check_choice("variant", settings.variant, VARIANTS)
    run_name = f"BRHL-Track-v0__{settings.algo}-{settings.variant}__{settings.seed}__{int(time.time())}"
    run_dir = settings.out / run_name

    # environments: one to train on, one for evaluation (never stepped by the agent)
    env = make_env(settings.variant)
    env.reset(seed=settings.seed)
    env.action_space.seed(settings.seed)
    eval_env = make_env("torque")
    steps_per_episode = env.unwrapped.n_steps
    total = budget_steps(settings, steps_per_episode)

    # the model, from the YAML table
    params = hyperparameters(settings.algo, settings.variant) | settings.extra
    noise_std = params.pop("action_noise_std", None)
    if noise_std is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        n = env.action_space.shape[0]
        params["action_noise"] = NormalActionNoise(np.zeros(n), noise_std * np.ones(n))
    model = algorithm_class(settings.algo)(
        "MlpPolicy", env, seed=settings.seed, device="cpu", verbose=0,
        tensorboard_log=str(run_dir / "tb") if settings.tensorboard else None, **params)

    # training, with the policy evaluated on the ILC axis
    curve: list[dict] = []
    start = time.perf_counter()
    model.learn(total_timesteps=total, callback=make_callback(settings, eval_env, curve),
                progress_bar=settings.progress, tb_log_name=run_name)
    wall = time.perf_counter() - start

    # saving: the model and its record
    save = settings.save or run_dir / "model.zip"
    save.parent.mkdir(parents=True, exist_ok=True)
    model.save(save)
    below = [c["episode"] for c in curve if c["rms_deg"] < 2.0]
    record = {
        "run": run_name,
        "command": settings.command or " ".join(["python -m brhl_baselines.train_rl", *(args if isinstance(args, list)
                                                                                   else sys.argv[1:])]),
        "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()},
        "hyperparameters": hyperparameters(settings.algo, settings.variant) | settings.extra,
        "total_steps": int(model.num_timesteps),
        "episodes": int(model.num_timesteps // steps_per_episode),
        "wall_s": wall,
        "steps_per_second": model.num_timesteps / wall,
        "curve": curve,
        "best_rms_deg": min(c["rms_deg"] for c in curve),
        "final_rms_deg": curve[-1]["rms_deg"],
        "episodes_to_2deg": below[0] if below else None,
    }
    save.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n")
    env.close()
    eval_env.close()
    print(f"{run_name}: {record['total_steps']} steps in {wall:.0f} s ({record['steps_per_second']:.0f} steps/s); "
          f"best E_RMS {record['best_rms_deg']:.2f} deg, final {record['final_rms_deg']:.2f} deg, "
          f"below 2 deg from episode {record['episodes_to_2deg']}; saved {save}")
    return record


def parse(argv: list[str] | None) -> Settings:
    """Command-line flags from the fields of :class:`Settings` (their docstrings are the help)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo", help="algorithm")
    parser.add_argument("--variant", choices=VARIANTS, default="torque", help="torque or residual")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=200, help="budget in training episodes (trials)")
    parser.add_argument("--steps", type=int, default=None, help="budget in steps (overrides --episodes)")
    parser.add_argument("--eval-every", type=int, default=20, help="episodes between evaluations")
    parser.add_argument("--eval-seeds", type=lambda s: tuple(int(x) for x in s.split(",")), default=(0, 1, 2, 3, 4))
    parser.add_argument("--out", type=Path, default=Path("runs"))
    parser.add_argument("--save", type=Path, default=None, help="model zip path")
    parser.add_argument("--tensorboard", action="store_true")
    parser.add_argument("--no-progress", dest="progress", action="store_false")
    a = parser.parse_args(argv)
    return Settings(algo=a.algo, variant=a.variant, seed=a.seed, episodes=a.episodes, steps=a.steps,
                    eval_every=a.eval_every, eval_seeds=a.eval_seeds, out=a.out, save=a.save,
                    tensorboard=a.tensorboard, progress=a.progress)


if __name__ == "__main__":
    main()
