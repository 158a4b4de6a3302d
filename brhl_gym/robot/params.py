"""BRHL parameters: one frozen dataclass per leg, built from anthropometric tables.

The documented body is an adult of height 1.75 m and mass 75 kg. Segment masses, lengths, centres of
mass and radii of gyration of the artificial leg follow Dempster's table as given by Winter (2009),
*Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1 (thigh 0.100 M, 0.245 H, COM
0.433, gyration 0.323; shank 0.0465 M, 0.246 H, COM 0.433, gyration 0.302; foot 0.0145 M, length
0.152 H, COM 0.50, gyration 0.475, ankle height 0.039 H).

The bionic leg is a transfemoral prosthesis on the same thigh: its shank (pylon with the lower knee
body) and foot are lighter than the biological ones. Commercial prostheses weigh roughly 2.5-3.5 kg
below the socket (a recalled figure, not re-read from a source); the values chosen here (bars 2 x 0.10
kg, shank 1.60 kg, foot 0.70 kg: 2.50 kg) sit at the light end of that range. Every asymmetry between
the legs is a field of :class:`LegParams`; nothing is hidden in the URDF.

Units: SI (kg, m, kg m^2, N m, rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from brhl_gym.errors import expect
from brhl_gym.robot.fourbar import FourBarGeometry

JOINTS = ("hip", "knee", "ankle")
"""Joint names of each leg, in the order used by every array of three joint values."""

BODY_HEIGHT = 1.75
"""Height of the documented body (m)."""
BODY_MASS = 75.0
"""Mass of the documented body (kg)."""


@dataclass(frozen=True)
class Segment:
    """A rigid segment: mass, length, centre of mass and radius of gyration (Dempster's form).

    Attributes:
        mass: kg.
        length: proximal to distal joint (m); for a foot, heel to toe.
        com: centre of mass from the proximal end, as a fraction of ``length``.
        gyration: radius of gyration about the centre of mass, as a fraction of ``length``.
    """

    mass: float
    length: float
    com: float
    gyration: float

    def __post_init__(self) -> None:
        """Validate the segment."""
        expect(math.isfinite(self.mass) and self.mass > 0, "mass", self.mass, "a positive number of kg")
        expect(math.isfinite(self.length) and self.length > 0, "length", self.length, "a positive number of m")
        expect(0 <= self.com <= 1, "com", self.com, "a fraction of the length in [0, 1]")
        expect(0 < self.gyration <= 1, "gyration", self.gyration, "a fraction of the length in (0, 1]")

    @property
    def inertia(self) -> float:
        """Moment of inertia about the centre of mass, I = m (rho L)^2 (kg m^2)."""
        return self.mass * (self.gyration * self.length) ** 2

    def scaled(self, mass: float = 1.0, length: float = 1.0) -> Segment:
        """The segment with its mass and length multiplied by the given factors."""
        return replace(self, mass=self.mass * mass, length=self.length * length)


@dataclass(frozen=True)
class LegParams:
    """One leg: hip, knee and ankle in the sagittal plane.

    The thigh hangs from the hip along -z; the shank from the knee centre; the foot's sole is
    ``ankle_height`` below the ankle, its heel ``heel_offset`` behind it. With ``fourbar`` set, the knee
    is a four-bar polycentric linkage (pivots in the thigh frame at extension, origin at the knee
    centre) whose anterior and posterior bars weigh ``bar_mass`` each; otherwise it is a single-axis
    revolute joint at the knee centre.

    Attributes:
        name: ``"artificial"`` or ``"bionic"``.
        thigh, shank, foot: the segments.
        ankle_height: ankle above the sole (m).
        heel_offset: heel behind the ankle (m).
        torque_limits: largest drive torque of hip, knee (the paper's T2 for a four-bar) and ankle (N m).
        joint_limits: (lower, upper) of hip flexion, knee flexion and ankle dorsiflexion (rad).
        lateral_offset: the hip's distance from the crotch's midline, + to the left (m).
        fourbar: the knee linkage, or None for a revolute knee.
        bar_mass: mass of each four-bar bar (kg).
        damper_axis: the MR damper's mounts (thigh-side, shank-side) in the linkage's thigh frame at
            extension (m, x anterior, z proximal, origin at the knee centre). Its piston axis is the line
            through them; D_icr, the ICR's distance from that line, is the damper's lever about the knee
            (the paper's T2 = F_d D_icr, see :mod:`brhl_gym.knee_actuator`). The axis is taken as fixed in
            the thigh frame; the default, a vertical line 110 mm behind the knee centre, keeps D_icr
            between 31 mm (ICR at -5 deg) and 135 mm (at 9 deg) over the knee's range. Flexion brings the
            default mounts closer, 450 mm apart at 0 deg and 160 mm at 90 deg
            (:func:`brhl_gym.knee_actuator.piston_length`): the piston shortens as the knee flexes. Used
            only by the four-bar leg.
    """

    name: str
    thigh: Segment
    shank: Segment
    foot: Segment
    ankle_height: float
    heel_offset: float
    torque_limits: tuple[float, float, float]
    joint_limits: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    lateral_offset: float
    fourbar: FourBarGeometry | None = None
    bar_mass: float = 0.0
    damper_axis: tuple[tuple[float, float], tuple[float, float]] = ((-0.110, 0.25), (-0.110, -0.20))

    def __post_init__(self) -> None:
        """Validate the leg."""
        expect(len(self.torque_limits) == 3 and all(t > 0 for t in self.torque_limits), "torque_limits",
               self.torque_limits, "three positive torques in N m (hip, knee, ankle)")
        expect(len(self.joint_limits) == 3 and all(lo < hi for lo, hi in self.joint_limits), "joint_limits",
               self.joint_limits, "three (lower, upper) pairs in rad with lower < upper")
        expect(self.fourbar is None or self.bar_mass > 0, "bar_mass", self.bar_mass,
               "a positive mass in kg when the knee is a four-bar")

    @property
    def mass(self) -> float:
        """Total mass of the leg (kg)."""
        bars = 2 * self.bar_mass if self.fourbar is not None else 0.0
        return self.thigh.mass + self.shank.mass + self.foot.mass + bars

    @property
    def foot_com(self) -> tuple[float, float]:
        """The foot's centre of mass from the ankle (m): (anterior, vertical) at neutral."""
        return (self.foot.com * self.foot.length - self.heel_offset, -0.5 * self.ankle_height)

    def scaled(self, masses: tuple[float, float, float] = (1.0, 1.0, 1.0),
               lengths: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> LegParams:
        """The leg with thigh, shank and foot masses and lengths multiplied by the given factors.

        The four-bar's geometry is kept: a length factor stretches the segments, not the linkage.
        """
        return replace(
            self,
            thigh=self.thigh.scaled(masses[0], lengths[0]),
            shank=self.shank.scaled(masses[1], lengths[1]),
            foot=self.foot.scaled(masses[2], lengths[2]),
        )


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return (math.radians(lo), math.radians(hi))


def artificial_leg(height: float = BODY_HEIGHT, mass: float = BODY_MASS) -> LegParams:
    """The artificial (robot) leg: Dempster's segments (Winter 2009, Table 4.1), a revolute knee.

    Torque limits are the rig's actuators, sized at about 1.3-1.5 times the peak torque the nominal
    model needs along the Winter gait at T = 0.8 s (inverse dynamics: hip 183, knee 65, ankle 11 N m for
    this leg; hip 110, knee 35, ankle 7 N m for the bionic leg's lumped model).
    """
    return LegParams(
        name="artificial",
        thigh=Segment(mass=0.100 * mass, length=0.245 * height, com=0.433, gyration=0.323),
        shank=Segment(mass=0.0465 * mass, length=0.246 * height, com=0.433, gyration=0.302),
        foot=Segment(mass=0.0145 * mass, length=0.152 * height, com=0.50, gyration=0.475),
        ankle_height=0.039 * height,
        heel_offset=0.25 * 0.152 * height,
        torque_limits=(250.0, 100.0, 30.0),
        joint_limits=(_deg(-40, 60), _deg(-5, 110), _deg(-40, 30)),
        lateral_offset=+0.5 * 0.191 * height,
    )


def bionic_leg(height: float = BODY_HEIGHT, mass: float = BODY_MASS) -> LegParams:
    """The bionic (prosthetic) leg: the same thigh, a four-bar knee and a lighter shank and foot.

    Shank 1.60 kg with its centre of mass 0.30 of its length below the knee (the knee body is the
    heaviest part), gyration 0.35; foot 0.70 kg; bars 0.10 kg each. Chosen values, see the module
    docstring. Knee flexion is limited to [-5, 100] deg, inside the linkage's toggle-free range.
    Torque limits: see :func:`artificial_leg`; the four-bar's drive T2 needs up to 79 N m because the
    linkage turns the anterior bar only 0.4 times as fast as the knee at high flexion.
    """
    leg = artificial_leg(height, mass)
    return replace(
        leg,
        name="bionic",
        shank=Segment(mass=1.60, length=leg.shank.length, com=0.30, gyration=0.35),
        foot=Segment(mass=0.70, length=leg.foot.length, com=0.50, gyration=0.475),
        torque_limits=(150.0, 100.0, 30.0),
        joint_limits=(_deg(-40, 60), _deg(-5, 100), _deg(-40, 30)),
        lateral_offset=-leg.lateral_offset,
        fourbar=FourBarGeometry.default(),
        bar_mass=0.10,
    )


@dataclass(frozen=True)
class BRHLParams:
    """The whole robot on its rig: two legs and the crotch's height above the world origin (m)."""

    artificial: LegParams = field(default_factory=artificial_leg)
    bionic: LegParams = field(default_factory=bionic_leg)
    hip_height: float = 1.0
    crotch_mass: float = 0.142 * BODY_MASS

    @property
    def legs(self) -> tuple[LegParams, LegParams]:
        """(artificial, bionic)."""
        return (self.artificial, self.bionic)
