"""The controller contract and the one evaluator that runs any controller for K iterations.

A controller has stable-baselines3's ``predict(obs, state=None, episode_start=None, deterministic=True)
-> (action, state)``; learning controllers add ``begin_trial()``, called before each trial, and
``end_trial(trial)``, called with the environment's ``info["trial"]`` after it; a controller with
randomness of its own adds ``seed_noise(seed)``, which the evaluator calls with the experiment's seed. An SB3
model is a controller as it is.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from brhl_gym.envs.track import RMS_GRID
from brhl_gym.errors import expect
from brhl_gym.robot.params import JOINTS
from brhl_gym.trial import rms_deg


@runtime_checkable
class Controller(Protocol):
    """What the evaluator needs of a controller (SB3 policies and models have it)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for ``observation`` and the controller's recurrent state (None if it has none)."""
        ...


class TrialController:
    """Base of the controllers of this package: a step counter reset by :meth:`begin_trial`.

    Subclasses implement :meth:`act`; :meth:`predict` adapts it to the contract.
    """

    _floats = False
    """Whether :meth:`act_floats` stands for :meth:`act`: the class that defines it is the one whose ``act`` acts
    (or below it), so that a subclass that overrides only ``act`` is not bypassed."""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)

        def owner(name: str) -> type:
            return next(c for c in cls.__mro__ if name in c.__dict__)

        cls._floats = owner("act_floats") is not TrialController and issubclass(owner("act_floats"), owner("act"))

    def begin_trial(self) -> None:
        """Called before each trial (episode)."""
        self.step = 0

    def end_trial(self, trial: dict) -> None:
        """Called with ``info["trial"]`` after each trial; learning controllers update here."""

    def act(self, observation: np.ndarray, step: int) -> np.ndarray:
        """The normalized action at control step ``step`` of the trial."""
        raise NotImplementedError

    def act_floats(self, observation: list[float], step: int) -> list[float] | None:
        """:meth:`act` on the observation as floats, returning floats, where a subclass has that per-step form.

        None (the default, or a subclass's answer for a case it leaves to :meth:`act`): :meth:`predict` calls
        :meth:`act`. Both forms must give the same float64 values.
        """
        return None

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3-style prediction: the action for this step of the trial, and no recurrent state."""
        if not hasattr(self, "step"):
            self.begin_trial()
        step = self.step
        values = (self.act_floats(observation.tolist(), step)
                  if self._floats and type(observation) is np.ndarray and observation.ndim == 1 else None)
        action = (np.array(values, dtype=np.float32) if values is not None
                  else self.act(np.asarray(observation, dtype=np.float64), step).astype(np.float32))
        self.step = step + 1
        return action, None


class Sampled:
    """``controller`` with sampled actions: its ``predict`` asked with ``deterministic=False`` whatever the caller asks.

    So that a stochastic policy runs on the board (whose evaluator asks for deterministic actions) as it acted
    in training; its hooks (``seed_noise``, ``forget``, ``begin_trial``, ``end_trial``) pass through.
    """

    def __init__(self, controller: Controller) -> None:
        expect(isinstance(controller, Controller), "controller", type(controller).__name__,
               "a controller with predict(observation, state, episode_start, deterministic)")
        self.controller = controller
        for hook in ("seed_noise", "forget", "begin_trial", "end_trial"):
            if hasattr(controller, hook):
                setattr(self, hook, getattr(controller, hook))

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The controller's sampled action (``deterministic`` is ignored)."""
        return self.controller.predict(observation, state=state, episode_start=episode_start, deterministic=False)


@dataclass
class IterationRecord:
    """One iteration (trial) of an evaluation.

    Attributes:
        iteration: k, from 1.
        rms_deg: E_RMS, the bionic knee's RMS error on the 0.02 s grid (deg); for a trial that ended early
            (blew up), over the whole trial with its last error held (:func:`held_error`).
        rms_joints_deg: the same for bionic hip, knee, ankle (deg).
        rms_all_deg: RMS over the three bionic joints together (deg).
        peak_err_deg: the largest absolute error of the bionic knee on the 0.02 s grid (deg).
        effort_rms_nm: RMS of the bionic leg's applied torques over the trial (N m).
        wall_s: wall time of the trial, controller included (s).
        status: ``"ok"`` or why the trial ended early.
        trial: the environment's trial record (arrays kept for plotting).
    """

    iteration: int
    rms_deg: float
    rms_joints_deg: tuple[float, float, float]
    rms_all_deg: float
    peak_err_deg: float
    effort_rms_nm: float
    wall_s: float
    status: str
    trial: dict = field(repr=False)


def held_error(trial: dict, n_steps: int) -> np.ndarray:
    """The bionic error (rad) of a trial over all ``n_steps`` rows, the last one held after an early end.

    A trial that blew up scores as if its error had stayed where it was when it ended, for the rest of
    the trial: never better than its partial record suggests, and comparable with completed trials.
    """
    error = trial["error"]
    if len(error) >= n_steps:
        return error
    return np.concatenate([error, np.repeat(error[-1:], n_steps - len(error), axis=0)])


def record_of(iteration: int, trial: dict, wall_s: float, n_steps: int | None = None,
              grid_every: int | None = None) -> IterationRecord:
    """The metrics of one trial record.

    With ``n_steps`` and ``grid_every`` (the trial's length and the control steps per 0.02 s), a trial
    that ended early is scored over the whole trial with its last error held (:func:`held_error`);
    without them, over the rows it recorded.
    """
    if n_steps is not None and grid_every is not None and trial["steps"] < n_steps:
        error = held_error(trial, n_steps)
        grid = np.arange(grid_every - 1, n_steps, grid_every)
        rms_knee = float(rms_deg(error[grid, 1]))  # the knee alone, summed as E_RMS always was
        joints = dict(zip(JOINTS, rms_deg(error[grid]).tolist(), strict=True))
    else:
        error, grid = trial["error"], trial["grid"]
        rms_knee, joints = float(trial["rms_deg"]), trial["rms_deg_joints"]
    err = np.degrees(error[grid])
    torque = trial["torque"][:, 3:]
    return IterationRecord(
        iteration=iteration,
        rms_deg=rms_knee,
        rms_joints_deg=(joints["hip"], joints["knee"], joints["ankle"]),
        rms_all_deg=float(np.sqrt(np.mean(err**2))) if err.size else float("nan"),
        peak_err_deg=float(np.max(np.abs(err[:, 1]))) if err.size else float("nan"),
        effort_rms_nm=float(np.sqrt(np.mean(torque**2))),
        wall_s=wall_s,
        status="ok" if trial["completed"] else f"terminated: {trial['termination_reason']}",
        trial=trial,
    )


def evaluate(controller: Controller, env: gym.Env, iterations: int, seed: int | None = None, *,
             carry_state: bool = False, deterministic: bool = True) -> list[IterationRecord]:
    """Run ``controller`` for ``iterations`` trials of one experiment and return one record per trial.

    ``reset(seed=seed)`` starts the experiment; each further trial follows a plain ``reset()``, so the
    environment counts the iterations. A new experiment starts without memory: a controller's
    ``forget()``, where it has one, is called first. ``begin_trial`` / ``end_trial`` are called where the
    controller has them. A trial that terminates early is recorded with its status, scored with its last
    error held to the trial's end, and the evaluation goes on.

    Args:
        controller: what acts (:class:`Controller`).
        env: a ``BRHL`` environment (wrapped or not).
        iterations: trials K, at least 1.
        seed: the experiment's seed (None: a new experiment from the environment's generator).
        carry_state: a recurrent controller's state (``predict``'s second value) lives on from one trial
            to the next of the experiment, ``episode_start`` true only at its first step; by default each
            trial starts afresh, as SB3's evaluation does per episode.
        deterministic: passed to ``predict``; False evaluates a stochastic policy as it was trained.

    A controller's ``seed_noise(seed)``, where it has one, is called first with ``seed``: its sampled actions
    are then the same in every evaluation of the same experiment.
    """
    expect(isinstance(iterations, int) and iterations >= 1, "iterations", iterations, "a positive integer")
    expect(isinstance(carry_state, bool), "carry_state", carry_state, "True or False")
    expect(isinstance(deterministic, bool), "deterministic", deterministic, "True or False")
    begin = getattr(controller, "begin_trial", None)
    end = getattr(controller, "end_trial", None)
    forget = getattr(controller, "forget", None)
    seed_noise = getattr(controller, "seed_noise", None)
    if seed_noise is not None:
        seed_noise(seed)
    if forget is not None:
        forget()
    records = []
    raw = env.unwrapped
    n_steps = getattr(raw, "n_steps", None)
    grid_every = round(RMS_GRID / raw.control_dt) if hasattr(raw, "control_dt") else None
    obs, _ = env.reset(seed=seed, options={"new_experiment": True})
    for k in range(1, iterations + 1):
        if k > 1:
            obs, _ = env.reset()
        if begin is not None:
            begin()
        start = time.perf_counter()
        if k == 1 or not carry_state:
            state, episode_start = None, np.ones(1, dtype=bool)
        going_on = np.zeros(1, dtype=bool)
        while True:
            action, state = controller.predict(obs, state=state, episode_start=episode_start,
                                               deterministic=deterministic)
            episode_start = going_on
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        trial = info.get("trial")
        if trial is None:
            raise RuntimeError("the episode ended without info['trial']: is the TimeLimit shorter than the trial?")
        if end is not None:
            end(trial)
        records.append(record_of(k, trial, time.perf_counter() - start, n_steps, grid_every))
    return records
