"""The training options of :mod:`brhl_baselines.train_rl`: schedules, observation normalization, the model, flatness.

Each is off unless the hyperparameter table (``rl_hyperparameters.yaml``) or ``train_rl --set`` asks for it,
so the shipped models' entries build the models they built:

- ``learning_rate: lin_3e-4`` (also ``clip_range``, ``clip_range_vf``): rl-zoo3's linear schedule from the
  value to 0 (:class:`LinearSchedule`);
- ``normalize: true`` or a mapping of :class:`Normalization`'s fields: train on SB3's ``VecNormalize``;
- ``action_noise_std``: Gaussian exploration noise (TD3);
- ``early_end_penalty``, ``domain_randomization``: read by :func:`brhl_baselines.rl.make_training_env`, not here.

:func:`flatness` is the issue's test of a finished curve: its last 20 % improved less than 5 %.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from brhl_baselines.rl import NormalizedPolicy, algorithm_class
from brhl_gym.errors import ArgumentError

SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")
"""Hyperparameters that may be a ``lin_<value>`` schedule."""
OPTIONS = ("normalize", "early_end_penalty", "domain_randomization", "action_noise_std")
"""Table keys that set up the training rather than the SB3 constructor."""
FLAT_TOLERANCE = 0.05
"""A curve is flat when its last fifth improved less than this fraction on the fifth before (issue 30)."""


@dataclass(frozen=True)
class LinearSchedule:
    """rl-zoo3's ``lin_<value>``: ``value`` times SB3's remaining progress, from ``value`` at the start to 0.

    The progress is over the whole budget, resumes included; a resume that raises the budget raises the rate.
    """

    initial: float

    def __call__(self, progress_remaining: float) -> float:
        """The value at ``progress_remaining`` (1 at the start of training, 0 at its end)."""
        return progress_remaining * self.initial


def schedule(value):
    """A ``lin_<value>`` string as a :class:`LinearSchedule`; a number as itself."""
    if isinstance(value, str):
        head, _, number = value.partition("_")
        try:
            initial = float(number)
        except ValueError:
            initial = None
        if head != "lin" or initial is None or not math.isfinite(initial):
            raise ArgumentError(f"a schedule must be a number or 'lin_<number>'; got {value!r}")
        return LinearSchedule(initial)
    return value


@dataclass(frozen=True)
class Normalization:
    """The ``VecNormalize`` arguments of the ``normalize`` key (SB3's defaults; rewards not normalized)."""

    norm_obs: bool = True
    norm_reward: bool = False
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    epsilon: float = 1e-8

    @classmethod
    def from_value(cls, value) -> Normalization | None:
        """``true`` -> the defaults, a mapping -> those fields, ``false`` or absent -> None."""
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        known = {f.name for f in fields(cls)}
        if not isinstance(value, dict) or set(value) - known:
            raise ArgumentError(f"normalize must be true, false or a mapping of {sorted(known)}; got {value!r}")
        return cls(**value)


def split_options(params: dict) -> tuple[dict, dict]:
    """The table's entry as (SB3 constructor arguments with schedules parsed, the :data:`OPTIONS` given)."""
    kwargs = {k: (schedule(v) if k in SCHEDULED else v) for k, v in params.items() if k not in OPTIONS}
    return kwargs, {k: params[k] for k in OPTIONS if k in params}


def vectorize(env, normalization: Normalization, gamma: float):
    """``env`` in a one-env ``DummyVecEnv`` (with SB3's ``Monitor``) under ``VecNormalize``."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    return VecNormalize(DummyVecEnv([lambda: Monitor(env)]), gamma=gamma, **asdict(normalization))


def make_model(algo: str, params: dict, env, seed: int, tensorboard_log: str | None = None):
    """A new SB3 model of ``algo`` on ``env`` from the table's entry ``params`` (options included).

    ``action_noise_std`` becomes Gaussian action noise; ``normalize`` wraps ``env`` in :func:`vectorize`
    (the model's ``get_vec_normalize_env()``); ``early_end_penalty`` belongs to the env
    (:func:`~brhl_baselines.rl.make_training_env`) and is ignored here.
    """
    kwargs, options = split_options(params)
    noise_std = options.get("action_noise_std")
    if noise_std is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        n = env.action_space.shape[0]
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), noise_std * np.ones(n))
    normalization = Normalization.from_value(options.get("normalize"))
    if normalization is not None:
        env = vectorize(env, normalization, kwargs.get("gamma", 0.99))
    return algorithm_class(algo)("MlpPolicy", env, seed=seed, device="cpu", verbose=0,
                                 tensorboard_log=tensorboard_log, **kwargs)


def acting(model):
    """What acts for ``model`` in an evaluation: itself, or behind its ``VecNormalize`` statistics."""
    normalizer = model.get_vec_normalize_env()
    return model if normalizer is None else NormalizedPolicy(model, normalizer)


def last_fifth_change(curve: list[dict], key: str = "rms_deg") -> float | None:
    """Relative change of the mean ``key`` over the curve's last fifth (in steps) against the fifth before.

    With S the last point's steps: mean over steps in (0.8 S, S] divided by the mean over (0.6 S, 0.8 S],
    minus 1; negative while the error still falls. None where either fifth has no point.
    """
    if not curve:
        return None
    total = curve[-1]["steps"]
    last = [c[key] for c in curve if c["steps"] > 0.8 * total]
    before = [c[key] for c in curve if 0.6 * total < c["steps"] <= 0.8 * total]
    if not last or not before:
        return None
    return float(np.mean(last) / np.mean(before) - 1.0)


def flatness(curve: list[dict], tolerance: float = FLAT_TOLERANCE) -> dict:
    """Whether the curve is flat: its last fifth improved less than ``tolerance`` (a rise counts as flat).

    Returns ``{"last_fifth_change": c, "flat": c > -tolerance}``, ``flat`` None where c cannot be measured.
    """
    change = last_fifth_change(curve)
    return {"last_fifth_change": change, "flat": None if change is None else change > -tolerance,
            "tolerance": tolerance}
