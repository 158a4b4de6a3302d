"""A knee that only ever brakes: finite-state damping, as semi-active prosthetic knees are controlled.

Semi-active knees (MR brakes, servo-valve hydraulics) do not track a knee angle; a finite-state machine sets
the knee's damping by gait phase, from the foot's load and the knee's own motion: high resistance to
flexion in early stance, release in pre-swing, swing-flexion damping adapted from stride to stride until
the knee reaches a target peak flexion, and damping in terminal extension (Herr and Wilkenfeld 2003,
"User-adaptive control of a magnetorheological prosthetic knee", Industrial Robot 30(1)).

:class:`DampingKnee` asks the bionic knee for the drive torque T2 = -b phi_dot, with phi_dot the knee's
flexion rate (rad/s) and b >= 0 the damping of the current state (N m s/rad): a torque against the motion,
which the MR damper (:mod:`brhl_gym.knee_actuator`) can give without power. The hip and ankle are left to
another controller (the leaderboard's ``damping_knee``: the tuned open-closed ILC). It needs
``BRHL/Walk-v0``'s foot stance flags. The states, from the bionic foot's stance flag and the knee's rate
(with a dead band of ``rate_band`` rad/s)::

    stance flexion   --phi_dot < -band-->  stance extension  --phi_dot > band-->  pre-swing
    any stance state --foot unloaded-->    swing flexion     --phi_dot < -band--> swing extension
    any swing state  --foot loaded-->      stance flexion

After each stride the swing-flexion damping is scaled by exp(gain (peak - target) / target), the peak the
knee's largest flexion in swing, the target the largest of the reference it was given: more damping where
the knee swung too far. ``python benchmarks/studies/walk/damping_knee.py`` chooses the schedule and
measures it against the tracking ILC on the damper knee.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from brhl_baselines.contract import Controller, TrialController
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.envs.walk import WALK_OBS_INDEX
from brhl_gym.errors import expect

STATES = ("stance_flexion", "stance_extension", "pre_swing", "swing_flexion", "swing_extension")
"""The controller's states, in the order of :attr:`DampingKnee.state`'s values."""
_STANCE_FLEXION, _STANCE_EXTENSION, _PRE_SWING, _SWING_FLEXION, _SWING_EXTENSION = range(len(STATES))
_KNEE = 1  # the bionic knee's place in the action and in the joint slices
_Q, _QD, _REF = (OBS_INDEX[k].start + _KNEE for k in ("bionic_q", "bionic_qd", "reference_q"))
_STANCE = WALK_OBS_INDEX["stance"].start + 1  # the bionic foot's flag


@dataclass(frozen=True)
class DampingSchedule:
    """The damping of each state (N m s/rad of drive torque per rad/s of knee flexion) and its adaptation.

    The defaults are the schedule that ``python benchmarks/studies/walk/damping_knee.py`` chose on walking
    tuning seeds (``damping_knee_tuned.json``, :func:`brhl_baselines.presets.damping_knee_schedule`).

    Attributes:
        stance_flexion: resistance to the knee's flexion after heel strike (loading response).
        stance_extension: damping while the loaded knee extends again (mid-stance).
        pre_swing: damping while the loaded knee starts to flex (the release before toe-off).
        swing_flexion: the first stride's swing-flexion damping, adapted after every stride.
        swing_extension: damping while the knee extends in swing, above ``terminal_angle_deg``.
        terminal_extension: the same below it (terminal swing, before heel strike).
        terminal_angle_deg: where terminal extension starts (deg of flexion).
        gain: the adaptation's gain (1 per unit relative peak error); 0 keeps ``swing_flexion``.
        swing_flexion_range: the bounds of the adapted swing-flexion damping.
        rate_band: the knee rate's dead band between flexion and extension states (rad/s).
    """

    stance_flexion: float = 80.0
    stance_extension: float = 10.0
    pre_swing: float = 45.0
    swing_flexion: float = 8.0
    swing_extension: float = 0.0
    terminal_extension: float = 0.0
    terminal_angle_deg: float = 20.0
    gain: float = 1.0
    swing_flexion_range: tuple[float, float] = (0.05, 200.0)
    rate_band: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "swing_flexion_range":
                lo, hi = value
                expect(0.0 <= lo <= hi and math.isfinite(hi), f.name, value, "(low, high) with 0 <= low <= high")
            elif f.name != "terminal_angle_deg":
                expect(math.isfinite(value) and value >= 0.0, f.name, value, "a finite number >= 0")


class DampingKnee(TrialController):
    """The bionic knee by finite-state damping (see the module docstring), the other joints by ``base``.

    Args:
        base: the controller of the other joints (its knee action is replaced).
        knee_limit: the knee's drive torque limit (N m), which normalizes the action.
        schedule: the damping of each state.
    """

    def __init__(self, base: Controller, knee_limit: float, schedule: DampingSchedule | None = None) -> None:
        expect(knee_limit > 0, "knee_limit", knee_limit, "a positive torque in N m")
        self.base, self.knee_limit = base, float(knee_limit)
        self.schedule = schedule if schedule is not None else DampingSchedule()
        self._terminal_angle = math.radians(self.schedule.terminal_angle_deg)
        self.swing_damping = self.schedule.swing_flexion
        """The swing-flexion damping of the next stride (N m s/rad), adapted after every stride."""
        self.strides: list[tuple[float, float, float]] = []
        """Per stride: the knee's peak swing flexion and its target (deg), and the swing damping it used."""

    @classmethod
    def for_env(cls, env, base: Controller, schedule: DampingSchedule | None = None) -> DampingKnee:
        """The controller sized for a ``BRHL/Walk-v0`` environment (the only one with stance flags)."""
        n_obs = env.observation_space.shape[0]
        expect(n_obs > _STANCE, "env", env.spec.id if env.spec else env,
               "BRHL/Walk-v0 (DampingKnee reads the bionic foot's stance flag)")
        return cls(base, env.unwrapped.params.bionic.torque_limits[_KNEE], schedule)

    def seed_noise(self, seed: int) -> None:
        """Pass the experiment's seed to ``base`` where it has randomness of its own."""
        if hasattr(self.base, "seed_noise"):
            self.base.seed_noise(seed)

    def begin_trial(self) -> None:
        """A new stride: the state is set from the first observation."""
        super().begin_trial()
        if hasattr(self.base, "begin_trial"):
            self.base.begin_trial()
        self.state: int | None = None
        self._peak = self._target = -math.inf

    def act(self, observation: np.ndarray, step: int) -> np.ndarray:
        """The base controller's action with the knee's damping torque, normalized and clipped."""
        action = np.array(self.base.predict(observation)[0], dtype=np.float64)
        q, rate, reference = (float(observation[i]) for i in (_Q, _QD, _REF))
        self.state = self._next_state(self.state, observation[_STANCE] > 0.5, rate)
        self._target = max(self._target, reference)
        if self.state >= _SWING_FLEXION:
            self._peak = max(self._peak, q)
        action[_KNEE] = min(max(-self.damping(self.state, q) * rate / self.knee_limit, -1.0), 1.0)
        return action

    def _next_state(self, state: int | None, loaded: bool, rate: float) -> int:
        band = self.schedule.rate_band
        if state is None:  # a stride starts at a leg's heel strike: the other leg is in pre-swing
            return _PRE_SWING if loaded else _SWING_FLEXION
        if loaded and state >= _SWING_FLEXION:
            return _STANCE_FLEXION
        if not loaded and state <= _PRE_SWING:
            return _SWING_FLEXION
        if state in (_STANCE_FLEXION, _SWING_FLEXION) and rate < -band:
            return state + 1  # stance or swing extension
        if state == _STANCE_EXTENSION and rate > band:
            return _PRE_SWING
        return state

    def damping(self, state: int, q: float) -> float:
        """The damping b (N m s/rad) in ``state`` (an index of :data:`STATES`) at knee flexion ``q`` (rad)."""
        s = self.schedule
        if state == _SWING_EXTENSION:
            return s.terminal_extension if q < self._terminal_angle else s.swing_extension
        return (s.stance_flexion, s.stance_extension, s.pre_swing, self.swing_damping)[state]

    def end_trial(self, trial: dict) -> None:
        """Adapt the swing-flexion damping toward the target peak flexion; let ``base`` learn."""
        if hasattr(self.base, "end_trial"):
            self.base.end_trial(trial)
        if not (math.isfinite(self._peak) and self._target > 0):
            return  # no swing in this stride: nothing to adapt to
        self.strides.append((math.degrees(self._peak), math.degrees(self._target), self.swing_damping))
        s = self.schedule
        scaled = self.swing_damping * math.exp(s.gain * (self._peak - self._target) / self._target)
        self.swing_damping = min(max(scaled, s.swing_flexion_range[0]), s.swing_flexion_range[1])
