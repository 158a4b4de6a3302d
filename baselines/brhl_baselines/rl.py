"""Reinforcement-learning baselines: stable-baselines3 PPO, SAC and TD3 on ``BRHL/Track-v0``.

Four variants per algorithm, with the same reward: ``torque`` (the agent's action is the bionic leg's
normalized torque), ``residual`` (the action, scaled by :data:`RESIDUAL_SCALE`, is added to the PD
baseline's) and ``memory`` (the action is the torque, as in ``torque``, and the agent also sees the
previous trial through :class:`brhl_gym.wrappers.PreviousTrial`, the information of an ILC law; trained
across experiments of :data:`MEMORY_ITERATIONS` iterations with randomized plants and noise, so that
what it can learn is how to improve from trial to trial), and ``residual_memory`` (the residual action
with the memory variant's observation). Hyperparameters come from
``rl_hyperparameters.yaml``; a trained model becomes a controller of the common contract through
:class:`RLController`. Needs the ``[rl]`` extra.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from brhl_baselines.feedback import PDController
from brhl_baselines.numpy_policy import NumpyPolicy
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.wrappers import ExperimentCycle, PreviousTrial, TrialMemory, bionic_error, memory_observation_space

ALGORITHMS = ("ppo", "sac", "td3")
VARIANTS = ("torque", "residual", "memory", "residual_memory")
RESIDUAL_SCALE = 0.3
"""The residual variant's action is this fraction of the torque limits, added to the PD action."""
MEMORY_LEADS = (0, 3)
"""Leads j of the memory variant's :class:`~brhl_gym.wrappers.PreviousTrial` (j = 3: the tuned ILC's lead m)."""
MEMORY_ITERATIONS = 30
"""Iterations per training experiment of the memory variant (the leaderboard's K)."""
MEMORY_TRAINING_DISTURBANCES = (TorqueNoise(5.0), SensorNoise(math.radians(0.5)), InitialStateError(math.radians(2.0)),
                                ParameterMismatch(0.10, 0.03))
"""What the memory variant trains under: the levels of the benchmark's ``combined`` scenario (a new plant
per experiment, new noise per iteration)."""
MEMORY_TRAINING_SEED = 10_000
"""Training experiments of seed s use env seeds 10 000 + 1000 s, ... (apart from the benchmark's seeds)."""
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


def uses_memory(variant: str) -> bool:
    """Whether the agent of ``variant`` sees the previous trial (``memory``, ``residual_memory``)."""
    return variant.endswith("memory")


def is_residual(variant: str) -> bool:
    """Whether the action of ``variant`` corrects the PD controller (``residual``, ``residual_memory``)."""
    return variant.startswith("residual")


def make_training_env(variant: str, **env_kwargs) -> gym.Env:
    """``BRHL/Track-v0`` as the agent of ``variant`` sees it.

    The memory variants train under :data:`MEMORY_TRAINING_DISTURBANCES` unless ``disturbances`` is
    given, in experiments of :data:`MEMORY_ITERATIONS` iterations.
    """
    check_choice("variant", variant, VARIANTS)
    if uses_memory(variant):
        env_kwargs.setdefault("disturbances", MEMORY_TRAINING_DISTURBANCES)
    env = gym.make("BRHL/Track-v0", **env_kwargs)
    if uses_memory(variant):
        env = PreviousTrial(ExperimentCycle(env, MEMORY_ITERATIONS), MEMORY_LEADS)
    return ResidualActionWrapper(env) if is_residual(variant) else env


class RLController:
    """A stable-baselines3 model as a controller of the common contract (deterministic actions).

    Args:
        model: a trained SB3 model.
        variant: one of :data:`VARIANTS`.
        torque_limits: the bionic leg's torque limits (N m), needed by the residual variant.
        n_steps: steps per trial, for the memory variant's record of the previous trial.

    A memory variant keeps the previous trial itself (a :class:`~brhl_gym.wrappers.TrialMemory`, as
    :class:`~brhl_gym.wrappers.PreviousTrial` does in training), so it runs on the plain environment and
    learns across the iterations of the evaluator: ``forget`` / ``end_trial`` as the ILC controllers.
    """

    def __init__(self, model, variant: str, torque_limits=None, n_steps: int = 160) -> None:
        check_choice("variant", variant, VARIANTS)
        self.model, self.variant = model, variant
        if is_residual(variant):
            if torque_limits is None:
                raise ArgumentError(f"torque_limits must be given for variant={variant!r}")
            self.combine = ResidualPD(torque_limits)
        self.memory = TrialMemory(n_steps, MEMORY_LEADS) if uses_memory(variant) else None
        self._space: gym.spaces.Box | None = None

    @classmethod
    def load(cls, path: str | Path, variant: str, env: gym.Env | None = None) -> RLController:
        """Load a saved model, from its numpy export where there is one (needs no torch).

        The export is the ``.npz`` beside the ``.zip``; without it, the SB3 ``.zip`` itself is loaded (the
        algorithm read from the file name's prefix).
        """
        path = Path(path)
        if path.with_suffix(".npz").is_file():
            model = NumpyPolicy(path.with_suffix(".npz"))
        else:
            model = algorithm_class(path.stem.split("_")[0]).load(path, device="cpu")
        limits = env.unwrapped.params.bionic.torque_limits if env is not None else None
        return cls(model, variant, limits, env.unwrapped.n_steps if env is not None else 160)

    def forget(self) -> None:
        """A new experiment: a memory variant forgets the previous trial."""
        if self.memory is not None:
            self.memory.forget()

    def end_trial(self, trial: dict) -> None:
        """A memory variant completes the trial's errors (the one after the last step) and keeps it."""
        if self.memory is not None:
            n = trial["steps"]
            self.memory.record_error(trial["reference"][-1] - trial["q_measured"][-1, 3:], step=n)
            self.memory.finish()

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The model's action, plus PD in the residual variants; the memory variants show it the previous trial.

        A memory variant records the error and the applied action as :class:`PreviousTrial` does.
        """
        shown = observation
        if self.memory is not None:
            if self._space is None:
                low = np.full(len(observation), -np.inf, dtype=np.float32)
                self._space = memory_observation_space(gym.spaces.Box(low, -low), MEMORY_LEADS)
            self.memory.record_error(bionic_error(observation))
            shown = self.memory.observe(observation, self._space)
        action, state = self.model.predict(shown, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        if is_residual(self.variant):
            action = self.combine(observation, action)
        action = np.asarray(action, dtype=np.float32)
        if self.memory is not None:
            self.memory.record_action(action)
        return action, state
