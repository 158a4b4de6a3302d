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
from functools import cached_property

import numpy as np

from brhl_gym.errors import expect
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

    @cached_property
    def links(self) -> tuple[tuple[float, ...], ...]:
        """Per link: axis sign, COM (x, z), tip (x, z), mass, inertia; the order the recursion reads them."""
        return tuple((AXIS_SIGN[i], *self.coms[i], *self.tips[i], self.masses[i], self.inertias[i])
                     for i in range(3))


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
    q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
    for name, v in (("q", q), ("qd", qd), ("qdd", qdd)):
        expect(v.shape == (3,), name, v.shape, "an array of shape (3,): hip, knee, ankle")
    return np.array(inverse_dynamics_list(chain, q, qd, qdd))


def inverse_dynamics_list(chain: PlanarChain, q, qd, qdd) -> list[float]:
    """:func:`inverse_dynamics` on sequences of floats, returning a list: the per-step form.

    Plain floats on purpose, the recursion unrolled over the three links: the master controller runs this
    every control step, where numpy's per-call overhead (or a loop's) would cost more than the arithmetic.
    Each link's lines are the same operations in the same order as a loop over the links would do.
    """
    cos, sin = math.cos, math.sin
    (s0, cx0, cz0, tx0, tz0, m0, j0), (s1, cx1, cz1, tx1, tz1, m1, j1), (s2, cx2, cz2, tx2, tz2, m2, j2) = chain.links
    q0, q1, q2 = q
    qd0, qd1, qd2 = qd
    qdd0, qdd1, qdd2 = qdd
    # forward pass: absolute pitch, rate and angular acceleration; per link its COM offset g and tip offset
    # r in the world, mass times COM acceleration (mx, mz) and inertia times angular acceleration (ja);
    # then the joint acceleration (ax, az) at its tip. A base accelerating upwards at g stands for gravity.
    ax, az = 0.0, GRAVITY
    phi, omega, alpha = 0.0 + s0 * q0, 0.0 + s0 * qd0, 0.0 + s0 * qdd0
    c, sn = cos(phi), sin(phi)
    gx0, gz0, rx0, rz0 = c * cx0 + sn * cz0, -sn * cx0 + c * cz0, c * tx0 + sn * tz0, -sn * tx0 + c * tz0
    w2 = omega * omega
    mx0, mz0, ja0 = m0 * (ax + alpha * gz0 - w2 * gx0), m0 * (az - alpha * gx0 - w2 * gz0), j0 * alpha
    ax, az = ax + alpha * rz0 - w2 * rx0, az - alpha * rx0 - w2 * rz0
    phi, omega, alpha = phi + s1 * q1, omega + s1 * qd1, alpha + s1 * qdd1
    c, sn = cos(phi), sin(phi)
    gx1, gz1, rx1, rz1 = c * cx1 + sn * cz1, -sn * cx1 + c * cz1, c * tx1 + sn * tz1, -sn * tx1 + c * tz1
    w2 = omega * omega
    mx1, mz1, ja1 = m1 * (ax + alpha * gz1 - w2 * gx1), m1 * (az - alpha * gx1 - w2 * gz1), j1 * alpha
    ax, az = ax + alpha * rz1 - w2 * rx1, az - alpha * rx1 - w2 * rz1
    phi, omega, alpha = phi + s2 * q2, omega + s2 * qd2, alpha + s2 * qdd2
    c, sn = cos(phi), sin(phi)
    gx2, gz2, rx2, rz2 = c * cx2 + sn * cz2, -sn * cx2 + c * cz2, c * tx2 + sn * tz2, -sn * tx2 + c * tz2
    w2 = omega * omega
    mx2, mz2, ja2 = m2 * (ax + alpha * gz2 - w2 * gx2), m2 * (az - alpha * gx2 - w2 * gz2), j2 * alpha
    # backward pass: force (fx, fz) and moment n (about +y) exerted on each link by its parent;
    # the y-component of a x b in the x-z plane is a_z b_x - a_x b_z
    fx = fz = n = 0.0
    n = ja2 + (gz2 * mx2 - gx2 * mz2) + (rz2 * fx - rx2 * fz) + n
    fx, fz = mx2 + fx, mz2 + fz
    tau2 = s2 * n
    n = ja1 + (gz1 * mx1 - gx1 * mz1) + (rz1 * fx - rx1 * fz) + n
    fx, fz = mx1 + fx, mz1 + fz
    tau1 = s1 * n
    n = ja0 + (gz0 * mx0 - gx0 * mz0) + (rz0 * fx - rx0 * fz) + n
    return [s0 * n, tau1, tau2]
