"""The bionic knee driven the way the paper built it: a semi-active MR damper, T2 = F_d D_icr.

The damper's piston runs between a thigh-side and a shank-side mount
(:attr:`brhl_gym.robot.params.LegParams.damper_axis`); its axis is taken as fixed in the thigh. Relative
to the thigh the shank turns about the four-bar's instant centre of rotation (ICR), clockwise in the
linkage's frame as the knee flexes. With the mounts behind the ICR, as the default ones are (on a
vertical line 110 mm behind the knee centre), flexion therefore shortens the piston: the mounts' distance
(:func:`piston_length`) falls from 450 mm at 0 deg to 368, 270 and 160 mm at 30, 60 and 90 deg. The
piston moves at xdot = -D_icr phi_dot, x positive in extension of the piston (the convention of
:mod:`brhl_gym.mr_damper`), D_icr the ICR's distance from the axis and phi_dot the knee flexion rate:
the piston extends as the knee extends. A damper force F against the piston's extension gives the knee
the torque T_knee = F D_icr (the paper's T2 = F_d D_icr), positive in flexion, and the power it delivers
is T_knee phi_dot = -F xdot <= 0.

In the simulation the knee is driven through the four-bar's anterior bar, PyBullet's joint
``b_knee_anterior``. It turns at omega = r phi_dot, r > 0 the drive joint's rate per unit knee flexion
rate (:class:`DriveRatio`; 1.48 at 16 deg), so the drive torque equivalent in power is
T2 = T_knee / r = F D_icr / r, positive T2 flexes the knee, and T2 omega = -F xdot.

Each control step, the controller's knee action asks for a drive torque T2*, that is a damper force
F* = T2* r / D_icr. The actuator realizes it by a clipped-optimal current. At every physics step the
local driver sets the current whose Bingham force at the piston's velocity is closest to F*, or zero
where F* would need power (:func:`brhl_gym.mr_damper.bingham_current_for`, after Dyke et al. 1996). The
coil lags that command, and the damper model (Bingham or Bouc-Wen, :mod:`brhl_gym.mr_damper`) gives the
force.

D_icr and r are taken at the start of each control step (5 ms; the knee turns by well under a degree),
r interpolated in a table of the linkage's kinematics at 0.1 deg steps (:class:`DriveRatio`).
The piston velocity and the force are updated at every physics step.

How PyBullet applies the damper's torque (``brake``, :data:`BRAKES`): it must never deliver power. An
explicitly applied torque at the damper's yield force could overshoot through zero velocity within one
physics step and then push the knee. The velocity motor of ``"motor"`` cannot: target 0, its torque
bounded by the damper's, solved implicitly with the constraints, so it applies the damper's torque against
the motion, or less if that is enough to stop the joint. But every physics step with the motor costs the
solver a row and, when it holds the knee, most of its iterations
(``python benchmarks/studies/physics/damper_brake.py``). ``"hybrid"`` (the default) uses the motor only where
it is needed: when one physics step of the damper's torque T could stop the drive joint, |T| kappa dt >= |omega|,
with kappa an upper bound on the drive joint's acceleration per unit drive torque, r^2
:data:`KNEE_INVERSE_INERTIA_BOUND`. Elsewhere the torque -T sgn(omega) is applied explicitly: it cannot
reverse the joint within the step, so it only ever brakes, as the motor would have.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from brhl_gym.errors import expect
from brhl_gym.mr_damper import MODELS, BinghamParams, MRDamper, bingham_current_for
from brhl_gym.robot import fourbar
from brhl_gym.robot.fourbar import FourBarGeometry

KNEE_ACTUATORS = ("ideal", "mr_damper")
"""Allowed values of the environment's ``knee_actuator`` argument."""
TABLE_RANGE = (np.radians(-20.0), np.radians(130.0))
"""Flexion range (rad) of the tabulated linkage ratio, beyond the knee's stops (-5 to 100 deg)."""
BRAKES = ("hybrid", "motor")
"""How PyBullet applies the damper's torque (see the module docstring)."""
KNEE_INVERSE_INERTIA_BOUND = 100.0
"""Bound (rad/s^2 per N m) on the knee's flexion acceleration per unit knee torque, the rest of the robot
free: about twice the largest measured on Track-v0 and Walk-v0, nominal and with the plant mismatch of the
leaderboard (``python benchmarks/studies/physics/damper_brake.py``; a test reads it back from PyBullet)."""


@functools.lru_cache(maxsize=64)
def _ratio_table(geometry: FourBarGeometry) -> tuple[float, float, tuple[float, ...]]:
    """(first flexion (rad), step (rad), ratios) of :class:`DriveRatio`'s table, solved once per geometry.

    Solving the loop at its 1500 points takes about 0.17 s, most of the cost of making an environment.
    """
    lo, hi = fourbar.flexion_limits(geometry)
    lo, hi = max(lo + 1e-6, TABLE_RANGE[0]), min(hi - 1e-6, TABLE_RANGE[1])
    n = int((hi - lo) / np.radians(0.1)) + 2
    phis = np.linspace(lo, hi, n)
    values = tuple(-fourbar.joint_rates(geometry, float(phi), 1.0).anterior for phi in phis)
    return float(lo), float(phis[1] - phis[0]), values


class DriveRatio:
    """r(phi): the four-bar drive joint's rate per unit knee flexion rate, tabulated at 0.1 deg steps.

    The rate of PyBullet's drive joint ``b_knee_anterior``, which turns about the URDF's +y: minus the
    anterior bar's counter-clockwise rate in the linkage's frame, ``-joint_rates(phi, 1).anterior``,
    positive over the knee's range. Solving the loop every control step is slow; linear interpolation in
    the table matches :func:`brhl_gym.robot.fourbar.joint_rates` to a few parts per million (a test holds it).

    Args:
        geometry: the four-bar.
    """

    def __init__(self, geometry: FourBarGeometry) -> None:
        self._lo, self._step, values = _ratio_table(geometry)
        self._values = list(values)

    def __call__(self, phi: float) -> float:
        """The ratio at knee flexion ``phi`` (rad), held constant beyond the table's ends; NaN for a NaN angle.

        A blown-up state reaches here before the environment ends the trial; it must not raise.
        """
        x = (phi - self._lo) / self._step
        if x != x:  # NaN
            return math.nan
        i = min(max(int(x), 0), len(self._values) - 2)
        f = min(max(x - i, 0.0), 1.0)
        return self._values[i] + f * (self._values[i + 1] - self._values[i])


def equivalent_damper_force(drive_torque: float, ratio: float, lever: float) -> float:
    """F (N, against the piston's extension) of a damper giving the drive torque T2: F = T2 r / D_icr.

    The paper's T2 = F_d D_icr, with T2 read as the torque about the knee; see the module docstring. A
    positive T2 flexes the knee, and so resists the extension of the knee and of the piston: F > 0.

    Args:
        drive_torque: T2 (N m) on the drive joint, positive in flexion.
        ratio: r, the drive joint's rate per unit flexion rate (:class:`DriveRatio`), positive.
        lever: D_icr (m); NaN unless positive.
    """
    return drive_torque * ratio / lever if lever > 0 else math.nan


def piston_length(geometry: FourBarGeometry, mounts: tuple[tuple[float, float], tuple[float, float]],
                  phi: float) -> float:
    """The distance (m) between the damper's thigh-side and shank-side mounts at knee flexion ``phi`` (rad).

    The shank-side mount moves with the shank by the four-bar's closed-form kinematics
    (:func:`brhl_gym.robot.fourbar.shank_pose`); the thigh-side one is fixed. Its derivative in phi is
    minus the ICR's distance from the line through the two mounts while the ICR lies in front of that
    line and the thigh-side mount is the upper one, as with the default mounts: flexion shortens it.

    Args:
        geometry: the four-bar.
        mounts: (thigh-side, shank-side) mount points at extension in the linkage's thigh frame (m), as
            :attr:`brhl_gym.robot.params.LegParams.damper_axis`.
        phi: knee flexion (rad).
    """
    (x1, z1), shank_mount = mounts
    p, theta = fourbar.shank_pose(geometry, phi)
    c, s = math.cos(theta), math.sin(theta)
    x2 = float(p[0]) + c * shank_mount[0] - s * shank_mount[1]
    z2 = float(p[1]) + s * shank_mount[0] + c * shank_mount[1]
    return math.hypot(x2 - x1, z2 - z1)


class DamperKnee:
    """The bionic knee's MR damper between control steps: the map from a desired T2 to the applied one.

    Args:
        geometry: the four-bar.
        model: the damper model's name (:data:`brhl_gym.mr_damper.MODELS`).
        physics_dt: the physics step (s).
        brake: how PyBullet applies the damper's torque, one of :data:`BRAKES`.
    """

    def __init__(self, geometry: FourBarGeometry, model: str, physics_dt: float, brake: str = "hybrid") -> None:
        expect(model in MODELS, "damper_model", model, f"one of {sorted(MODELS)}")
        expect(brake in BRAKES, "brake", brake, f"one of {list(BRAKES)}")
        self.model, self.physics_dt, self.brake = model, physics_dt, brake
        self.damper = MRDamper(model)
        # the local driver inverts a Bingham model; for Bouc-Wen, the Bingham model of the same coil
        p = self.damper.params
        self._inverse = p if isinstance(p, BinghamParams) else BinghamParams(i_max=p.i_max, eta=p.eta)
        self.ratio = DriveRatio(geometry)
        self.reset()

    def reset(self) -> None:
        """A new trial: no current, the piston at mid-stroke, no energy."""
        self.damper.reset()
        self.x = 0.0
        self.work = 0.0
        """Work done by the damper on the knee's drive joint since the reset (J), from the applied torque
        and the joint's rates read back from PyBullet (:meth:`applied`): never positive beyond
        integration error."""
        self._ratio = self._lever = self._desired = self._rate = self._work_at_step = 0.0
        self._reversal = math.inf
        self._torques: list[float] = []

    def begin_step(self, knee_angle: float, lever: float, desired_t2: float) -> None:
        """Start a control step at flexion ``knee_angle`` (rad) with lever arm ``lever`` (D_icr, m)."""
        self._ratio = self.ratio(knee_angle)
        # a lever of 0 (an axis through the ICR) or NaN (the ICR at infinity) transmits no force
        self._lever = lever if lever > 1e-9 else 0.0
        self._desired = desired_t2 * self._ratio / lever if self._lever else 0.0  # F*, N against extension
        # an upper bound on the drive joint's rate change (rad/s) in one physics step per N m of drive torque;
        # infinite with the "motor" brake, which brakes every step through the motor
        self._reversal = (KNEE_INVERSE_INERTIA_BOUND * self._ratio * self._ratio * self.physics_dt
                          if self.brake == "hybrid" else math.inf)
        self._torques = []
        self._work_at_step = self.work

    def brakes_explicitly(self, torque: float, rate: float) -> bool:
        """Whether a brake of ``torque`` (N m, magnitude) is applied as an explicit torque at drive rate ``rate``.

        True where one physics step of it cannot stop the drive joint (``"hybrid"``; see the module
        docstring); never with the ``"motor"`` brake.
        """
        return torque * self._reversal < abs(rate)

    def substep(self, rate: float) -> float:
        """The damper's drive torque T2 (N m) for the next physics step, the drive joint turning at ``rate``.

        The simulator applies it as a brake (:meth:`brhl_gym.sim.BRHLSim.step`) and reports what it
        applied through :meth:`applied`.
        """
        xdot = -self._lever * rate / self._ratio  # the piston shortens as the knee flexes
        self.x += xdot * self.physics_dt
        current = bingham_current_for(self._inverse, self._desired, xdot)
        force = self.damper.step(self.physics_dt, self.x, xdot, current)
        self._rate = rate
        return force * self._lever / self._ratio

    def applied(self, torque: float, rate: float) -> None:
        """Record the drive torque (N m) applied over the physics step just taken and the rate after it.

        Its work is torque x mean rate x dt: the kinetic energy that a constant torque puts into the joint
        while the rate changes linearly over the step.
        """
        self._torques.append(torque)
        self.work += torque * 0.5 * (self._rate + rate) * self.physics_dt

    @property
    def mean_force(self) -> float:
        """The applied damper force (N, against extension), averaged over the last control step.

        It is the applied drive torque seen through the lever: T2 r / D_icr.
        """
        return equivalent_damper_force(self.mean_torque, self._ratio, self._lever)

    @property
    def step_work(self) -> float:
        """Work done on the drive joint in the last control step (J)."""
        return self.work - self._work_at_step

    @property
    def dissipated_energy(self) -> float:
        """Energy taken from the knee since the reset (J): minus the drive torque's work, from PyBullet."""
        return -self.work

    @property
    def mean_torque(self) -> float:
        """T2 (N m) averaged over the last control step's physics steps: its impulse per step."""
        return sum(self._torques) / len(self._torques)

    @property
    def desired_force(self) -> float:
        """F* (N), the force the last control step asked for."""
        return self._desired
