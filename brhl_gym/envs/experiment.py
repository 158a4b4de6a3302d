"""``BRHL/Experiment-v0``: one episode is one experiment of K trials on one plant and one gait (meta-RL)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from brhl_gym.envs.track import DEFAULT_CONTROL_DT, DEFAULT_PERIOD, RMS_GRID, BRHLTrackEnv
from brhl_gym.errors import ArgumentError, TrialOverError, expect
from brhl_gym.experiment_distribution import TRAINING_DISTRIBUTION, ExperimentDistribution, ExperimentTask
from brhl_gym.gait import GaitReference
from brhl_gym.robot.params import BRHLParams
from brhl_gym.trial import rms_deg
from brhl_gym.wrappers import ERROR_BOUND, TrialMemory, bionic_error, memory_observation_space

EXPERIMENT_ID = "BRHL/Experiment-v0"
"""The registered id."""
DEFAULT_TRIALS = 30
"""K, trials per experiment, unless ``trials`` is given."""
RESET_OPTIONS = ("task",)
"""Keys allowed in ``reset(options=...)``."""
VECTORIZATION_MODES = ("sync", "async")
"""What :func:`make_experiment_vec` accepts."""


class BRHLExperimentEnv(gym.Env):
    r"""K trials of ``BRHL/Track-v0`` on one plant and one gait as one episode: the meta-RL setting.

    ## Description

    ``BRHL/Track-v0`` makes one trial (one gait period) an episode, so no return spans more than one
    trial, and an agent cannot be rewarded for learning from trial to trial. Here one episode is one
    experiment of iterative learning control: K trials (``trials``, 30) of the same plant on the same
    gait, each from the same initial state, with the previous trial in the observation. A return spans
    the whole experiment, so a policy is scored on how fast it improves and where it ends.

    ``reset(seed=s)`` draws the experiment from ``distribution``
    (:class:`~brhl_gym.experiment_distribution.ExperimentDistribution`, default
    :data:`~brhl_gym.experiment_distribution.TRAINING_DISTRIBUTION`): a plant family (named disturbances
    at stated levels), a gait family and its variant (a time-warped, reshaped gait,
    :mod:`brhl_gym.gait_variant`), and the seed of a fresh ``BRHLTrackEnv`` built on that gait with those
    disturbances, which realizes them (the mismatched plant, the noise) from that seed. A ``reset()``
    without a seed draws the next experiment from the same generator. ``reset(options={"task": task})``
    runs a given :class:`~brhl_gym.experiment_distribution.ExperimentTask` instead of drawing one (to
    evaluate on named tasks). :attr:`task` is the experiment under way, :attr:`track` its environment.

    Within the experiment, the step that ends trial k < K resets the track environment (its next
    iteration) and returns the first observation of trial k + 1; the agent never calls ``reset`` between
    trials.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: ``BRHL/Track-v0``'s normalized bionic torques (hip, knee T2, ankle).

    ## Observation Space

    ``Box(low, high, (32 + 6 L + 2,), float32)``, L the number of ``leads`` (the default (0, 3): 46):

    | index | observation | bounds | unit |
    |-------|-------------|--------|------|
    | 0-31 | ``BRHL/Track-v0``'s observation (see its table) | as there | as there |
    | 32 + 6 i .. 34 + 6 i | e_{k-1}[n + j_i]: the previous trial's bionic error, lead j_i | +-2 pi | rad |
    | 35 + 6 i .. 37 + 6 i | u_{k-1}[n + j_i]: the previous trial's bionic action, lead j_i | +-1 | 1 |
    | 32 + 6 L | first-trial flag: 1 in trial 1 (the previous-trial parts are 0), else 0 | [0, 1] | 1 |
    | 33 + 6 L | k / K, the trial's index over the trials per experiment | [0, 1] | 1 |

    The previous-trial parts are :class:`~brhl_gym.wrappers.PreviousTrial`'s, from one
    :class:`~brhl_gym.wrappers.TrialMemory`: past the end of a trial that blew up, its last error is held
    and its action is 0. A non-finite value in the step observation of a blow-up is replaced by its upper
    bound, so no NaN reaches the agent or the memory of the next trial.

    ## Rewards

    ``BRHL/Track-v0``'s step reward (``reward_tracking + reward_effort``, weights ``tracking_weight`` and
    ``effort_weight``, the effort term as ``effort_penalty`` says), summed over every step of all K
    trials: the return is the experiment's.

    **Ending early saves no steps.** Every reward is negative, so a return that simply stopped at a
    blow-up would pay for it. Here a trial that ends early in a physics blow-up (``BRHL/Track-v0``'s
    termination) is scored as if it had run on to its end at the state it blew up in: the step that
    blew up is paid once for itself and once for each of the trial's N - n remaining steps (its reward
    times N - n + 1), the trial's E_RMS is taken with its last error held to the end (as the board
    scores it), and the experiment goes on with the next trial, so none of the remaining trials' costs is
    escaped either. A blow-up gains only where the state it ends in tracks better than the rest of the
    trial would have. A non-finite step reward (a non-finite state) counts as the reward at the
    observation's error bound, 2 pi rad on every joint, at the largest effort term: -tracking_weight *
    3 (2 pi)^2 - effort_weight * 3 (times 4 with ``effort_penalty="change"``, a swing from -1 to 1).

    ## Starting State

    ``BRHL/Track-v0``'s (the planned gait's initial posture plus any initial-state error), on the
    experiment's gait. Every trial starts there.

    ## Episode End

    Termination after the K-th trial's last step, also when that trial blew up. No ``TimeLimit`` is
    registered: the episode always ends by termination within K N steps (N = ``period / control_dt``,
    160), and ``truncated`` is True only under a ``TimeLimit`` of your own
    (``gym.make(..., max_episode_steps=...)``). Stepping after the end raises
    :class:`~brhl_gym.errors.TrialOverError`.

    ## Info

    Every step: ``BRHL/Track-v0``'s step info and ``trial_index`` (k, from 1). The step that ends a trial
    adds ``trial`` (``BRHL/Track-v0``'s trial record: arrays, ``rms_deg`` = E_RMS over the rows it
    recorded, ...), ``trial_rms_deg`` (E_RMS in deg with a blown-up trial's last error held),
    ``trial_return`` (the trial's rewards, the held ones included), ``trial_blown_up`` (bool) and
    ``trial_held_reward`` (what the held steps paid; 0 for a completed trial). ``reset`` returns
    ``BRHL/Track-v0``'s reset info, ``trial_index`` 1 and ``task``
    (:meth:`ExperimentTask.summary <brhl_gym.experiment_distribution.ExperimentTask.summary>`).

    ## Arguments

    | argument | default | meaning |
    |----------|---------|---------|
    | ``trials`` | 30 | K, trials per experiment |
    | ``distribution`` | ``TRAINING_DISTRIBUTION`` | where experiments are drawn from |
    | ``leads`` | ``(0, 3)`` | the previous trial's leads j (control steps), as ``PreviousTrial``'s |
    | ``period`` | 0.8 | trial length T (s), as ``BRHL/Track-v0`` |
    | ``control_dt`` | 0.005 | control period (s) |
    | ``reference`` | ``"master"`` | the bionic reference's mode, as ``BRHL/Track-v0`` |
    | ``tracking_weight`` | 10.0 | weight of the squared tracking error (1/rad^2) |
    | ``effort_weight`` | 0.01 | weight of the squared normalized action |
    | ``effort_penalty`` | ``"action"`` | ``"action"`` (the action's size) or ``"change"`` (its change per step) |
    | ``params`` | ``BRHLParams()`` | the nominal robot; every gait variant must stay 1 deg inside its joint limits |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` (``BRHL/Track-v0``'s headless image), or None |

    ## Copies

    ``pickle`` and ``copy.deepcopy`` give an independent environment that continues the experiment from
    where the original is, bit for bit (``BRHL/Track-v0``'s copies, and this one's generator and memory).

    ## Version History

    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        *,
        trials: int = DEFAULT_TRIALS,
        distribution: ExperimentDistribution = TRAINING_DISTRIBUTION,
        leads: Sequence[int] = (0, 3),
        period: float = DEFAULT_PERIOD,
        control_dt: float = DEFAULT_CONTROL_DT,
        reference: str = "master",
        tracking_weight: float = 10.0,
        effort_weight: float = 0.01,
        effort_penalty: str = "action",
        params: BRHLParams | None = None,
        render_mode: str | None = None,
    ) -> None:
        expect(isinstance(trials, int) and not isinstance(trials, bool) and trials >= 1, "trials", trials,
               "a positive integer (trials per experiment, K)")
        expect(isinstance(distribution, ExperimentDistribution), "distribution", distribution,
               "a brhl_gym.experiment_distribution.ExperimentDistribution")
        expect(render_mode is None or render_mode in self.metadata["render_modes"], "render_mode", render_mode,
               f"None or one of {self.metadata['render_modes']} (a GUI would reopen with every experiment)")
        expect(isinstance(leads, tuple | list), "leads", leads, "a tuple of integer leads >= 0 (control steps)")
        params = params if params is not None else BRHLParams()
        expect(isinstance(params, BRHLParams), "params", params, "a BRHLParams or None")
        self.trials, self.distribution, self.params, self.render_mode = trials, distribution, params, render_mode
        self._track_kwargs = {"period": period, "control_dt": control_dt, "reference": reference,
                              "tracking_weight": tracking_weight, "effort_weight": effort_weight,
                              "effort_penalty": effort_penalty, "params": params, "render_mode": render_mode}
        # a first track environment on the bundled gait checks the arguments and gives the spaces
        self.track: BRHLTrackEnv = BRHLTrackEnv(**self._track_kwargs)
        """The current experiment's ``BRHL/Track-v0`` environment (unwrapped)."""
        self.period, self.n_steps = self.track.period, self.track.n_steps
        try:  # a refused argument leaves no PyBullet client behind
            distribution.check(params, self.period)
            self.memory = TrialMemory(self.n_steps, tuple(leads))
        except ArgumentError:
            self.track.close()
            raise
        """The previous trial's error and action, as :class:`~brhl_gym.wrappers.PreviousTrial` keeps them."""
        self._memory_space = memory_observation_space(self.track.observation_space, self.memory.leads)
        low = np.append(self._memory_space.low, np.float32(0.0))
        high = np.append(self._memory_space.high, np.float32(1.0))
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = self.track.action_space
        self._grid = np.arange(round(RMS_GRID / control_dt) - 1, self.n_steps, round(RMS_GRID / control_dt))
        worst_effort = 4.0 if effort_penalty == "change" else 1.0  # (a - a_prev)^2 <= 4 on [-1, 1]
        self._worst_reward = -(tracking_weight * 3 * ERROR_BOUND**2 + effort_weight * 3 * worst_effort)
        self._bases: dict[tuple[str, float], GaitReference] = {}
        self.task: ExperimentTask | None = None
        """The experiment under way (None before the first reset)."""
        self.trial_index = 0
        """k, the trial under way (from 1); 0 before the first reset."""
        self._done = True
        self._trial_return = 0.0

    # -- Gymnasium API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start a new experiment: draw it (or take ``options["task"]``), build its environment, run trial 1."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ArgumentError(f"options has unknown keys {unknown}; allowed keys are {list(RESET_OPTIONS)}")
        if "task" in options:
            task = options["task"]
            expect(isinstance(task, ExperimentTask), "options['task']", task,
                   "a brhl_gym.experiment_distribution.ExperimentTask")
            task.gait.check_limits(self.params, self.period)
        else:
            task = self.distribution.draw(self.np_random)
        self.track.close()
        self.track = BRHLTrackEnv(gait=self._reference(task), disturbances=task.plant.disturbances,
                                  **self._track_kwargs)
        self.task = task
        obs, info = self.track.reset(seed=task.seed)
        self.memory.forget()
        self.memory.record_error(bionic_error(obs))
        self.trial_index, self._done, self._trial_return = 1, False, 0.0
        return self._observe(obs), {**info, "trial_index": 1, "task": task.summary()}

    def step(self, action):
        """One control step of the current trial; the step that ends a trial starts the next one."""
        if self._done:
            raise TrialOverError(f"the experiment's {self.trials} trials are done (or it never started); "
                                 "call reset()")
        obs, reward, ended_early, trial_over, info = self.track.step(action)  # checks the action first
        self.memory.record_action(action)
        if not math.isfinite(reward):
            reward = self._worst_reward
        k = info["trial_index"] = self.trial_index
        if not (ended_early or trial_over):
            self.memory.record_error(bionic_error(obs))
            self._trial_return += reward
            return self._observe(obs), reward, False, False, info
        if ended_early and not np.isfinite(obs).all():
            obs = np.where(np.isfinite(obs), obs, self.track.observation_space.high)
        self.memory.record_error(bionic_error(obs))
        trial = info["trial"]
        held = (self.n_steps - trial["steps"]) * reward if ended_early else 0.0
        reward += held
        self._trial_return += reward
        info.update(trial_rms_deg=self._held_rms_deg(trial), trial_return=self._trial_return,
                    trial_blown_up=bool(ended_early), trial_held_reward=held)
        if k == self.trials:  # the last observation still shows trial K - 1 as the previous one
            self._done = True
            return self._observe(obs), reward, True, False, info
        self.memory.finish()
        obs, _ = self.track.reset()
        self.memory.record_error(bionic_error(obs))
        self.trial_index, self._trial_return = k + 1, 0.0
        return self._observe(obs), reward, False, False, info

    def render(self):
        """The current trial as ``BRHL/Track-v0`` renders it (``"rgb_array"``: an (H, W, 3) uint8 image), or None."""
        return self.track.render()

    def close(self):
        """Close the current track environment."""
        if getattr(self, "track", None) is not None:
            self.track.close()

    def __getstate__(self) -> dict:
        """The whole environment for ``pickle`` and ``copy.deepcopy`` (the generator made first, as Track-v0's)."""
        self.np_random  # noqa: B018  (materializes the lazily seeded generator before it is copied)
        return self.__dict__.copy()

    # -- hooks ----------------------------------------------------------------------------------------
    def _observe(self, obs: np.ndarray) -> np.ndarray:
        """The track observation, the previous trial's parts, and k / K."""
        return np.append(self.memory.observe(obs, self._memory_space), np.float32(self.trial_index / self.trials))

    def _reference(self, task: ExperimentTask) -> GaitReference:
        """The task's gait at this period, its base read once per gait file."""
        key = (str(task.gait.gait), self.period)
        if key not in self._bases:
            self._bases[key] = task.gait.base(self.period)
        return task.reference(self.period, base=self._bases[key])

    def _held_rms_deg(self, trial: dict) -> float:
        """E_RMS (deg) of the bionic knee over the whole trial, a blown-up trial's last error held."""
        error = trial["error"]
        if len(error) >= self.n_steps:
            return trial["rms_deg"]
        error = np.concatenate([error, np.repeat(error[-1:], self.n_steps - len(error), axis=0)])
        return float(rms_deg(error[self._grid, 1]))


def make_experiment_vec(num_envs: int = 8, *, vectorization_mode: str = "sync",
                        env_kwargs: Mapping[str, Any] | None = None) -> gym.vector.VectorEnv:
    """``num_envs`` experiments side by side: ``gym.make_vec("BRHL/Experiment-v0", ...)``.

    ``reset(seed=s)`` seeds experiment i with s + i (Gymnasium's convention), so the experiments differ;
    each env starts its next experiment by itself after its K-th trial (Gymnasium's next-step autoreset).

    Args:
        num_envs: how many experiments run at once, at least 1.
        vectorization_mode: ``"sync"`` (one process, ``SyncVectorEnv``) or ``"async"`` (a process per
            experiment, ``AsyncVectorEnv``).
        env_kwargs: :class:`BRHLExperimentEnv`'s arguments, the same for every experiment.
    """
    expect(isinstance(num_envs, int) and not isinstance(num_envs, bool) and num_envs >= 1, "num_envs", num_envs,
           "a positive integer")
    expect(vectorization_mode in VECTORIZATION_MODES, "vectorization_mode", vectorization_mode,
           f"one of {VECTORIZATION_MODES}")
    expect(env_kwargs is None or isinstance(env_kwargs, Mapping), "env_kwargs", env_kwargs,
           "a mapping of BRHLExperimentEnv's arguments, or None")
    return gym.make_vec(EXPERIMENT_ID, num_envs=num_envs, vectorization_mode=vectorization_mode,
                        **dict(env_kwargs or {}))


__all__ = ["DEFAULT_TRIALS", "EXPERIMENT_ID", "BRHLExperimentEnv", "make_experiment_vec"]
