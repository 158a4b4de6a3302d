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

import numba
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

    @cached_property
    def link_array(self) -> np.ndarray:
        """:attr:`links` as a (3, 7) array, what :func:`rnea` reads."""
        return np.array(self.links, dtype=np.float64)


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
    return np.array(inverse_dynamics_list(chain, q.tolist(), qd.tolist(), qdd.tolist()))


def inverse_dynamics_list(chain: PlanarChain, q, qd, qdd) -> list[float]:
    """:func:`inverse_dynamics` on sequences of three floats, returning a list: the per-step form."""
    return list(rnea(chain.link_array, q[0], q[1], q[2], qd[0], qd[1], qd[2], qdd[0], qdd[1], qdd[2]))


@numba.njit("UniTuple(float64, 3)(float64[:, ::1], float64, float64, float64, float64, float64, float64, "
            "float64, float64, float64)", cache=True)
def rnea(links, q0, q1, q2, qd0, qd1, qd2, qdd0, qdd1, qdd2):
    """The recursive Newton-Euler algorithm on a :attr:`PlanarChain.link_array`: the torques (N m, 3).

    Compiled (numba, cached on disk), because the master controller runs it every control step: right after
    PyBullet's physics has evicted the caches, the same arithmetic as Python bytecode cost about 9 us more per
    control step (``python -m brhl_benchmarks.step_cost``). Float for float the Python arithmetic it
    replaced, in the same order, so its results are bit for bit those.
    """
    q, qd, qdd = (q0, q1, q2), (qd0, qd1, qd2), (qdd0, qdd1, qdd2)
    # forward pass: absolute pitch, rate and angular acceleration; joint and COM accelerations.
    # A base accelerating upwards at g stands for gravity. Per link: mass times COM acceleration (x, z),
    # COM and tip offsets in the world, inertia times angular acceleration.
    phi = omega = alpha = 0.0
    ax, az = 0.0, GRAVITY
    link_forces = np.empty((3, 7))
    for i in range(3):
        s, cx, cz, tx, tz, m, inertia = links[i, 0], links[i, 1], links[i, 2], links[i, 3], links[i, 4], \
            links[i, 5], links[i, 6]
        phi += s * q[i]
        omega += s * qd[i]
        alpha += s * qdd[i]
        c, sn = math.cos(phi), math.sin(phi)
        gx, gz = c * cx + sn * cz, -sn * cx + c * cz  # COM offset in the world
        rx, rz = c * tx + sn * tz, -sn * tx + c * tz  # tip offset in the world
        w2 = omega * omega
        f = link_forces[i]
        f[0], f[1] = m * (ax + alpha * gz - w2 * gx), m * (az - alpha * gx - w2 * gz)
        f[2], f[3], f[4], f[5], f[6] = gx, gz, rx, rz, inertia * alpha
        ax, az = ax + alpha * rz - w2 * rx, az - alpha * rx - w2 * rz
    # backward pass: force and moment (about +y) exerted on each link by its parent
    fx = fz = n = 0.0
    tau = [0.0, 0.0, 0.0]
    for i in range(2, -1, -1):
        mx, mz, gx, gz, rx, rz, i_alpha = link_forces[i]
        # y-component of a x b in the x-z plane is a_z b_x - a_x b_z
        n = i_alpha + (gz * mx - gx * mz) + (rz * fx - rx * fz) + n
        fx, fz = mx + fx, mz + fz
        tau[i] = links[i, 0] * n
    return tau[0], tau[1], tau[2]
