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

ERROR_BOUND = 2.0 * math.pi
"""Bound of a tracking error in the observation (rad): the difference of two angles within +-pi."""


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
    the action is 0. Indices beyond the trial read its last step.

    Args:
        env: a ``BRHL/Track-v0`` or ``BRHL/Walk-v0`` environment (wrapped or not).
        leads: the leads j (control steps, >= 0), e.g. ``(0, 3)``: j = 0 is the same step of the last trial.
    """

    def __init__(self, env: gym.Env, leads: Sequence[int] = (0, 3)) -> None:
        leads = tuple(leads)
        gym.utils.RecordConstructorArgs.__init__(self, leads=leads)
        gym.ObservationWrapper.__init__(self, env)
        expect(len(leads) >= 1 and all(isinstance(j, int) and not isinstance(j, bool) and j >= 0 for j in leads),
               "leads", leads, "one or more integer leads >= 0 (control steps)")
        self.leads = leads
        raw = env.unwrapped
        self.n_steps = raw.n_steps
        n_act = env.action_space.shape[0]
        expect(n_act in (3, 6), "env", env, "a BRHL environment (3 or 6 actions)")
        base = env.observation_space
        extra_high = np.concatenate([np.r_[[ERROR_BOUND] * 3, [1.0] * 3] for _ in leads] + [np.ones(1)])
        extra_low = np.concatenate([-extra_high[:-1], np.zeros(1)])
        self.observation_space = gym.spaces.Box(np.concatenate([base.low, extra_low]).astype(np.float32),
                                                np.concatenate([base.high, extra_high]).astype(np.float32),
                                                dtype=np.float32)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None
        self._begin()

    # -- recording ------------------------------------------------------------------------------------
    def _begin(self) -> None:
        self._errors = np.zeros((self.n_steps + 1, 3))
        self._actions = np.zeros((self.n_steps, 3))
        self._n = 0
        self._last = -1  # the last step whose error is recorded

    def _record_error(self, obs: np.ndarray) -> None:
        n = self._n
        if n <= self.n_steps:
            e = obs[OBS_INDEX["reference_q"]].astype(float) - obs[OBS_INDEX["bionic_q"]].astype(float)
            self._errors[n] = e
            self._last = n

    def _finish(self) -> None:
        """The trial just ended: it becomes the previous one (errors held past an early end)."""
        if self._last >= 0:
            self._errors[self._last + 1:] = self._errors[self._last]
        self._previous = (self._errors, self._actions)

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a trial: the one before becomes the previous trial, unless this is an experiment's first."""
        if self._last >= 0:
            self._finish()
        obs, info = self.env.reset(seed=seed, options=options)
        if info.get("iteration", 1) == 1:
            self._previous = None
        self._begin()
        self._record_error(obs)
        return self.observation(obs), info

    def step(self, action):
        """Step the environment, recording the action as applied and the error the observation shows."""
        n = self._n
        if n < self.n_steps:
            a = np.asarray(action, dtype=float).reshape(-1)[:3]
            self._actions[n] = np.clip(a, -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._n = n + 1
        self._record_error(obs)
        return self.observation(obs), reward, terminated, truncated, info

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """The environment's observation and the previous trial's parts at the current step."""
        n = min(self._n, self.n_steps)
        if self._previous is None:
            extra = [0.0] * (6 * len(self.leads)) + [1.0]
        else:
            errors, actions = self._previous
            extra = []
            for j in self.leads:
                extra += errors[min(n + j, self.n_steps)].tolist()
                extra += actions[min(n + j, self.n_steps - 1)].tolist()
            extra.append(0.0)
        out = np.concatenate([np.asarray(observation, dtype=np.float32), np.array(extra, dtype=np.float32)])
        return np.clip(out, self.observation_space.low, self.observation_space.high)


__all__ = ["PreviousTrial"]
