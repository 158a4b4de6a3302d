"""Gymnasium wrappers of brhl-gym: the previous trial as part of the observation.

An ILC law learns from the previous trial's error and input (the paper's Eq. 2:
u_k[n] = u_{k-1}[n] + G e_k[n] + G' e_{k-1}[n + m]). :class:`PreviousTrial` gives a policy the same
information, so that an agent can learn how to improve from trial to trial.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.errors import expect

_REFERENCE_Q, _BIONIC_Q = OBS_INDEX["reference_q"], OBS_INDEX["bionic_q"]

ERROR_BOUND = 2.0 * math.pi
"""Bound of a tracking error in the observation (rad): the difference of two angles within +-pi."""


class TrialMemory:
    """The previous trial's bionic error and action at a few leads: what :class:`PreviousTrial` appends.

    One code path for the wrapper and for a controller that keeps its own memory (an agent trained on the
    wrapped environment and evaluated on the plain one). Per trial: :meth:`record_error` at steps 0 .. N
    (the error the observation shows), :meth:`record_action` at steps 0 .. N - 1, then :meth:`finish`.

    Args:
        n_steps: steps per trial (N).
        leads: the leads j (control steps, >= 0).
    """

    def __init__(self, n_steps: int, leads: Sequence[int]) -> None:
        leads = tuple(leads)
        expect(len(leads) >= 1 and all(isinstance(j, int) and not isinstance(j, bool) and j >= 0 for j in leads),
               "leads", leads, "one or more integer leads >= 0 (control steps)")
        self.n_steps, self.leads = n_steps, leads
        self.size = 6 * len(leads) + 1
        """Length of :meth:`features`."""
        self.forget()

    def forget(self) -> None:
        """A new experiment: no previous trial."""
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        first = np.zeros(self.size)
        first[-1] = 1.0
        self._table = np.broadcast_to(first, (self.n_steps + 1, self.size))
        """:meth:`features` by step n = 0 .. N, built once per trial by :meth:`finish`."""
        self.begin()

    def begin(self) -> None:
        """Start recording a trial."""
        self._errors = np.zeros((self.n_steps + 1, 3))
        self._actions = np.zeros((self.n_steps, 3))
        self.step = 0
        self._last = -1  # the last step whose error is recorded

    def record_error(self, error: np.ndarray, step: int | None = None) -> None:
        """The bionic error (rad, 3) shown at ``step`` (default: the current step)."""
        n = self.step if step is None else step
        if n <= self.n_steps:
            self._errors[n] = error
            self._last = max(self._last, n)

    def record_action(self, action: np.ndarray) -> None:
        """The bionic action applied at the current step (clipped to +-1); the trial moves one step on."""
        if self.step < self.n_steps:
            # numpy's clip in plain floats, NaN kept
            self._actions[self.step] = [min(max(x, -1.0), 1.0) for x in float_list(action)[:3]]
        self.step += 1

    def finish(self) -> None:
        """The trial ended: it becomes the previous one (errors held past an early end)."""
        if self._last >= 0:
            self._errors[self._last + 1:] = self._errors[self._last]
            self._previous = errors, actions = self._errors, self._actions
            steps = np.arange(self.n_steps + 1)
            parts = []
            for j in self.leads:
                parts += [errors[np.minimum(steps + j, self.n_steps)], actions[np.minimum(steps + j, self.n_steps - 1)]]
            self._table = np.concatenate([*parts, np.zeros((self.n_steps + 1, 1))], axis=1)
        self.begin()

    @property
    def first(self) -> bool:
        """No previous trial (an experiment's first iteration)."""
        return self._previous is None

    def previous_action(self) -> np.ndarray:
        """u_{k-1}[n] at the current step n (zeros in the first iteration)."""
        if self._previous is None:
            return np.zeros(3)
        return self._previous[1][min(self.step, self.n_steps - 1)]

    def previous_error(self, lead: int = 0) -> np.ndarray:
        """e_{k-1}[n + lead] at the current step n (rad, 3; zeros in the first iteration)."""
        if self._previous is None:
            return np.zeros(3)
        return self._previous[0][min(self.step + lead, self.n_steps)]

    def features(self) -> np.ndarray:
        """[e_{k-1}[n + j], u_{k-1}[n + j] for j in leads] + [first-iteration flag] at the current step n."""
        return self._table[min(self.step, self.n_steps)].copy()

    def observe(self, observation: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
        """``observation`` followed by :meth:`features`, float32, clipped to ``space``."""
        features = self._table[min(self.step, self.n_steps)]
        return np.concatenate([np.asarray(observation, dtype=np.float32), features.astype(np.float32)]).clip(
            space.low, space.high)


def memory_observation_space(base: gym.spaces.Box, leads: Sequence[int]) -> gym.spaces.Box:
    """``base`` followed by :meth:`TrialMemory.features`' bounds: +-2 pi rad, +-1 per lead, then [0, 1]."""
    extra_high = np.concatenate([np.r_[[ERROR_BOUND] * 3, [1.0] * 3] for _ in leads] + [np.ones(1)])
    extra_low = np.concatenate([-extra_high[:-1], np.zeros(1)])
    return gym.spaces.Box(np.concatenate([base.low, extra_low]).astype(np.float32),
                          np.concatenate([base.high, extra_high]).astype(np.float32), dtype=np.float32)


def float_list(values) -> list[float]:
    """A 1-D array (or a batch of one) as a list of Python floats, exactly (float32 -> float64 is exact).

    The per-step form of ``np.asarray(values, dtype=float).reshape(-1)``: plain floats do the same float64
    operations as arrays without numpy's per-call overhead on three values.
    """
    if type(values) is np.ndarray and values.ndim == 1:
        return values.tolist()
    return np.asarray(values, dtype=np.float64).reshape(-1).tolist()


def bionic_error(observation: np.ndarray) -> np.ndarray:
    """Reference minus measured bionic angle (rad, 3) of an environment observation."""
    if type(observation) is np.ndarray and observation.ndim == 1:  # per step: plain floats, the same float64 maths
        o = observation.tolist()
        return np.array([r - q for r, q in zip(o[_REFERENCE_Q], o[_BIONIC_Q], strict=True)])
    o = np.asarray(observation, dtype=float)
    return o[_REFERENCE_Q] - o[_BIONIC_Q]


class PreviousTrial(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Appends the previous trial's bionic tracking error and action, a few steps ahead, and a first-trial flag.

    At control step n of iteration k the observation gains, for each lead j of ``leads``:

    | part | size | bounds | unit |
    |------|------|--------|------|
    | e_{k-1}[n + j]: the bionic tracking error (reference minus measured, hip, knee, ankle) | 3 | +-2 pi | rad |
    | u_{k-1}[n + j]: the bionic action applied (clipped to the action space) | 3 | +-1 | 1 |

    then one flag, 1 in an experiment's first iteration (where both are 0) and 0 after. The error is the
    one the observation showed at that step (e[N], the error after the last step, completes it), as an ILC
    controller records it; past the end of a trial that ended early, the error holds its last value and
    the action is 0. Indices beyond the trial read its last step. The record is a :class:`TrialMemory`.

    Args:
        env: a ``BRHL/Track-v0`` or ``BRHL/Walk-v0`` environment (wrapped or not).
        leads: the leads j (control steps, >= 0), e.g. ``(0, 3)``: j = 0 is the same step of the last trial.
    """

    def __init__(self, env: gym.Env, leads: Sequence[int] = (0, 3)) -> None:
        leads = tuple(leads)
        gym.utils.RecordConstructorArgs.__init__(self, leads=leads)
        gym.ObservationWrapper.__init__(self, env)
        self.memory = TrialMemory(env.unwrapped.n_steps, leads)
        self.leads, self.n_steps = leads, self.memory.n_steps
        n_act = env.action_space.shape[0]
        expect(n_act in (3, 6), "env", env, "a BRHL environment (3 or 6 actions)")
        self.observation_space = memory_observation_space(env.observation_space, leads)
        self._started = False

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a trial: the one before becomes the previous trial, unless this is an experiment's first."""
        if self._started:
            self.memory.finish()
        obs, info = self.env.reset(seed=seed, options=options)
        if info.get("iteration", 1) == 1:
            self.memory.forget()
        self._started = True
        self.memory.record_error(bionic_error(obs))
        return self.observation(obs), info

    def step(self, action):
        """Step the environment, recording the action as applied and the error the observation shows."""
        self.memory.record_action(action)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.memory.record_error(bionic_error(obs))
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """The environment's observation and the previous trial's parts at the current step."""
        return self.memory.observe(observation, self.observation_space)


class ExperimentCycle(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Starts a new experiment (a new plant and disturbance streams) every ``iterations`` episodes.

    For training across experiments: a trainer resets without a seed after every episode, so the
    environment alone would run one endless experiment. Experiment i (from 0) starts with
    ``reset(seed=base + i)``, where ``base`` is the seed of the last seeded reset (default 0). Put it
    inside :class:`PreviousTrial`, which forgets at every experiment's first iteration.

    Args:
        env: a ``BRHL`` environment.
        iterations: iterations (episodes) per experiment, K.
    """

    def __init__(self, env: gym.Env, iterations: int = 30) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, iterations=iterations)
        gym.Wrapper.__init__(self, env)
        expect(isinstance(iterations, int) and not isinstance(iterations, bool) and iterations >= 1, "iterations",
               iterations, "a positive integer (episodes per experiment)")
        self.iterations = iterations
        self._base, self._episodes = 0, 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """The next iteration, or the next experiment's first every ``iterations`` episodes."""
        if seed is not None:
            self._base, self._episodes = seed, 0
        if self._episodes % self.iterations == 0:
            seed = self._base + self._episodes // self.iterations
        self._episodes += 1
        return self.env.reset(seed=seed, options=options)


__all__ = ["ExperimentCycle", "PreviousTrial", "TrialMemory", "bionic_error", "memory_observation_space"]
