"""Kinematics of the bionic leg's four-bar polycentric knee.

Planar, in the thigh frame: x anterior, y proximal, z = x cross y; metres, radians, angles CCW about +z.
The origin is the nominal knee centre, the hip is at (0, thigh length). Thigh pivots A (anterior) and B
(posterior); shank pivots C (anterior bar A-C) and D (posterior bar B-D); the shank is the coupler. Pivots
are given at full extension. Knee flexion phi turns the shank by -phi (clockwise about +z): a shank point
with extension coordinates s sits at p + R(-phi) s, so (0, -L) goes to (-L sin phi, -L cos phi).

The loop is solved on the assembly branch of the extension configuration, continuously from phi = 0, up
to the toggles where the bars are parallel (instant centre of rotation, ICR, at infinity) and phi is
extreme (:func:`flexion_limits`); beyond them :class:`LinkageError` is raised. The ICR is the
intersection of the lines through the bars; a "stability" knee puts it high and posterior at extension
and its centrode is J-shaped (Radcliffe 1994, *Prosthet Orthot Int* 18:159-173; see also the project's
reference notes, shared/data/README.md, sec. 3).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from brhl_gym.errors import LinkageError, expect

_MIN_SEPARATION = 1e-6  # m: pivots closer than this are coincident


def _rot(angle: float) -> np.ndarray:
    """Rotation matrix by ``angle`` (rad) CCW about +z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    """Out-of-plane component of u x v."""
    return float(u[0] * v[1] - u[1] * v[0])


def _wrap(angle: float) -> float:
    """Angle wrapped to [-pi, pi) (rad)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _angle(v: np.ndarray) -> float:
    """Direction of a planar vector from +x, CCW (rad)."""
    return math.atan2(float(v[1]), float(v[0]))


def _closing_arc(g: np.ndarray, v: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """Interval of t (rad) around 0 on which lo < |g + R(t) v| < hi throughout; (-inf, inf) if always.

    |g + R(t) v|^2 = |g|^2 + |v|^2 + 2 |g||v| cos(t + u0) with u0 = atan2(g x v, g . v); a dyad closes
    while the distance of its circle centres lies between the difference and the sum of the radii.
    """
    m, base = float(np.linalg.norm(g) * np.linalg.norm(v)), float(g @ g + v @ v)
    u0 = math.atan2(_cross(g, v), float(g @ v))
    c_lo, c_hi = (lo * lo - base) / (2.0 * m), (hi * hi - base) / (2.0 * m)
    if not c_lo < math.cos(u0) < c_hi:
        raise LinkageError("the four-bar is at a toggle in its extension configuration")
    u_near, u_far = math.acos(min(c_hi, 1.0)), math.acos(max(c_lo, -1.0))  # feasible |u| in between
    if u_near == 0.0 and u_far == math.pi:
        return -math.inf, math.inf
    if u_near == 0.0:  # one arc through u = 0
        return -u_far - u0, u_far - u0
    if u_far == math.pi:  # one arc through u = pi
        u0 %= 2.0 * math.pi
        return u_near - u0, 2.0 * math.pi - u_near - u0
    return (u_near - u0, u_far - u0) if u0 >= 0.0 else (-u_far - u0, -u_near - u0)


def _dyad(p0: np.ndarray, r0: float, p1: np.ndarray, r1: float, side: float) -> np.ndarray:
    """Intersection of circles (p0, r0) and (p1, r1) left (side +1) or right (-1) of p0 -> p1 (m)."""
    n = p1 - p0
    dist = float(np.linalg.norm(n))
    n = n / dist
    along = (r0 * r0 - r1 * r1 + dist * dist) / (2.0 * dist)
    h2 = r0 * r0 - along * along
    if not h2 >= 0.0:
        raise LinkageError(f"the loop cannot close: circles {dist:.6g} m apart, radii {r0:.6g}, {r1:.6g} m")
    return p0 + along * n + side * math.sqrt(h2) * np.array([-n[1], n[0]])


@dataclass(frozen=True)
class FourBarGeometry:
    """Pivots of the four-bar knee at full extension, in the thigh frame (m).

    Link lengths are derived from the pivots, so the loop closes at extension by construction.

    Attributes:
        a: anterior thigh pivot A (x, y), m.
        b: posterior thigh pivot B, m.
        c: shank pivot C of the anterior bar, m.
        d: shank pivot D of the posterior bar, m.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    c: tuple[float, float]
    d: tuple[float, float]

    def __post_init__(self) -> None:
        """Validate: finite points, distinct pivots, bars not parallel at extension (finite ICR)."""
        for name in "abcd":
            value = getattr(self, name)
            ok = len(value) == 2 and all(math.isfinite(float(x)) for x in value)
            expect(ok, name, value, "a finite (x, y) point in metres")
            object.__setattr__(self, name, (float(value[0]), float(value[1])))
        for i, j in ("ab", "ac", "ad", "bc", "bd", "cd"):
            pair = (getattr(self, i), getattr(self, j))
            expect(math.dist(*pair) > _MIN_SEPARATION, f"{i}, {j}", pair,
                   f"distinct pivots, more than {_MIN_SEPARATION} m apart")
        a, b, c, d = self.points()
        sin_bars = _cross(c - a, d - b) / (self.anterior_length * self.posterior_length)
        expect(abs(sin_bars) > 1e-9, "a, b, c, d", (self.a, self.b, self.c, self.d),
               "pivots whose bars A-C and B-D are not parallel at extension")

    @classmethod
    def default(cls) -> FourBarGeometry:
        """The project's crossed "stability" knee, designed here (not a commercial geometry).

        Pivots (mm): A = (5, 20), B = (-25, 10), C = (10, -30), D = (-30, -35). Links (mm): thigh AB
        31.6, anterior AC 50.2, posterior BD 45.3, shank CD 40.3: Grashof with the thigh link shortest
        (31.6 + 50.2 <= 45.3 + 40.3), so the bars are never parallel and :func:`flexion_limits` is
        unbounded. Chosen on a 5 mm grid for a J-shaped centrode with a large transmission margin:

        =========== ===== ===== ===== ===== ===== ===== ===== =====
        flexion deg     0     5    10    20    30    50    70    90
        ICR x mm     -8.7  21.1  25.0  11.9  -1.6 -17.1 -23.9 -26.6
        ICR y mm    156.8 107.2  68.6  28.7  14.1   7.6   9.1  12.5
        =========== ===== ===== ===== ===== ===== ===== ===== =====

        Transmission margin 0.97 at extension, 0.54 at 30 deg, minimum 0.41 at 76 deg, 0.43 at 100 deg
        (0.21 at worst over a whole turn). The shank's knee-centre point moves at most 32.3 mm over 0-90
        deg. Recommended flexion limits: 0 (no hyperextension) to 95 deg.
        """
        return cls(a=(0.005, 0.020), b=(-0.025, 0.010), c=(0.010, -0.030), d=(-0.030, -0.035))

    @classmethod
    def illustrative(cls) -> FourBarGeometry:
        """The illustrative crossed geometry of shared/data/README.md, section 3, with its ICR table."""
        return cls(a=(0.012, 0.040), b=(-0.018, 0.030), c=(0.020, -0.010), d=(-0.022, -0.020))

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pivots A, B, C, D at extension, each an array of shape (2,) (m)."""
        return np.array(self.a), np.array(self.b), np.array(self.c), np.array(self.d)

    @property
    def anterior_length(self) -> float:
        """Anterior bar length |AC| (m)."""
        return math.dist(self.a, self.c)

    @property
    def posterior_length(self) -> float:
        """Posterior bar length |BD| (m)."""
        return math.dist(self.b, self.d)

    @property
    def thigh_link_length(self) -> float:
        """Thigh-side link length |AB| (m)."""
        return math.dist(self.a, self.b)

    @property
    def shank_link_length(self) -> float:
        """Shank-side link (coupler) length |CD| (m)."""
        return math.dist(self.c, self.d)


class JointAngles(NamedTuple):
    """Joint angles (rad) or rates (rad/s) of the tree modelling the loop, CCW about +z.

    Tree: thigh -(A)- anterior bar -(C)- shank, and thigh -(B)- posterior bar, closed at D. Angles are
    zero at extension.

    Attributes:
        anterior: anterior bar relative to the thigh (joint at A).
        shank: shank relative to the anterior bar (joint at C).
        posterior: posterior bar relative to the thigh (joint at B).
    """

    anterior: float
    shank: float
    posterior: float


@functools.lru_cache(maxsize=64)
def flexion_limits(geom: FourBarGeometry) -> tuple[float, float]:
    """Knee flexion interval (rad) of the extension branch: toggles (bars parallel) at finite ends.

    Solved once per geometry (a frozen, hashable dataclass): every solve of the loop checks it.
    """
    a, b, c, d = geom.points()
    r_a, r_p = geom.anterior_length, geom.posterior_length
    t_lo, t_hi = _closing_arc(b - a, c - d, abs(r_a - r_p), r_a + r_p)  # t = -phi
    return -t_hi, -t_lo


def _solve(geom: FourBarGeometry, phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shank translation p (m), the rotation matrix R(-phi) and moved C (m) at flexion ``phi``."""
    expect(math.isfinite(phi), "phi", phi, "a finite knee flexion in rad")
    lo, hi = flexion_limits(geom)
    if not lo < phi < hi:
        raise LinkageError(f"the four-bar cannot close at flexion {phi!r} rad on its extension branch, "
                           f"only within ({lo:.6g}, {hi:.6g}) rad")
    a, b, c, d = geom.points()
    rot = _rot(-phi)
    side = math.copysign(1.0, _cross(b - (d - c) - a, c - a))
    c_now = _dyad(a, geom.anterior_length, b - rot @ (d - c), geom.posterior_length, side)
    return c_now - rot @ c, rot, c_now


def _bars(geom: FourBarGeometry, phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectors A->C, B->D and C->D (m) at flexion ``phi``."""
    a, b, _, d = geom.points()
    p, rot, c_now = _solve(geom, phi)
    d_now = p + rot @ d
    return c_now - a, d_now - b, d_now - c_now


def shank_pose(geom: FourBarGeometry, phi: float) -> tuple[np.ndarray, float]:
    """Rigid transform of the shank in the thigh frame at knee flexion ``phi`` (rad).

    Returns:
        (p, theta): translation p, shape (2,), m, and rotation theta = -phi, rad: a shank point with
        extension coordinates s is at p + R(theta) s.

    Raises:
        LinkageError: if the loop cannot close at ``phi`` on the extension branch.
    """
    return _solve(geom, phi)[0], -phi


def joint_angles(geom: FourBarGeometry, phi: float) -> JointAngles:
    """Joint angles (rad) of the tree model at knee flexion ``phi`` (rad); see :class:`JointAngles`.

    anterior + shank = -phi. Each bar's angle relative to the shank is taken within pi of its extension
    value, so the angles are continuous in phi while no bar turns by pi relative to the shank (true
    wherever :func:`transmission_margin` stays positive on the way from extension).
    """
    a, b, c, d = geom.points()
    ant, post, cpl = _bars(geom, phi)
    shank_now, shank_ext = _angle(cpl), _angle(d - c)
    anterior = -phi + _wrap(_angle(ant) - shank_now - _angle(c - a) + shank_ext)
    posterior = -phi + _wrap(_angle(post) - shank_now - _angle(d - b) + shank_ext)
    return JointAngles(anterior=anterior, shank=-phi - anterior, posterior=posterior)


def bar_angles(geom: FourBarGeometry, phi: float) -> tuple[float, float]:
    """Absolute angles (rad, from +x, CCW) of the bars A->C and B->D at ``phi``, continuous in phi."""
    a, b, c, d = geom.points()
    turns = joint_angles(geom, phi)
    return _angle(c - a) + turns.anterior, _angle(d - b) + turns.posterior


def joint_rates(geom: FourBarGeometry, phi: float, phi_dot: float) -> JointAngles:
    """Joint rates (rad/s) of the tree model at flexion ``phi`` (rad) and flexion rate ``phi_dot`` (rad/s).

    Differentiating the loop B + w = A + u + e (u = A->C, w = B->D, e = C->D) gives
    omega_a u - omega_p w = -omega_s e, with the shank's rate omega_s = -phi_dot.
    """
    expect(math.isfinite(phi_dot), "phi_dot", phi_dot, "a finite flexion rate in rad/s")
    u, w, e = _bars(geom, phi)
    omega_a, omega_p = (float(x) for x in np.linalg.solve(np.column_stack([u, -w]), phi_dot * e))
    return JointAngles(anterior=omega_a, shank=-phi_dot - omega_a, posterior=omega_p)


def flexion_from_anterior_angle(geom: FourBarGeometry, alpha: float) -> float:
    """Knee flexion (rad, in [-pi, pi)) at which the anterior bar has turned by ``alpha`` from extension.

    The inverse of ``joint_angles(geom, phi).anterior`` (``alpha`` in rad, CCW; negative in flexion), with
    the anterior bar as the crank, on the crank's extension assembly mode (no crank toggle, coupler and
    posterior bar aligned, between extension and ``alpha``).

    Raises:
        LinkageError: if the loop cannot close at ``alpha`` on that mode and the branch of :func:`shank_pose`.
    """
    expect(math.isfinite(alpha), "alpha", alpha, "a finite anterior-bar angle in rad")
    a, b, c, d = geom.points()
    r_p, r_s = geom.posterior_length, geom.shank_link_length
    lo, hi = _closing_arc(a - b, c - a, abs(r_p - r_s), r_p + r_s)
    if not lo < alpha < hi:
        raise LinkageError(f"the four-bar cannot close at anterior-bar angle {alpha!r} rad, "
                           f"only within ({lo:.6g}, {hi:.6g}) rad")
    c_now = a + _rot(alpha) @ (c - a)
    d_now = _dyad(b, r_p, c_now, r_s, math.copysign(1.0, _cross(c - b, d - b)))
    phi = -_wrap(_angle(d_now - c_now) - _angle(d - c))
    lo, hi = flexion_limits(geom)
    if not (lo < phi < hi and np.linalg.norm(_solve(geom, phi)[2] - c_now) <= 1e-9 * geom.anterior_length):
        raise LinkageError(f"anterior-bar angle {alpha!r} rad lies past a flexion toggle")
    return phi


def icr(geom: FourBarGeometry, phi: float) -> np.ndarray:
    """Instant centre of rotation (x, y) of the shank in the thigh frame at flexion ``phi`` (rad), m.

    The intersection of the lines through A, C(phi) and B, D(phi). If the bars are parallel (|sin| of their
    angle below 1e-12) the ICR is at infinity and (nan, nan) is returned; that happens only at the ends of
    :func:`flexion_limits`, so within them it is a guard against rounding.
    """
    a, b, _, _ = geom.points()
    u, w, _ = _bars(geom, phi)
    det = _cross(u, w)
    if abs(det) <= 1e-12 * geom.anterior_length * geom.posterior_length:
        return np.full(2, math.nan)
    return a + (_cross(b - a, w) / det) * u


def icr_locus(geom: FourBarGeometry, phis: np.ndarray) -> np.ndarray:
    """ICR (m) at each flexion of ``phis`` (rad), shape (len(phis), 2); see :func:`icr`."""
    return np.array([icr(geom, float(phi)) for phi in np.ravel(phis)]).reshape(-1, 2)


def transmission_margin(geom: FourBarGeometry, phi: float) -> float:
    """Smallest |sin| of the angles between the coupler CD and each bar at flexion ``phi`` (rad).

    1 with the coupler square to both bars, 0 at a toggle where it is aligned with one; used to choose
    joint limits.
    """
    u, w, e = _bars(geom, phi)
    ne = float(np.linalg.norm(e))
    return min(abs(_cross(e, u)) / (ne * geom.anterior_length),
               abs(_cross(e, w)) / (ne * geom.posterior_length))
