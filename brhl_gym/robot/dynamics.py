"""Nominal rigid-body dynamics of one leg as a planar serial chain (thigh, shank, foot).

This is the model a controller is allowed to know: the artificial leg's chain is exact; the bionic
leg's four-bar is simplified as the paper does (Section 2: "links 3, 4 and 5 can be treated as a single
link"), i.e. a single-axis knee at the knee centre with the bars' mass lumped into the shank. The gap
between this model and the simulated linkage is part of the task.

Inverse dynamics is the recursive Newton-Euler algorithm in the sagittal plane, with the hip fixed and
gravity along -z. Joint coordinates are the leg's (hip flexion, knee flexion, ankle dorsiflexion, rad);
the hip and ankle turn about -y, the knee about +y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brhl_gym.robot.params import LegParams

GRAVITY = 9.81
"""Gravitational acceleration (m/s^2)."""
AXIS_SIGN = (-1.0, 1.0, -1.0)
"""Sign of each joint's axis about world +y: hip and ankle turn about -y, the knee about +y."""


@dataclass(frozen=True)
class PlanarChain:
    """Three links at extension, in the sagittal (x anterior, z up) plane.

    Attributes:
        masses: kg (3,).
        inertias: about each centre of mass, lateral axis (kg m^2) (3,).
        coms: each link's centre of mass from its proximal joint (m), (x, z) pairs.
        tips: each link's distal joint from its proximal joint (m), (x, z) pairs (the foot's is unused).
    """

    masses: tuple[float, float, float]
    inertias: tuple[float, float, float]
    coms: tuple[tuple[float, float], ...]
    tips: tuple[tuple[float, float], ...]

    @classmethod
    def from_leg(cls, leg: LegParams) -> PlanarChain:
        """The nominal chain of a leg; a four-bar knee becomes a revolute knee at the knee centre."""
        th, sh, ft = leg.thigh, leg.shank, leg.foot
        shank_mass = sh.mass + (2.0 * leg.bar_mass if leg.fourbar is not None else 0.0)
        return cls(
            masses=(th.mass, shank_mass, ft.mass),
            inertias=(th.inertia, sh.inertia, ft.inertia),
            coms=((0.0, -th.com * th.length), (0.0, -sh.com * sh.length), leg.foot_com),
            tips=((0.0, -th.length), (0.0, -sh.length), (0.0, 0.0)),
        )


def inverse_dynamics(chain: PlanarChain, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Joint torques (N m) that give accelerations ``qdd`` at state (``q``, ``qd``): M(q) qdd + h(q, qd).

    Args:
        chain: the leg's model.
        q: joint angles (3,) rad.
        qd: joint velocities (3,) rad/s.
        qdd: joint accelerations (3,) rad/s^2.

    Returns:
        Torques (3,) about each joint's own axis (flexion / dorsiflexion positive).
    """
    # forward pass: absolute pitch, rate and angular acceleration; joint and COM accelerations.
    # A base accelerating upwards at g stands for gravity.
    phi = omega = alpha = 0.0
    ax, az = 0.0, GRAVITY
    rel_com, rel_tip, com_acc, rates = [], [], [], []
    for i in range(3):
        s = AXIS_SIGN[i]
        phi += s * q[i]
        omega += s * qd[i]
        alpha += s * qdd[i]
        c, sn = math.cos(phi), math.sin(phi)
        cx, cz = chain.coms[i]
        tx, tz = chain.tips[i]
        gx, gz = c * cx + sn * cz, -sn * cx + c * cz  # COM offset in the world
        rx, rz = c * tx + sn * tz, -sn * tx + c * tz  # tip offset in the world
        w2 = omega * omega
        com_acc.append((ax + alpha * gz - w2 * gx, az - alpha * gx - w2 * gz))
        ax, az = ax + alpha * rz - w2 * rx, az - alpha * rx - w2 * rz
        rel_com.append((gx, gz))
        rel_tip.append((rx, rz))
        rates.append(alpha)
    # backward pass: force and moment (about +y) exerted on each link by its parent
    fx = fz = n = 0.0
    tau = np.empty(3)
    for i in (2, 1, 0):
        m = chain.masses[i]
        mx, mz = m * com_acc[i][0], m * com_acc[i][1]
        gx, gz = rel_com[i]
        rx, rz = rel_tip[i]
        # y-component of a x b in the x-z plane is a_z b_x - a_x b_z
        n = chain.inertias[i] * rates[i] + (gz * mx - gx * mz) + (rz * fx - rx * fz) + n
        fx, fz = mx + fx, mz + fz
        tau[i] = AXIS_SIGN[i] * n
    return tau
