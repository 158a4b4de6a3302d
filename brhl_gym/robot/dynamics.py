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

    Plain floats on purpose: the master controller runs this every control step, where numpy's per-call
    overhead would cost more than the arithmetic.
    """
    cos, sin = math.cos, math.sin
    # forward pass: absolute pitch, rate and angular acceleration; joint and COM accelerations.
    # A base accelerating upwards at g stands for gravity.
    phi = omega = alpha = 0.0
    ax, az = 0.0, GRAVITY
    links = []
    for (s, cx, cz, tx, tz, m, inertia), qi, qdi, qddi in zip(chain.links, q, qd, qdd, strict=True):
        phi += s * qi
        omega += s * qdi
        alpha += s * qddi
        c, sn = cos(phi), sin(phi)
        gx, gz = c * cx + sn * cz, -sn * cx + c * cz  # COM offset in the world
        rx, rz = c * tx + sn * tz, -sn * tx + c * tz  # tip offset in the world
        w2 = omega * omega
        # mass times COM acceleration, offsets, inertia times angular acceleration
        links.append((s, m * (ax + alpha * gz - w2 * gx), m * (az - alpha * gx - w2 * gz), gx, gz, rx, rz,
                      inertia * alpha))
        ax, az = ax + alpha * rz - w2 * rx, az - alpha * rx - w2 * rz
    # backward pass: force and moment (about +y) exerted on each link by its parent
    fx = fz = n = 0.0
    tau = [0.0, 0.0, 0.0]
    for i in (2, 1, 0):
        s, mx, mz, gx, gz, rx, rz, i_alpha = links[i]
        # y-component of a x b in the x-z plane is a_z b_x - a_x b_z
        n = i_alpha + (gz * mx - gx * mz) + (rz * fx - rx * fz) + n
        fx, fz = mx + fx, mz + fz
        tau[i] = s * n
    return tau
