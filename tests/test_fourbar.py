"""Tests of the four-bar knee kinematics against the README table, invariants and finite differences."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from brhl_gym.errors import ArgumentError, LinkageError
from brhl_gym.robot import fourbar as fb
from brhl_gym.robot.fourbar import FourBarGeometry

pytestmark = pytest.mark.unit

DEG = math.pi / 180.0
DEFAULT = FourBarGeometry.default()
ILLUSTRATIVE = FourBarGeometry.illustrative()
# Non-Grashof (31.6 + 55.2 > 45.3 + 36.4): the shank rocks, so flexion is bounded by two toggles.
ROCKER = FourBarGeometry(a=(0.005, 0.030), b=(-0.020, 0.010), c=(0.010, -0.025), d=(-0.025, -0.035))
GEOMETRIES = [DEFAULT, ILLUSTRATIVE, ROCKER]
PHIS = np.linspace(-5.0, 100.0, 43) * DEG

# shared/data/README.md section 3: the illustrative geometry's ICR (mm) by flexion (deg).
README_TABLE = {0: (-7.5, 161.7), 5: (22.7, 132.3), 10: (32.3, 98.2), 20: (22.5, 54.1),
                30: (7.9, 36.3), 50: (-9.5, 28.1), 70: (-17.0, 29.3), 90: (-19.9, 32.7)}


def _place(geom: FourBarGeometry, phi: float, s: np.ndarray) -> np.ndarray:
    """Where the shank point with extension coordinates ``s`` is at flexion ``phi``."""
    p, theta = fb.shank_pose(geom, phi)
    return p + fb._rot(theta) @ s


def _rotate_about(centre: np.ndarray, angle: float, x: np.ndarray) -> np.ndarray:
    return centre + fb._rot(angle) @ (x - centre)


def test_readme_icr_table_is_reproduced() -> None:
    for deg, expected in README_TABLE.items():
        np.testing.assert_allclose(fb.icr(ILLUSTRATIVE, deg * DEG) * 1e3, expected, atol=0.5)


def test_readme_link_lengths() -> None:
    g = ILLUSTRATIVE
    lengths = [g.thigh_link_length, g.anterior_length, g.posterior_length, g.shank_link_length]
    np.testing.assert_allclose(np.array(lengths) * 1e3, [31.6, 50.6, 50.2, 43.2], atol=0.05)


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_link_lengths_are_preserved(geom: FourBarGeometry) -> None:
    a, b, c, d = geom.points()
    lo, hi = fb.flexion_limits(geom)
    for phi in np.linspace(max(lo, -math.pi) + 1e-3, min(hi, math.pi) - 1e-3, 301):
        c_now, d_now = _place(geom, phi, c), _place(geom, phi, d)
        assert abs(np.linalg.norm(c_now - a) - geom.anterior_length) < 1e-9
        assert abs(np.linalg.norm(d_now - b) - geom.posterior_length) < 1e-9
        assert abs(np.linalg.norm(d_now - c_now) - geom.shank_link_length) < 1e-9


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_extension_is_identity(geom: FourBarGeometry) -> None:
    p, theta = fb.shank_pose(geom, 0.0)
    np.testing.assert_allclose(p, 0.0, atol=1e-12)
    assert theta == 0.0
    assert fb.joint_angles(geom, 0.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    a, b, c, d = geom.points()
    assert fb.bar_angles(geom, 0.0) == pytest.approx((fb._angle(c - a), fb._angle(d - b)), abs=1e-12)


def test_flexion_moves_the_distal_shank_posteriorly() -> None:
    for phi in (10 * DEG, 45 * DEG, 90 * DEG):
        assert fb.shank_pose(DEFAULT, phi)[1] == -phi
        foot = _place(DEFAULT, phi, np.array([0.0, -0.4]))
        assert foot[0] < -0.4 * math.sin(phi) + 0.05  # within the knee's own translation
        assert foot[0] < 0.0


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_tree_joint_angles_compose_to_the_shank_pose(geom: FourBarGeometry) -> None:
    a, b, c, d = geom.points()
    points = [c, d, np.zeros(2), np.array([0.03, -0.4])]
    for phi in PHIS:
        q = fb.joint_angles(geom, phi)
        assert q.anterior + q.shank == pytest.approx(-phi, abs=1e-12)
        for s in points:  # thigh -(A)- anterior bar -(C)- shank
            tree = _rotate_about(a, q.anterior, _rotate_about(c, q.shank, s))
            np.testing.assert_allclose(tree, _place(geom, phi, s), atol=1e-12)
        # the posterior bar of the tree meets the shank's D: the loop closes
        np.testing.assert_allclose(_rotate_about(b, q.posterior, d), _place(geom, phi, d), atol=1e-12)
        ant, post = fb.bar_angles(geom, phi)
        assert ant == pytest.approx(fb._angle(c - a) + q.anterior, abs=1e-12)
        assert post == pytest.approx(fb._angle(d - b) + q.posterior, abs=1e-12)


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_joint_rates_match_finite_differences(geom: FourBarGeometry) -> None:
    h, phi_dot = 1e-6, 2.5
    for phi in PHIS:
        plus, minus = fb.joint_angles(geom, phi + h), fb.joint_angles(geom, phi - h)
        numeric = (np.array(plus) - np.array(minus)) / (2 * h) * phi_dot
        analytic = np.array(fb.joint_rates(geom, phi, phi_dot))
        np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * abs(phi_dot))
    assert fb.joint_rates(geom, 0.3, 0.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


def test_joint_angles_are_continuous_over_whole_turns() -> None:
    phis = np.arange(-360.0, 360.0, 0.5) * DEG  # the default shank turns fully; the posterior bar passes pi
    q = np.array([fb.joint_angles(DEFAULT, phi) for phi in phis])
    assert np.abs(np.diff(q, axis=0)).max() < 0.05
    assert np.abs(q[:, 2]).max() > math.pi
    p0, _ = fb.shank_pose(DEFAULT, 0.7)
    np.testing.assert_allclose(fb.shank_pose(DEFAULT, 0.7 + 2 * math.pi)[0], p0, atol=1e-12)


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_icr_is_the_shank_point_at_rest(geom: FourBarGeometry) -> None:
    h = 1e-6
    a, b, c, d = geom.points()
    for phi in PHIS:
        p, theta = fb.shank_pose(geom, phi)
        centre = fb.icr(geom, phi)
        s_icr = fb._rot(-theta) @ (centre - p)  # the shank point now at the ICR

        def speed(s: np.ndarray, phi: float = phi) -> float:
            return float(np.linalg.norm(_place(geom, phi + h, s) - _place(geom, phi - h, s)) / (2 * h))

        reference = max(speed(s) for s in (c, d, np.zeros(2), np.array([0.0, -0.4])))
        assert speed(s_icr) < 1e-6 * reference


def test_icr_locus_stacks_icr() -> None:
    locus = fb.icr_locus(DEFAULT, PHIS)
    assert locus.shape == (len(PHIS), 2)
    np.testing.assert_allclose(locus[7], fb.icr(DEFAULT, PHIS[7]))
    assert fb.icr_locus(DEFAULT, np.array([])).shape == (0, 2)


def test_default_has_links_of_30_to_60_mm() -> None:
    g = DEFAULT
    for length in (g.thigh_link_length, g.anterior_length, g.posterior_length, g.shank_link_length):
        assert 0.030 <= length <= 0.060


def test_default_icr_locus_is_j_shaped() -> None:
    x0, y0 = fb.icr(DEFAULT, 0.0)
    assert y0 > 0.120 and x0 < 0.0  # high and posterior at extension
    assert fb.icr(DEFAULT, 30 * DEG)[1] < y0 - 0.100  # drops by more than 100 mm by 30 deg
    low = fb.icr_locus(DEFAULT, np.arange(30.0, 90.01, 0.5) * DEG)
    assert low[:, 1].max() < 0.060
    assert low[-1, 0] < 0.0  # and hooks back posteriorly


def test_default_docstring_table_matches_the_kinematics() -> None:
    doc = FourBarGeometry.default.__doc__
    assert doc is not None
    rows = {}
    for name in ("flexion deg", "ICR x mm", "ICR y mm"):
        match = re.search(rf"^\s*{name}\s+(.+)$", doc, flags=re.MULTILINE)
        assert match is not None, name
        rows[name] = [float(v) for v in match.group(1).split()]
    locus = fb.icr_locus(DEFAULT, np.array(rows["flexion deg"]) * DEG) * 1e3
    np.testing.assert_allclose(locus[:, 0], rows["ICR x mm"], atol=0.051)
    np.testing.assert_allclose(locus[:, 1], rows["ICR y mm"], atol=0.051)


def test_default_assembles_with_margin() -> None:
    lo, hi = fb.flexion_limits(DEFAULT)
    assert lo < -5 * DEG and hi > 100 * DEG
    wide = [fb.transmission_margin(DEFAULT, phi) for phi in np.arange(-5.0, 100.01, 0.25) * DEG]
    assert min(wide) > 0.0
    gait = [fb.transmission_margin(DEFAULT, phi) for phi in np.arange(0.0, 95.01, 0.25) * DEG]
    assert min(gait) >= 0.25


def test_default_knee_centre_is_compact() -> None:
    excursion = max(np.linalg.norm(fb.shank_pose(DEFAULT, phi)[0]) for phi in np.arange(0, 90.01, 0.5) * DEG)
    assert excursion <= 0.040


def test_transmission_margin_bounds_and_toggle() -> None:
    for geom in GEOMETRIES:
        for phi in PHIS:
            assert 0.0 <= fb.transmission_margin(geom, phi) <= 1.0
    # The rocker passes a crank toggle (coupler aligned with a bar): there the margin is zero and, the ICR
    # being at the pivot C or D, that bar stands still.
    lo, hi = fb.flexion_limits(ROCKER)
    phis = np.linspace(lo + 1e-3, hi - 1e-3, 2001)
    margins = np.array([fb.transmission_margin(ROCKER, phi) for phi in phis])
    k = int(np.argmin(margins))
    assert margins[k] < 0.01
    best = minimize_scalar(lambda phi: fb.transmission_margin(ROCKER, phi), bounds=(phis[k - 1], phis[k + 1]),
                           method="bounded", options={"xatol": 1e-12})
    assert best.fun < 1e-6
    rates = fb.joint_rates(ROCKER, best.x, 1.0)
    assert min(abs(rates.anterior), abs(rates.posterior)) < 1e-4


def test_rocker_cannot_close_past_its_toggles() -> None:
    lo, hi = fb.flexion_limits(ROCKER)
    assert -20 * DEG < lo < 0.0 < 100 * DEG < hi < lo + 2 * math.pi
    for phi in (lo - 1e-3, hi + 1e-3, 0.5 * (hi + lo + 2 * math.pi)):
        with pytest.raises(LinkageError, match="cannot close"):
            fb.shank_pose(ROCKER, phi)
    with pytest.raises(ValueError):  # LinkageError is a ValueError too
        fb.icr(ROCKER, hi + 0.1)
    # just inside the toggle the bars are nearly parallel: the ICR runs off to infinity
    assert np.linalg.norm(fb.icr(ROCKER, lo + 1e-6)) > 1.0
    assert np.linalg.norm(fb.icr(ILLUSTRATIVE, 0.0)) < 1.0


@pytest.mark.parametrize("geom", GEOMETRIES)
def test_flexion_from_anterior_angle_inverts_joint_angles(geom: FourBarGeometry) -> None:
    for phi in PHIS:
        alpha = fb.joint_angles(geom, phi).anterior
        assert fb.flexion_from_anterior_angle(geom, alpha) == pytest.approx(phi, abs=1e-9)


def test_flexion_from_anterior_angle_outside_the_crank_range() -> None:
    failures = 0
    for alpha in np.arange(-179.0, 180.0, 1.0) * DEG:
        try:
            phi = fb.flexion_from_anterior_angle(ROCKER, alpha)
        except LinkageError:
            failures += 1
            continue
        assert fb.joint_angles(ROCKER, phi).anterior == pytest.approx(alpha, abs=1e-9)
    assert failures > 0  # the rocker's anterior bar cannot turn fully


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"a": (math.nan, 0.04)}, "a"),
        ({"d": (0.02, -0.02, 0.0)}, "d"),
        ({"c": (0.012, 0.040)}, "a, c"),
        ({"a": (0.01, 0.03), "b": (-0.02, 0.03), "c": (0.01, -0.02), "d": (-0.02, -0.02)}, "a, b, c, d"),
    ],
)
def test_invalid_geometry_is_rejected(kwargs: dict, name: str) -> None:
    pivots = {"a": (0.012, 0.040), "b": (-0.018, 0.030), "c": (0.020, -0.010), "d": (-0.022, -0.020)}
    with pytest.raises(ArgumentError, match=re.escape(name)):
        FourBarGeometry(**(pivots | kwargs))


def test_non_finite_angles_are_rejected() -> None:
    with pytest.raises(ArgumentError, match="phi"):
        fb.shank_pose(DEFAULT, math.inf)
    with pytest.raises(ArgumentError, match="phi_dot"):
        fb.joint_rates(DEFAULT, 0.1, math.nan)
    with pytest.raises(ArgumentError, match="alpha"):
        fb.flexion_from_anterior_angle(DEFAULT, math.nan)


def test_closing_arc_matches_a_brute_force_scan() -> None:
    """The analytic closing interval against a scan, for dyads open on one side, the other, both or none."""
    rng = np.random.default_rng(7)
    t = np.arange(-2 * math.pi, 2 * math.pi, 1e-3)
    i0 = int(np.argmin(np.abs(t)))
    seen = {"unbounded": 0, "too far": 0, "too near": 0, "both": 0}
    for _ in range(20000):
        if min(seen.values()) >= 5:
            break
        g, v = rng.normal(size=2), rng.normal(size=2)
        r0, r1 = rng.uniform(0.1, 2.0, size=2)
        cos, sin = np.cos(t), np.sin(t)
        dist = np.hypot(g[0] + cos * v[0] - sin * v[1], g[1] + sin * v[0] + cos * v[1])
        near, far = dist <= abs(r0 - r1), dist >= r0 + r1
        ok = ~near & ~far
        if not ok[i0]:
            continue
        lo, hi = fb._closing_arc(g, v, abs(r0 - r1), r0 + r1)
        kind = {(False, False): "unbounded", (False, True): "too far", (True, False): "too near"}
        seen[kind.get((bool(near.any()), bool(far.any())), "both")] += 1
        bad = np.nonzero(~ok)[0]
        if bad.size == 0:
            assert (lo, hi) == (-math.inf, math.inf)
            continue
        assert hi == pytest.approx(t[bad[bad > i0][0]], abs=2e-3)
        assert lo == pytest.approx(t[bad[bad < i0][-1]], abs=2e-3)
    assert min(seen.values()) >= 5, seen
