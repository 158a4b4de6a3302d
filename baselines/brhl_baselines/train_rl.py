"""Train a stable-baselines3 agent on ``BRHL/Track-v0`` (or ``Walk-v0``) and record its learning curve on the ILC axis.

Reads top to bottom: settings, the training options, environments, model, the evaluation callback,
training, saving. The iteration axis of RL is the training episode: every ``eval_every`` episodes the
current policy runs one trial per evaluation seed through :func:`brhl_baselines.contract.evaluate` (the
evaluator of the ILC controllers), so RL and ILC curves of E_RMS share one axis. The memory variant, which
learns across iterations, is evaluated instead over ``eval_iterations`` iterations of the ``mismatch``
plant (a new plant per seed): each point has E_RMS at the first and the last iteration. The budget is
given in episodes (trials) or steps. Models are saved as SB3 zip files with a JSON record (command,
budget, curve) beside them; at every evaluation the model and its record so far are saved (``"complete":
false``), so a run stopped early leaves a checkpoint that ``--resume`` continues.

Options that the shipped models did not use, each off unless asked for (``rl_hyperparameters.yaml``'s
header lists the YAML keys; ``--set KEY=VALUE`` overrides one, the value read as YAML):

- ``normalize``: train on ``VecNormalize``; its statistics are saved beside the model
  (:func:`~brhl_baselines.rl.normalizer_path`) and carried into the numpy export.
- ``learning_rate: lin_3e-4`` (also ``clip_range``): a linear schedule to 0
  (:class:`~brhl_baselines.rl_options.LinearSchedule`).
- ``early_end_penalty``: :class:`~brhl_baselines.rl.EarlyEndPenalty` on the training env.
- ``domain_randomization``: a tuning condition's name (``combined``): train under its disturbances, a new
  plant every experiment (:func:`~brhl_baselines.rl.make_training_env`).
- ``--preset zoo``: rl-zoo3's SAC / TD3 settings for PyBullet tasks instead of the table's entry.
- ``--eval-conditions`` and ``--keep-best``: evaluate on named tuning conditions
  (:data:`~brhl_baselines.rl.TUNING_CONDITIONS`) and ship the checkpoint with the lowest mean E_RMS
  there, on seeds the leaderboard does not use; the last iterate is kept in ``last/`` for ``--resume``.

Every record has ``flatness``: the last fifth of the curve against the fifth before
(:func:`~brhl_baselines.rl_options.flatness`).

    python -m brhl_baselines.train_rl --algo ppo --variant residual --episodes 500
    python -m brhl_baselines.train_rl --algo ppo --variant memory --steps 1000000 --eval-every 200
    python -m brhl_baselines.train_rl --algo sac --preset zoo --set normalize=true --steps 1000000
    python -m brhl_baselines.train_rl --eval-seeds 1000,1001,1002 --eval-conditions nominal,mismatch --keep-best
    python -m brhl_baselines.train_rl --env walk --preset dr --eval-seeds 100,101,102 \
        --eval-conditions nominal,white_noise --keep-best

``--env walk`` trains on ``BRHL/Walk-v0`` (one episode is one stride); its checkpoint may be chosen on
:data:`~brhl_baselines.rl.WALK_TUNING_CONDITIONS` only.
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
from brhl_baselines.numpy_policy import export
from brhl_baselines.rl import (
    ALGORITHMS,
    LEADERBOARD_SEEDS,
    MEMORY_TRAINING_SEED,
    TRAINING_ENVS,
    TUNING_CONDITIONS,
    VARIANTS,
    WALK_TUNING_CONDITIONS,
    RLController,
    algorithm_class,
    check_choice,
    hyperparameters,
    normalizer_path,
    uses_memory,
)
from brhl_baselines.rl import make_training_env as make_env
from brhl_baselines.rl_options import acting, flatness, make_model
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import ParameterMismatch

MEMORY_EVAL_DISTURBANCES = (ParameterMismatch(0.10, 0.03),)
"""The memory variant's evaluation plant: the levels of the benchmark's ``mismatch`` scenario."""


@dataclass
class Settings:
    """What to train and how long."""

    algo: str = "ppo"
    """ppo, sac or td3"""
    variant: str = "torque"
    """torque (the agent outputs the torque) or residual (the agent corrects the PD baseline)"""
    seed: int = 0
    """seed of the agent and of the training environment"""
    env: str = "track"
    """the environment to train and evaluate on: track (BRHL/Track-v0) or walk (BRHL/Walk-v0)"""
    episodes: int | None = 200
    """budget in training episodes (trials of 160 steps); ignored when steps is given"""
    steps: int | None = None
    """budget in environment steps"""
    eval_every: int = 20
    """training episodes between evaluations of the current policy"""
    eval_seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    """seeds of the evaluation trials (the leaderboard's; keep_best needs others)"""
    eval_iterations: int = 10
    """iterations per evaluation experiment of the memory variant (the others run one)"""
    eval_conditions: tuple[str, ...] = ()
    """names from TUNING_CONDITIONS to evaluate on (default: nominal; mismatch for the memory variants)"""
    keep_best: bool = False
    """save the evaluated checkpoint with the lowest mean E_RMS instead of the last iterate"""
    preset: str | None = None
    """a preset of the YAML table (``zoo``) instead of the entry of algo / variant"""
    resume: Path | None = None
    """a saved model zip (with its record beside it) to continue training from"""
    out: Path = Path("runs")
    """folder of the run (model, record, TensorBoard logs)"""
    save: Path | None = None
    """where to save the model zip (default: OUT/RUN_NAME/model.zip)"""
    tensorboard: bool = False
    """log to TensorBoard (needs the tensorboard package)"""
    progress: bool = True
    """show a progress bar (needs tqdm and rich)"""
    threads: int | None = None
    """torch threads (torch.set_num_threads; default: torch's choice). On a loaded 2-core machine, SAC with
    the zoo preset ran 800 steps in 24 s with 1 thread and not 800 in 500 s with 2"""
    extra: dict = field(default_factory=dict)
    """hyperparameters overriding the YAML table (``--set``; tests)"""
    command: str | None = None
    """the command to record beside the model (default: this script's command line)"""


def last_path(save: Path) -> Path:
    """Where ``keep_best`` keeps the last iterate of the model shipped at ``save`` (for ``--resume``)."""
    return save.parent / "last" / save.name


# -- evaluation ---------------------------------------------------------------------------------------------------
def budget_steps(settings: Settings, steps_per_episode: int) -> int:
    """The step budget: ``steps`` if given, else ``episodes`` trials."""
    if settings.steps is not None:
        if settings.steps < 1:
            raise ArgumentError(f"steps must be a positive integer; got {settings.steps}")
        return settings.steps
    if settings.episodes is None or settings.episodes < 1:
        raise ArgumentError(f"episodes must be a positive integer (or give steps); got {settings.episodes}")
    return settings.episodes * steps_per_episode


def check_evaluation(settings: Settings) -> None:
    """ArgumentError unless the evaluation settings can be used (and, to choose, are tuning ones)."""
    if settings.eval_iterations < 1:
        raise ArgumentError(f"eval_iterations must be a positive integer; got {settings.eval_iterations}")
    check_choice("env", settings.env, tuple(TRAINING_ENVS))
    allowed = WALK_TUNING_CONDITIONS if settings.env == "walk" else tuple(TUNING_CONDITIONS)
    for name in settings.eval_conditions:
        check_choice(f"eval_conditions on {settings.env}", name, allowed)
    reported = sorted(set(settings.eval_seeds) & set(LEADERBOARD_SEEDS))
    if settings.keep_best and reported:
        raise ArgumentError(f"keep_best chooses a checkpoint, so eval_seeds must avoid the leaderboard's seeds "
                            f"{LEADERBOARD_SEEDS[0]}-{LEADERBOARD_SEEDS[-1]}; got {reported}")


def make_eval_envs(settings: Settings) -> dict:
    """The evaluation environments by condition (``""``: the default one)."""
    if settings.eval_conditions:
        return {name: make_env("torque", env=settings.env, disturbances=TUNING_CONDITIONS[name])
                for name in settings.eval_conditions}
    return {"": (make_env("torque", env=settings.env, disturbances=MEMORY_EVAL_DISTURBANCES)
                 if uses_memory(settings.variant) else make_env("torque", env=settings.env))}


def evaluation_point(model, settings: Settings, eval_envs, episodes: int, steps: int) -> dict:
    """E_RMS of the current policy on the evaluation seeds (for memory: at its first and last iteration).

    ``eval_envs``: one env (the default) or a mapping from condition to env; with conditions, ``rms_deg``
    is the mean over conditions and seeds, and ``conditions`` has each one's mean.
    """
    envs = eval_envs if isinstance(eval_envs, dict) else {"": eval_envs}
    iterations = settings.eval_iterations if uses_memory(settings.variant) else 1
    runs = {}
    for name, eval_env in envs.items():
        raw = eval_env.unwrapped
        controller = RLController(acting(model), settings.variant, raw.params.bionic.torque_limits, raw.n_steps)
        runs[name] = [[r.rms_deg for r in evaluate(controller, eval_env, iterations, seed=s)]
                      for s in settings.eval_seeds]
    every = [r for rs in runs.values() for r in rs]
    point = {"episode": episodes, "steps": steps, "rms_deg": float(np.mean([r[-1] for r in every])),
             "rms_deg_seeds": [r[-1] for r in every]}
    if iterations > 1:
        point |= {"iterations": iterations, "rms_deg_first": float(np.mean([r[0] for r in every])),
                  "rms_deg_seeds_first": [r[0] for r in every]}
    if set(runs) != {""}:
        point["conditions"] = {name: float(np.mean([r[-1] for r in rs])) for name, rs in runs.items()}
    return point


def make_callback(settings: Settings, eval_env, curve: list[dict], checkpoint):
    """An SB3 callback that evaluates the policy every ``eval_every`` finished training episodes.

    Each point is the policy as it stood when that episode ended; the last point is the saved model
    (with ``keep_best``: the last iterate, and the chosen checkpoint is one of the points). After each point
    ``checkpoint()`` saves the model and the record so far.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class EvaluateOnTheILCAxis(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.episodes = curve[-1]["episode"] if curve else 0

        def _evaluate(self) -> None:
            curve.append(evaluation_point(self.model, settings, eval_env, self.episodes, self.num_timesteps))
            self.logger.record("eval/rms_deg", curve[-1]["rms_deg"])

        def _on_training_start(self) -> None:
            if not curve:
                self._evaluate()  # episode 0: the untrained policy
                if settings.keep_best:
                    checkpoint()

        def _on_training_end(self) -> None:
            # the saved model: it replaces a point taken at the same episode before the last update, unless
            # keep_best may ship that point's checkpoint (then the curve keeps every point it chose from)
            self._evaluate()
            if not settings.keep_best and len(curve) > 1 and curve[-2]["episode"] == curve[-1]["episode"]:
                del curve[-2]

        def _on_step(self) -> bool:
            for done in self.locals["dones"]:
                if done:
                    self.episodes += 1
                    if self.episodes % settings.eval_every == 0:
                        self._evaluate()
                        checkpoint()
            return True

    return EvaluateOnTheILCAxis()


# -- training -----------------------------------------------------------------------------------------------------
def main(args: Settings | list[str] | None = None) -> dict:
    """Train, evaluate along the way, save; returns the run's record."""
    settings = args if isinstance(args, Settings) else parse(args)
    check_choice("algo", settings.algo, ALGORITHMS)
    check_choice("variant", settings.variant, VARIANTS)
    check_evaluation(settings)
    if settings.threads is not None:
        import torch

        torch.set_num_threads(settings.threads)
    env_id = TRAINING_ENVS[settings.env].replace("/", "-")
    run_name = f"{env_id}__{settings.algo}-{settings.variant}__{settings.seed}__{int(time.time())}"
    run_dir = settings.out / run_name
    save = settings.save or (settings.resume if settings.resume is not None else run_dir / "model.zip")
    last = last_path(save) if settings.keep_best else save
    command = settings.command or " ".join(["python -m brhl_baselines.train_rl",
                                            *(args if isinstance(args, list) else sys.argv[1:])])

    # environments: one to train on, one per evaluation condition (never stepped by the agent)
    table = hyperparameters(settings.algo, settings.variant, preset=settings.preset)
    params = table | settings.extra
    randomized = params.get("domain_randomization")
    env = make_env(settings.variant, env=settings.env, early_end_penalty=params.get("early_end_penalty"),
                   domain_randomization=randomized)
    # disturbed training experiments draw from seeds apart from the benchmark's
    disturbed = uses_memory(settings.variant) or randomized is not None
    env.reset(seed=MEMORY_TRAINING_SEED + 1000 * settings.seed if disturbed else settings.seed)
    env.action_space.seed(settings.seed)
    eval_envs = make_eval_envs(settings)
    steps_per_episode = env.unwrapped.n_steps
    total = budget_steps(settings, steps_per_episode)

    # the model, from the YAML table, or the checkpoint to resume
    curve: list[dict] = []
    chosen: dict | None = None
    previous_wall = 0.0
    if settings.resume is not None:
        before = json.loads(settings.resume.with_suffix(".json").read_text())
        source = last_path(settings.resume) if settings.keep_best else settings.resume
        if not source.is_file():
            source = settings.resume
        train_env = env
        if normalizer_path(source).is_file():
            from stable_baselines3.common.monitor import Monitor
            from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

            train_env = VecNormalize.load(str(normalizer_path(source)), DummyVecEnv([lambda: Monitor(env)]))
        model = algorithm_class(settings.algo).load(source, env=train_env, device="cpu")
        curve, previous_wall, chosen = before["curve"], before["wall_s"], before.get("chosen")
        # the record keeps every command that trained the model: the first run's, then each resume's
        run_name, command = before["run"], f"{before['command']} && {command}"
    else:
        model = make_model(settings.algo, params, env, settings.seed,
                           tensorboard_log=str(run_dir / "tb") if settings.tensorboard else None)

    start = time.perf_counter()

    def record(complete: bool) -> dict:
        wall = previous_wall + time.perf_counter() - start
        below = [c["episode"] for c in curve if c["rms_deg"] < 2.0]
        rec = {
            "run": run_name,
            "command": command,
            "complete": complete,
            "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()},
            "hyperparameters": params,
            "budget_steps": total,
            "total_steps": int(model.num_timesteps),
            "episodes": int(model.num_timesteps // steps_per_episode),
            "wall_s": wall,
            "steps_per_second": model.num_timesteps / wall if wall > 0 else float("nan"),
            "curve": curve,
            "best_rms_deg": min(c["rms_deg"] for c in curve),
            "final_rms_deg": curve[-1]["rms_deg"],
            "episodes_to_2deg": below[0] if below else None,
            "flatness": flatness(curve),
        }
        if settings.keep_best:
            rec["chosen"] = chosen
        return rec

    def save_model(path: Path, with_export: bool) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        model.save(path)
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(normalizer_path(path)))
        if with_export:
            export(model, path.with_suffix(".npz"))  # the policy in numpy, for the benchmark

    def checkpoint(complete: bool = False) -> dict:
        nonlocal chosen
        save_model(last, with_export=not settings.keep_best)
        point = curve[-1]
        if settings.keep_best and (chosen is None or point["rms_deg"] < chosen["rms_deg"]):
            chosen = {k: point[k] for k in ("episode", "steps", "rms_deg")}
            save_model(save, with_export=True)
        rec = record(complete)
        save.parent.mkdir(parents=True, exist_ok=True)
        save.with_suffix(".json").write_text(json.dumps(rec, indent=1) + "\n")
        return rec

    # training, with the policy evaluated on the ILC axis
    remaining = total - model.num_timesteps
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=make_callback(settings, eval_envs, curve, checkpoint),
                    progress_bar=settings.progress, tb_log_name=run_name,
                    reset_num_timesteps=settings.resume is None)
    rec = checkpoint(complete=True)
    env.close()
    for eval_env in eval_envs.values():
        eval_env.close()
    kept = f"; kept episode {chosen['episode']} ({chosen['rms_deg']:.2f} deg)" if chosen else ""
    print(f"{run_name}: {rec['total_steps']} steps in {rec['wall_s']:.0f} s ({rec['steps_per_second']:.0f} steps/s); "
          f"best E_RMS {rec['best_rms_deg']:.2f} deg, final {rec['final_rms_deg']:.2f} deg, "
          f"below 2 deg from episode {rec['episodes_to_2deg']}{kept}; saved {save}")
    return rec


def _assignment(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` with the value read as YAML (a plain value: never evaluated)."""
    import yaml

    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE; got {text!r}")
    return key, yaml.safe_load(value)


def parse(argv: list[str] | None) -> Settings:
    """Command-line flags from the fields of :class:`Settings` (their docstrings are the help)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo", help="algorithm")
    parser.add_argument("--variant", choices=VARIANTS, default="torque", help="torque, residual or memory")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env", choices=tuple(TRAINING_ENVS), default="track",
                        help="train on BRHL/Track-v0 (track) or BRHL/Walk-v0 (walk)")
    parser.add_argument("--episodes", type=int, default=200, help="budget in training episodes (trials)")
    parser.add_argument("--steps", type=int, default=None, help="budget in steps (overrides --episodes)")
    parser.add_argument("--eval-every", type=int, default=20, help="episodes between evaluations")
    parser.add_argument("--eval-seeds", type=lambda s: tuple(int(x) for x in s.split(",")), default=(0, 1, 2, 3, 4))
    parser.add_argument("--eval-iterations", type=int, default=10,
                        help="iterations per evaluation experiment (memory variant)")
    parser.add_argument("--eval-conditions", type=lambda s: tuple(s.split(",")), default=(),
                        help=f"comma-separated conditions to evaluate on, of {list(TUNING_CONDITIONS)}")
    parser.add_argument("--keep-best", action="store_true",
                        help="ship the evaluated checkpoint with the lowest E_RMS (needs non-leaderboard seeds)")
    parser.add_argument("--preset", default=None, help="a preset of the hyperparameter table (zoo)")
    parser.add_argument("--set", dest="extra", type=_assignment, action="append", default=[],
                        metavar="KEY=VALUE", help="override one hyperparameter (VALUE read as YAML)")
    parser.add_argument("--resume", type=Path, default=None, help="continue from this saved model zip")
    parser.add_argument("--out", type=Path, default=Path("runs"))
    parser.add_argument("--save", type=Path, default=None, help="model zip path")
    parser.add_argument("--tensorboard", action="store_true")
    parser.add_argument("--no-progress", dest="progress", action="store_false")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    a = parser.parse_args(argv)
    return Settings(algo=a.algo, variant=a.variant, seed=a.seed, env=a.env, episodes=a.episodes, steps=a.steps,
                    eval_every=a.eval_every, eval_seeds=a.eval_seeds, eval_iterations=a.eval_iterations,
                    eval_conditions=a.eval_conditions, keep_best=a.keep_best, preset=a.preset,
                    resume=a.resume, out=a.out, save=a.save, tensorboard=a.tensorboard, progress=a.progress,
                    threads=a.threads, extra=dict(a.extra))


if __name__ == "__main__":
    main()
