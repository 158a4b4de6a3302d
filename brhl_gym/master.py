"""The built-in master controller of the artificial leg: computed torque from the nominal model plus PD.

    tau = M(q) (qdd* + Kd (qd* - qd) + Kp (q* - q)) + h(q, qd),   clipped to the leg's torque limits,

with M and h from :mod:`brhl_gym.robot.dynamics` (the nominal, not the simulated, parameters), so a
parameter mismatch shows up as a master tracking error. Kp = w^2 and Kd = 2 zeta w for a natural
frequency w and damping ratio zeta of the error dynamics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from brhl_gym.errors import expect
from brhl_gym.robot.dynamics import PlanarChain, inverse_dynamics_list
from brhl_gym.robot.params import LegParams


@dataclass(frozen=True)
class MasterGains:
    """Error dynamics of the master loop.

    Attributes:
        natural_frequency_hz: w / (2 pi) of the closed-loop error dynamics (Hz).
        damping_ratio: zeta (1 is critical damping).
    """

    natural_frequency_hz: float = 8.0
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        """Validate the gains."""
        expect(math.isfinite(self.natural_frequency_hz) and self.natural_frequency_hz > 0, "natural_frequency_hz",
               self.natural_frequency_hz, "a positive frequency in Hz")
        expect(math.isfinite(self.damping_ratio) and self.damping_ratio > 0, "damping_ratio", self.damping_ratio,
               "a positive damping ratio")

    @property
    def kp(self) -> float:
        """Position gain (1/s^2)."""
        return (2.0 * math.pi * self.natural_frequency_hz) ** 2

    @property
    def kd(self) -> float:
        """Velocity gain (1/s)."""
        return 2.0 * self.damping_ratio * 2.0 * math.pi * self.natural_frequency_hz


class MasterController:
    """Computed-torque tracking of the planned gait by one leg (nominal model).

    Args:
        leg: the nominal parameters of the leg it drives.
        gains: the error dynamics.
    """

    def __init__(self, leg: LegParams, gains: MasterGains | None = None) -> None:
        self.gains = gains or MasterGains()
        self.chain = PlanarChain.from_leg(leg)
        self.limits = tuple(float(t) for t in leg.torque_limits)
        self._kp, self._kd = self.gains.kp, self.gains.kd

    def torque(self, q: Sequence[float], qd: Sequence[float], q_ref: Sequence[float], qd_ref: Sequence[float],
               qdd_ref: Sequence[float]) -> list[float]:
        """Joint torques (3,) N m for the measured state (``q``, ``qd``) and the reference at this instant.

        Sequences of floats in, a list out: this runs every control step, where lists beat small arrays.
        """
        kp, kd = self._kp, self._kd
        v = [qdd_ref[0] + kd * (qd_ref[0] - qd[0]) + kp * (q_ref[0] - q[0]),
             qdd_ref[1] + kd * (qd_ref[1] - qd[1]) + kp * (q_ref[1] - q[1]),
             qdd_ref[2] + kd * (qd_ref[2] - qd[2]) + kp * (q_ref[2] - q[2])]
        t0, t1, t2 = inverse_dynamics_list(self.chain, q, qd, v)
        l0, l1, l2 = self.limits
        return [min(max(t0, -l0), l0), min(max(t1, -l1), l1), min(max(t2, -l2), l2)]


@dataclass(frozen=True)
class MasterLearning:
    """The walking master: PD feedback around a feed-forward torque that it learns from stride to stride.

    On the ground the fixed-base model of :class:`MasterController` misses the stance load, which the
    leg cannot know in advance. The walking master starts from that model's torque along theta* and
    corrects it after every stride by a P-type ILC with a lead and a zero-phase Q-filter, both periodic
    over the stride (the paper's repetitive walking):

        ff_{k+1}[n] = Q(ff_k[n] + L (Kp e_k[n + m] + Kd de_k[n + m])),   e = theta* - theta measured.

    Attributes:
        kp: PD position gains, hip, knee, ankle (N m/rad).
        kd: PD velocity gains (N m s/rad).
        learning_gain: L (1); 0 keeps the model's feed-forward.
        lead: m, control steps.
        q_filter_hz: the Q-filter's cut-off (Hz, Butterworth of order 2 run forwards and backwards); 15 Hz
            with the fitted gait of Walk-v0 gave a smaller master and bionic-knee error than the earlier
            5 Hz in ``python benchmarks/studies/walk/walk.py``.
        stance_gain_scale: factors on the PD gains (hip, knee, ankle) while the leg's foot carries more
            than ``stance_load``: a stiff PD loop on a loaded leg fights the ground contact.
        stance_load: N, the mean vertical ground reaction over the last control step above which the
            foot counts as loaded.
    """

    kp: tuple[float, float, float] = (600.0, 400.0, 200.0)
    kd: tuple[float, float, float] = (30.0, 20.0, 8.0)
    learning_gain: float = 0.2
    lead: int = 3
    q_filter_hz: float = 15.0
    stance_gain_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    stance_load: float = 20.0

    def __post_init__(self) -> None:
        """Validate the gains."""
        for name in ("kp", "kd"):
            value = getattr(self, name)
            expect(len(value) == 3 and all(math.isfinite(v) and v >= 0 for v in value), name, value,
                   "three gains >= 0 (hip, knee, ankle)")
        expect(math.isfinite(self.learning_gain) and self.learning_gain >= 0, "learning_gain", self.learning_gain,
               "a gain >= 0")
        expect(isinstance(self.lead, int) and self.lead >= 0, "lead", self.lead, "a number of steps >= 0")
        expect(math.isfinite(self.q_filter_hz) and self.q_filter_hz > 0, "q_filter_hz", self.q_filter_hz,
               "a positive frequency in Hz")
        expect(len(self.stance_gain_scale) == 3 and all(math.isfinite(v) and v >= 0 for v in self.stance_gain_scale),
               "stance_gain_scale", self.stance_gain_scale, "three factors >= 0 (hip, knee, ankle)")
        expect(math.isfinite(self.stance_load) and self.stance_load >= 0, "stance_load", self.stance_load,
               "a force >= 0 in N")


class LearningMaster:
    """The artificial leg's controller on the walking rig (:class:`MasterLearning`).

    Args:
        leg: the nominal artificial leg.
        planned: the planned gait's angles, velocities, accelerations at the trial's steps, (n + 1, 3) each.
        control_dt: the control period (s).
        settings: gains and learning.
    """

    def __init__(self, leg: LegParams, planned, control_dt: float, settings: MasterLearning | None = None) -> None:
        self.settings = s = settings or MasterLearning()
        self.limits = tuple(float(t) for t in leg.torque_limits)
        self.control_dt = control_dt
        chain = PlanarChain.from_leg(leg)
        q, qd, qdd = (np.asarray(x, dtype=float) for x in planned)
        self.model_feedforward = np.array([inverse_dynamics_list(chain, q[n], qd[n], qdd[n])
                                           for n in range(len(q) - 1)])
        """The fixed-base model's torque along theta* (steps, 3) N m: where learning starts."""
        self._set_feedforward(self.model_feedforward.copy())
        nyquist = 0.5 / control_dt
        self._filter = butter(2, min(s.q_filter_hz / nyquist, 0.99))
        self._kp, self._kd = list(s.kp), list(s.kd)
        self._stance_kp = [k * f for k, f in zip(s.kp, s.stance_gain_scale, strict=True)]
        self._stance_kd = [k * f for k, f in zip(s.kd, s.stance_gain_scale, strict=True)]
        self.n = 0
        self.loaded = False
        """Whether the leg's foot carries more than ``stance_load`` (set by the environment every step)."""

    def forget(self) -> None:
        """A new experiment: back to the model's feed-forward."""
        self._set_feedforward(self.model_feedforward.copy())

    def _set_feedforward(self, feedforward: np.ndarray) -> None:
        """The feed-forward (steps, 3) N m, and its rows as lists for the per-step :meth:`torque`."""
        self.feedforward = feedforward
        self._ff = feedforward.tolist()

    def begin_trial(self) -> None:
        """Start a stride."""
        self.n = 0

    def torque(self, q, qd, q_ref, qd_ref, qdd_ref) -> list[float]:
        """Joint torques (3,) N m at the current step of the stride (the signature of :class:`MasterController`)."""
        ff = self._ff[min(self.n, len(self._ff) - 1)]
        self.n += 1
        kp, kd = (self._stance_kp, self._stance_kd) if self.loaded else (self._kp, self._kd)
        out = []
        for j in range(3):
            t = ff[j] + kp[j] * (q_ref[j] - q[j]) + kd[j] * (qd_ref[j] - qd[j])
            lim = self.limits[j]
            out.append(min(max(t, -lim), lim))
        return out

    def end_trial(self, planned_q, planned_qd, q_measured, qd) -> None:
        """Learn from a stride: the planned and measured angles and rates after each step, (steps, 3) each."""
        s = self.settings
        if s.learning_gain == 0.0:
            return
        steps = len(q_measured)
        e = np.asarray(planned_q, dtype=float) - np.asarray(q_measured, dtype=float)
        de = np.asarray(planned_qd, dtype=float) - np.asarray(qd, dtype=float)
        # row r is the error after step r + 1; the torque of step n shows in it m steps later
        correction = np.zeros_like(self.feedforward)
        signal = np.asarray(s.kp) * e + np.asarray(s.kd) * de
        n = len(correction)
        rows = np.arange(n) + s.lead - 1
        ok = rows < steps
        correction[ok] = signal[np.clip(rows[ok], 0, steps - 1)]
        updated = self.feedforward + s.learning_gain * correction
        b, a = self._filter
        padded = np.concatenate([updated, updated, updated])  # the stride repeats: filter it as periodic
        self._set_feedforward(filtfilt(b, a, padded, axis=0)[n:2 * n])
