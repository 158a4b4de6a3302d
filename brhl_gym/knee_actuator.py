"""The bionic knee driven the way the paper built it: a semi-active MR damper, T2 = F_d D_icr.

The damper acts along its piston axis (fixed in the thigh, :attr:`brhl_gym.robot.params.LegParams.damper_axis`).
Relative to the thigh the shank turns about the four-bar's instant centre of rotation (ICR), so the
piston extends at xdot = D_icr phi_dot, D_icr being the ICR's distance from the axis and phi_dot the
knee flexion rate (flexion extends the piston). A damper force F against extension gives the knee the
torque T_knee = -F D_icr (the paper's T2 = F_d D_icr in magnitude), and the power it delivers is
T_knee phi_dot = -F xdot <= 0.

In the simulation the knee is driven through the four-bar's anterior bar. Its tree joint turns at
omega = -r phi_dot, r = joint_rates(phi, 1).anterior, so the drive torque equivalent in power is
T2 = T_knee / (-r) = F D_icr / r, and T2 omega = -F xdot.

Each control step, the controller's knee action asks for a drive torque T2*, that is a damper force
F* = T2* r / D_icr. The actuator realizes it by a clipped-optimal current. At every physics step the
local driver sets the current whose Bingham force at the piston's velocity is closest to F*, or zero
where F* would need power (:func:`brhl_gym.mr_damper.bingham_current_for`, after Dyke et al. 1996). The
coil lags that command, and the damper model (Bingham or Bouc-Wen, :mod:`brhl_gym.mr_damper`) gives the
force.

D_icr and r are taken at the start of each control step (5 ms; the knee turns by well under a degree),
r interpolated in a table of the linkage's kinematics at 0.1 deg steps (:class:`DriveRatio`).
The piston velocity and the force are updated at every physics step. PyBullet applies the damper as a
brake: a velocity motor on the drive joint with target 0 whose torque is bounded by the damper's
torque. The constraint solver thus applies the damper's torque against the motion, or less if that is
enough to stop the joint. An explicitly applied torque would overshoot through zero velocity in one
physics step at the damper's yield force, and deliver power while doing so.
"""

from __future__ import annotations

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


class DriveRatio:
    """r(phi): the four-bar drive joint's rate per unit knee flexion rate, tabulated at 0.1 deg steps.

    Solving the loop every control step is slow (about 80 us); linear interpolation in the table matches
    :func:`brhl_gym.robot.fourbar.joint_rates` to a few parts per million.

    Args:
        geometry: the four-bar.
    """

    def __init__(self, geometry: FourBarGeometry) -> None:
        lo, hi = fourbar.flexion_limits(geometry)
        lo, hi = max(lo + 1e-6, TABLE_RANGE[0]), min(hi - 1e-6, TABLE_RANGE[1])
        n = int((hi - lo) / np.radians(0.1)) + 2
        phis = np.linspace(lo, hi, n)
        self._lo, self._step = float(lo), float(phis[1] - phis[0])
        self._values = [fourbar.joint_rates(geometry, float(phi), 1.0).anterior for phi in phis]

    def __call__(self, phi: float) -> float:
        """The ratio at knee flexion ``phi`` (rad), held constant beyond the table's ends."""
        x = (phi - self._lo) / self._step
        i = min(max(int(x), 0), len(self._values) - 2)
        f = min(max(x - i, 0.0), 1.0)
        return self._values[i] + f * (self._values[i + 1] - self._values[i])


def equivalent_damper_force(drive_torque: float, ratio: float, lever: float) -> float:
    """F (N, against the piston's extension) of a damper giving the drive torque T2: F = T2 r / D_icr.

    The paper's T2 = F_d D_icr, with T2 read as the torque about the knee; see the module docstring.
    """
    return drive_torque * ratio / lever if lever > 0 else math.nan


class DamperKnee:
    """The bionic knee's MR damper between control steps: the map from a desired T2 to the applied one.

    Args:
        geometry: the four-bar.
        model: the damper model's name (:data:`brhl_gym.mr_damper.MODELS`).
        physics_dt: the physics step (s).
    """

    def __init__(self, geometry: FourBarGeometry, model: str, physics_dt: float) -> None:
        expect(model in MODELS, "damper_model", model, f"one of {sorted(MODELS)}")
        self.model, self.physics_dt = model, physics_dt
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
        self._torques: list[float] = []

    def begin_step(self, knee_angle: float, lever: float, desired_t2: float) -> None:
        """Start a control step at flexion ``knee_angle`` (rad) with lever arm ``lever`` (D_icr, m)."""
        self._ratio = self.ratio(knee_angle)
        # a lever of 0 (an axis through the ICR) or NaN (the ICR at infinity) transmits no force
        self._lever = lever if lever > 1e-9 else 0.0
        self._desired = desired_t2 * self._ratio / lever if self._lever else 0.0  # F*, N against extension
        self._torques = []
        self._work_at_step = self.work

    def substep(self, rate: float) -> float:
        """The damper's drive torque T2 (N m) for the next physics step, the drive joint turning at ``rate``.

        The simulator applies it as a brake (:meth:`brhl_gym.sim.BRHLSim.step`) and reports what it
        applied through :meth:`applied`.
        """
        xdot = self._lever * rate / -self._ratio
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
