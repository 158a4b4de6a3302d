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
