"""The four-bar knee's end stops, on the knee's relative angle, as speculative joint-velocity bounds.

The bionic knee's flexion range, [-5, 100] deg (:func:`brhl_gym.robot.params.bionic_leg`), is a limit
on the shank's angle relative to the thigh. In the simulated tree (thigh -(A) anterior bar -(C) shank,
thigh -(B) posterior bar, closed at D) that angle is the sum of the joint angles at A and C, so a stop
on the anterior bar alone leaves the shank free to turn about C, held only by the loop's
point-to-point constraint, which gives way under an impact. Here the stop holds both joints of the
shank's tree path at the values the closed-form kinematics give at the stop
(:func:`brhl_gym.robot.fourbar.joint_angles`), so the shank stops where the linkage does.

A joint limit of PyBullet acts only once the joint has passed it, by up to one physics step of its
rate: near extension the anterior bar turns up to 4.5 times as fast as the knee, 60 rad/s under full
drive, so that is 3.6 deg of the bar. The stop is therefore speculative: whenever the anterior bar
would pass its stop value within the next physics step at its present rate, both joints get the rate
that brings them exactly to their stop values in that step (:meth:`KneeStop.targets`), which the
simulator imposes as velocity motors solved with the other constraints (:mod:`brhl_gym.sim`). The
coupler joint C is not monotonic in the flexion (it turns back near 30 deg), so its stop value is the
one of the stop on the anterior bar's side of its range; near either stop C rises towards its stop value,
so each side's bound is an upper one, and it also acts alone where C would pass it.

Angles and rates here are PyBullet's joint coordinates (rad, rad/s): the URDF's joints turn about +y,
minus the linkage's counter-clockwise angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brhl_gym.errors import expect
from brhl_gym.robot import fourbar
from brhl_gym.robot.params import LegParams

ACCELERATION_BOUND = 20000.0
"""Largest knee acceleration (rad/s^2) assumed by :meth:`KneeStop.near` (about four times the largest
measured under uniformly random actions, 5.3e3 rad/s^2)."""
NEAR_MARGIN = math.radians(1.0)
"""Extra distance (rad) from a stop within which :meth:`KneeStop.near` says the stop may act."""


@dataclass(frozen=True)
class KneeStop:
    """Stop values of the four-bar's tree joints at the knee's two stops, in PyBullet joint coordinates.

    Attributes:
        flexion: the knee's stops (lower, upper) in rad, flexion positive.
        anterior: the anterior bar's joint A at the extension and the flexion stop (rad); A rises with flexion.
        coupler: the coupler joint C at the extension and the flexion stop (rad), each an upper bound on
            its side of A's range.
        anterior_mid: the value of A that separates the two sides (rad).
    """

    flexion: tuple[float, float]
    anterior: tuple[float, float]
    coupler: tuple[float, float]
    anterior_mid: float

    def __post_init__(self) -> None:
        """Validate: ordered stops, the side boundary between A's stop values."""
        expect(self.flexion[0] < self.flexion[1], "flexion", self.flexion, "(lower, upper) stops in rad")
        expect(self.anterior[0] < self.anterior_mid < self.anterior[1], "anterior_mid", self.anterior_mid,
               f"a joint angle in rad between the anterior stop values {self.anterior}")

    @classmethod
    def for_leg(cls, leg: LegParams) -> KneeStop:
        """The stops of a four-bar leg at its knee's joint limits (``leg.joint_limits[1]``)."""
        expect(leg.fourbar is not None, "leg", leg.name, "a leg whose knee is a four-bar")
        lo, hi = leg.joint_limits[1]
        ext, flex = fourbar.joint_angles(leg.fourbar, lo), fourbar.joint_angles(leg.fourbar, hi)
        anterior = (-ext.anterior, -flex.anterior)
        return cls(flexion=(lo, hi), anterior=anterior, coupler=(-ext.shank, -flex.shank),
                   anterior_mid=0.5 * (anterior[0] + anterior[1]))

    def near(self, knee: float, rate: float, horizon: float) -> bool:
        """Whether the knee, at ``knee`` rad turning at ``rate`` rad/s, may reach a stop within ``horizon`` s.

        A bound from :data:`ACCELERATION_BOUND` and :data:`NEAR_MARGIN`, cheap enough for every control
        step; a NaN state counts as near.
        """
        reach = 0.5 * ACCELERATION_BOUND * horizon * horizon + NEAR_MARGIN
        lo, hi = self.flexion
        return not (knee + max(rate, 0.0) * horizon + reach < hi and knee + min(rate, 0.0) * horizon - reach > lo)

    def targets(self, anterior: float, anterior_rate: float, coupler: float, coupler_rate: float,
                dt: float) -> tuple[float | None, float | None]:
        """Rates (rad/s) to impose on A and C over the next physics step of ``dt`` s; None leaves a joint free.

        If A, or the knee A + C, would pass its stop within the step, both joints get the rates that reach
        their stop values at its end; else C alone, if it would pass its bound. The knee's own check catches
        a loop opened by fast bars, where the knee passes its stop before A does.
        """
        (a_ext, a_flex), (c_ext, c_flex) = self.anterior, self.coupler
        a_next = anterior + anterior_rate * dt
        knee_next = a_next + coupler + coupler_rate * dt  # the knee is A + C, also while the loop is open
        c_stop = c_flex if anterior > self.anterior_mid else c_ext
        if a_next > a_flex or knee_next > self.flexion[1]:
            return (a_flex - anterior) / dt, (c_flex - coupler) / dt
        if a_next < a_ext or knee_next < self.flexion[0]:
            return (a_ext - anterior) / dt, (c_ext - coupler) / dt
        if coupler + coupler_rate * dt > c_stop:
            return None, (c_stop - coupler) / dt
        return None, None
