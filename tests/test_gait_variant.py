"""Gait variants and the training distribution's families: smooth, monotone, inside the joint limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brhl_gym.envs.track import BRHLTrackEnv
from brhl_gym.errors import ArgumentError
from brhl_gym.experiment_distribution import (
    TRAINING_DISTRIBUTION,
    ExperimentDistribution,
    GaitFamily,
    PlantFamily,
)
from brhl_gym.gait import GaitReference
from brhl_gym.gait_variant import GaitVariant, VariantGait, anchors, variant_range, warp_phase
from brhl_gym.noise import ActuatorDelay, JointFriction, Payload, TorqueBias
from brhl_gym.robot.params import BRHLParams

pytestmark = pytest.mark.unit

PERIOD = 0.8
BASE = GaitReference.from_name_or_path("winter", PERIOD)
STRONG = GaitVariant(rates=(0.14, 0.06), phases=(0.3, 2.0), amplitude=(1.1, 0.9, 1.15),
                     offset_rad=(0.05, 0.02, -0.04))


def _limits(params: BRHLParams) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([max(leg.joint_limits[j][0] for leg in (params.artificial, params.bionic)) for j in range(3)])
    hi = np.array([min(leg.joint_limits[j][1] for leg in (params.artificial, params.bionic)) for j in range(3)])
    return lo, hi


def test_the_warp_is_monotone_periodic_and_starts_the_cycle_where_the_base_does() -> None:
    phi = np.linspace(-1.0, 2.0, 30001)
    psi, d1, d2 = warp_phase(phi, (0.5, -0.3), (0.7, 2.9))
    assert np.all(np.diff(psi) > 0) and d1.min() >= 1 - 0.8 - 1e-12
    np.testing.assert_allclose(warp_phase(np.array([0.0, 1.0]), (0.5, -0.3), (0.7, 2.9))[0], [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(psi[20000:] - psi[10000:20001], 1.0, atol=1e-12)  # psi(phi + 1) = psi(phi) + 1
    np.testing.assert_allclose(np.gradient(psi, phi)[1:-1], d1[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(d1, phi)[1:-1], d2[1:-1], atol=1e-4)


def test_the_variant_derivatives_are_the_derivatives_of_its_angles() -> None:
    gait = VariantGait(BASE, STRONG)
    t = np.linspace(0.0, 2 * PERIOD, 40001)
    q, qd, qdd = gait.sample(t)
    h = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(q, h, axis=0)[2:-2], qd[2:-2], atol=2e-4)
    # the base spline's acceleration has kinks at its knots: 0.2 rad/s^2 against peaks of about 300
    np.testing.assert_allclose(np.gradient(qd, h, axis=0)[2:-2], qdd[2:-2], atol=0.2)
    np.testing.assert_allclose(gait.angles(t[:100]), gait.angles(t[:100] + PERIOD), atol=1e-12)  # periodic
    a = anchors(BASE)  # the warp keeps the cycle's start: only the reshaping moves theta*(0)
    want = a + np.array(STRONG.amplitude) * (BASE.angles(0.0) - a) + np.array(STRONG.offset_rad)
    np.testing.assert_allclose(gait.angles(0.0), want, atol=1e-15)


def test_the_identity_variant_is_the_base_bit_for_bit() -> None:
    gait = VariantGait(BASE, GaitVariant())
    t = np.linspace(0.0, PERIOD, 161)
    for got, want in zip(gait.sample(t), BASE.sample(t), strict=True):
        assert np.array_equal(got, want)
    assert gait.period == BASE.period and gait.source.startswith(BASE.source)


def test_reshaping_scales_about_the_anchor_and_the_warp_keeps_the_range() -> None:
    t = np.arange(4000) * PERIOD / 4000
    base = BASE.angles(t)
    knee_min = base[:, 1].min()
    stretched = VariantGait(BASE, GaitVariant(amplitude=(1.0, 1.2, 1.0))).angles(t)
    assert stretched[:, 1].min() == pytest.approx(knee_min, abs=1e-4)  # the knee scales about full extension
    assert stretched[:, 1].max() - knee_min == pytest.approx(1.2 * (base[:, 1].max() - knee_min), abs=1e-4)
    low, high = variant_range(BASE, STRONG.amplitude, STRONG.offset_rad)
    warped = VariantGait(BASE, STRONG).angles(t)
    np.testing.assert_allclose(warped.min(axis=0), low, atol=1e-4)
    np.testing.assert_allclose(warped.max(axis=0), high, atol=1e-4)


def test_every_variant_of_the_training_distribution_stays_inside_the_joint_limits() -> None:
    params = BRHLParams()
    lo, hi = _limits(params)
    margin = math.radians(1.0) - 1e-3  # the families' 1 deg, less the range's sampling error
    t = np.linspace(0.0, PERIOD, 801)
    rng = np.random.default_rng(7)
    TRAINING_DISTRIBUTION.check(params, PERIOD)
    for family in TRAINING_DISTRIBUTION.gaits:
        corners = [GaitVariant(amplitude=tuple(a for _, a in family.amplitude),
                               offset_rad=tuple(math.radians(o[i]) for o in family.offset_deg)) for i in (0, 1)]
        for variant in [family.draw(rng) for _ in range(100)] + corners:
            q = VariantGait(BASE, variant).angles(t)
            assert np.all(q >= lo + margin) and np.all(q <= hi - margin), (family.name, variant)
            assert variant.strength <= family.warp + 1e-12


def test_the_families_name_their_components_and_draw_within_their_ranges() -> None:
    names = {f.name for f in TRAINING_DISTRIBUTION.plants} | {f.name for f in TRAINING_DISTRIBUTION.gaits}
    assert {"nominal", "mismatch_10pct", "combined", "winter", "winter_warped_reshaped"} <= names
    family = TRAINING_DISTRIBUTION.family("winter_warped_reshaped")
    rng = np.random.default_rng(0)
    variants = [family.draw(rng) for _ in range(200)]
    amp = np.array([v.amplitude for v in variants])
    off = np.degrees([v.offset_rad for v in variants])
    assert np.all(amp >= 0.85) and np.all(amp <= 1.15) and amp.std(axis=0).min() > 0.05
    assert np.all(off[:, 1] >= 0) and np.all(off[:, 1] <= 5) and np.all(np.abs(off[:, [0, 2]]) <= 5)
    assert max(v.strength for v in variants) > 0.15
    winter = TRAINING_DISTRIBUTION.family("winter").draw(rng)
    assert not (winter.warped or winter.reshaped)


def test_the_training_distribution_holds_nothing_of_the_held_out_suite() -> None:
    held_out_kinds = (ActuatorDelay, TorqueBias, JointFriction, Payload)
    for family in TRAINING_DISTRIBUTION.plants:
        assert not any(isinstance(d, held_out_kinds) for d in family.disturbances), family.name
    scenarios = pytest.importorskip("brhl_benchmarks.scenarios")
    held = {d for task in scenarios.HELD_OUT_SUITE for d in task.disturbances}
    assert not held & {d for f in TRAINING_DISTRIBUTION.plants for d in f.disturbances}


def test_track_v0_runs_a_variant_gait_and_refuses_another_period() -> None:
    env = BRHLTrackEnv(gait=VariantGait(BASE, STRONG))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[27:30], VariantGait(BASE, STRONG).angles(0.0), atol=1e-6)
    env.close()
    with pytest.raises(ArgumentError, match="gait"):
        BRHLTrackEnv(gait=GaitReference.from_name_or_path("winter", 1.0))


@pytest.mark.parametrize(("make", "name"), [
    (lambda: GaitVariant(rates=(0.5, 0.5), phases=(0.0, 0.0)), "rates"),
    (lambda: GaitVariant(rates=(0.1,), phases=()), "phases"),
    (lambda: GaitVariant(amplitude=(1.0, 0.0, 1.0)), "amplitude"),
    (lambda: GaitVariant(offset_rad=(0.0, float("nan"), 0.0)), "offset_rad"),
    (lambda: VariantGait("winter", GaitVariant()), "base"),
    (lambda: GaitFamily("x", warp=0.95), "warp"),
    (lambda: GaitFamily("x", amplitude=((1.0, 0.9),) * 3), "amplitude"),
    (lambda: GaitFamily("x", offset_deg=((0.0, 1.0),) * 2), "offset_deg"),
    (lambda: GaitFamily("", warp=0.1), "name"),
    (lambda: GaitFamily("x", weight=0.0), "weight"),
    (lambda: PlantFamily("x", disturbances=[ActuatorDelay(1)]), "disturbances"),
    (lambda: ExperimentDistribution("d", plants=(), gaits=(GaitFamily("w"),)), "plants"),
    (lambda: ExperimentDistribution("d", plants=(PlantFamily("a"), PlantFamily("a")), gaits=(GaitFamily("w"),)),
     "plants"),
    (lambda: TRAINING_DISTRIBUTION.family("no_such_family"), "name"),
    (lambda: GaitFamily("deep_knee", offset_deg=((0, 0), (-5, 0), (0, 0))).check_limits(BRHLParams(), PERIOD),
     "deep_knee"),
])
def test_bad_arguments_name_themselves(make, name: str) -> None:
    with pytest.raises(ArgumentError, match=name):
        make()
