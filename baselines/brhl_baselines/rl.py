"""Reinforcement-learning baselines: stable-baselines3 PPO, SAC and TD3 on ``BRHL/Track-v0``.

Two variants per algorithm, with the same observation and reward: ``torque`` (the agent's action is
the bionic leg's normalized torque) and ``residual`` (the action, scaled by :data:`RESIDUAL_SCALE`, is
added to the PD baseline's). Hyperparameters come from ``rl_hyperparameters.yaml``; a trained model
becomes a controller of the common contract through :class:`RLController`. Needs the ``[rl]`` extra.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from brhl_baselines.feedback import PDController
from brhl_gym.errors import ArgumentError

ALGORITHMS = ("ppo", "sac", "td3")
VARIANTS = ("torque", "residual")
RESIDUAL_SCALE = 0.3
"""The residual variant's action is this fraction of the torque limits, added to the PD action."""
HYPERPARAMETERS = Path(__file__).with_name("rl_hyperparameters.yaml")
MODELS = Path(__file__).with_name("models")
"""Where the shipped models live (``<algo>_<variant>.zip``, with a ``.json`` record beside each)."""


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    """ArgumentError naming ``name`` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise ArgumentError(f"{name} must be one of {list(allowed)}; got {value!r}")


def algorithm_class(algo: str):
    """The stable-baselines3 class of ``algo``."""
    check_choice("algo", algo, ALGORITHMS)
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def hyperparameters(algo: str, variant: str, path: Path = HYPERPARAMETERS) -> dict[str, Any]:
    """The constructor arguments of ``algo`` / ``variant`` from the YAML table (plain values, not evaluated)."""
    import yaml

    check_choice("algo", algo, ALGORITHMS)
    check_choice("variant", variant, VARIANTS)
    table = yaml.safe_load(Path(path).read_text())
    return dict(table[algo][variant])


class ResidualPD:
    """PD action plus a scaled residual: a = clip(a_PD(obs) + RESIDUAL_SCALE * r, -1, 1)."""

    def __init__(self, torque_limits) -> None:
        self.pd = PDController(torque_limits)

    def __call__(self, observation: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The combined normalized action."""
        base = self.pd.act(np.asarray(observation, dtype=np.float64), 0)
        return np.clip(base + RESIDUAL_SCALE * np.asarray(residual, dtype=np.float64), -1.0, 1.0).astype(np.float32)


class ResidualActionWrapper(gym.Wrapper):
    """Training wrapper of the residual variant: the agent's action is the residual on top of PD."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.combine = ResidualPD(env.unwrapped.params.bionic.torque_limits)
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        """Reset and remember the observation the next action is computed from."""
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action):
        """Step with the PD action plus the residual."""
        obs, reward, terminated, truncated, info = self.env.step(self.combine(self._obs, action))
        self._obs = obs
        return obs, reward, terminated, truncated, info


def make_training_env(variant: str, **env_kwargs) -> gym.Env:
    """``BRHL/Track-v0`` as the agent of ``variant`` sees it."""
    check_choice("variant", variant, VARIANTS)
    env = gym.make("BRHL/Track-v0", **env_kwargs)
    return ResidualActionWrapper(env) if variant == "residual" else env


class RLController:
    """A stable-baselines3 model as a controller of the common contract (deterministic actions).

    Args:
        model: a trained SB3 model.
        variant: ``"torque"`` or ``"residual"``.
        torque_limits: the bionic leg's torque limits (N m), needed by the residual variant.
    """

    def __init__(self, model, variant: str, torque_limits=None) -> None:
        check_choice("variant", variant, VARIANTS)
        self.model, self.variant = model, variant
        if variant == "residual":
            if torque_limits is None:
                raise ArgumentError("torque_limits must be given for variant='residual'")
            self.combine = ResidualPD(torque_limits)

    @classmethod
    def load(cls, path: str | Path, variant: str, env: gym.Env | None = None) -> RLController:
        """Load a saved model (``.zip``); the algorithm is read from the file name's prefix."""
        path = Path(path)
        algo = path.stem.split("_")[0]
        model = algorithm_class(algo).load(path, device="cpu")
        limits = env.unwrapped.params.bionic.torque_limits if env is not None else None
        return cls(model, variant, limits)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The model's action (plus PD in the residual variant)."""
        action, state = self.model.predict(observation, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        if self.variant == "residual":
            action = self.combine(observation, action)
        return np.asarray(action, dtype=np.float32), state
