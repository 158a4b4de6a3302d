"""Tests of the MR damper: hand-computed forces, the exact coil lag, passivity, control helpers, errors."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from brhl_gym.errors import ArgumentError
from brhl_gym.mr_damper import (
    MODELS,
    BinghamParams,
    BoucWenParams,
    MRDamper,
    bingham_current_for,
    bingham_force,
    bouc_wen_force,
    bouc_wen_rates,
    bouc_wen_z_along,
    clipped_optimal,
    passive_force,
)

pytestmark = pytest.mark.unit

BINGHAM = BinghamParams()
BOUC_WEN = BoucWenParams()

# Spencer et al. (1997), in their cm units (N, cm, s, V).
SPENCER_CM = dict(c0a=21.0, c0b=3.50, k0=46.9, c1a=283.0, c1b=2.95, k1=5.00, x0=14.3, alpha_a=140.0,
                  alpha_b=695.0, gamma=363.0, beta=363.0, a=301.0, n=2.0)


def _spencer_cm(x: float, xdot: float, y: float, z: float, u: float, gamma: float = 363.0,
                beta: float = 363.0) -> tuple[float, float, float]:
    """(ydot cm/s, zdot cm/s, F N) from the README's equations, written out for n = 2 in cm units."""
    p = SPENCER_CM
    alpha = p["alpha_a"] + p["alpha_b"] * u
    c0 = p["c0a"] + p["c0b"] * u
    c1 = p["c1a"] + p["c1b"] * u
    ydot = (alpha * z + c0 * xdot + p["k0"] * (x - y)) / (c0 + c1)
    r = xdot - ydot
    zdot = -gamma * abs(r) * z * abs(z) - beta * r * z * z + p["a"] * r
    force = c1 * ydot + p["k1"] * (x - p["x0"])
    return ydot, zdot, force


def _run_constant_velocity(damper: MRDamper, x_start: float, xdot: float, i_cmd: float, steps: int,
                           dt: float = 1e-3) -> float:
    damper.reset(x=x_start)
    x = x_start
    for _ in range(steps):
        x += xdot * dt
        damper.step(dt, x, xdot, i_cmd)
    return damper.force


# --- force models against hand computation ---------------------------------------------------------------

@pytest.mark.parametrize(("xdot", "current", "expected"), [
    (0.1, 2.0, (20.0 + 750.0 * 2.0) + 300.0 * 0.1),   # 1550 N: full current, extension
    (-0.2, 1.0, -(20.0 + 750.0) - 300.0 * 0.2),       # -830 N: half current, flexion
    (0.05, 0.0, 20.0 + 300.0 * 0.05),                 # 35 N: off
    (0.0, 1.5, 0.0),                                  # sgn(0) = 0
])
def test_bingham_force_matches_hand_computation(xdot: float, current: float, expected: float) -> None:
    assert bingham_force(BINGHAM, xdot, current) == pytest.approx(expected, rel=1e-12)


def test_bingham_offset_and_arrays() -> None:
    p = replace(BINGHAM, f0=-40.0)
    forces = bingham_force(p, np.array([0.1, 0.0, -0.1]), np.array([1.0, 1.0, 2.0]))
    np.testing.assert_allclose(forces, [770.0 + 30.0 - 40.0, -40.0, -1520.0 - 30.0 - 40.0], rtol=1e-12)


def test_bouc_wen_defaults_are_the_readme_values_in_si() -> None:
    for name, value_cm in SPENCER_CM.items():
        exponent = {"x0": 1, "gamma": -2, "beta": -2, "a": 0, "n": 0}.get(name, -1)  # N s/cm, N/cm: length^-1
        assert getattr(BOUC_WEN, name) == pytest.approx(value_cm * 0.01**exponent, rel=1e-12), name
    assert BOUC_WEN.z_bound == pytest.approx(math.sqrt(301.0 / 726.0) * 0.01, rel=1e-12)  # 6.44 mm
    assert BOUC_WEN.voltage(BOUC_WEN.i_max) == pytest.approx(2.25)
    assert BOUC_WEN.voltage(0.5) == pytest.approx(2.25 / 4)


@pytest.mark.parametrize(("x_cm", "xdot_cm", "y_cm", "z_cm", "u"), [
    (1.0, 10.0, 0.2, 0.3, 1.0),     # z > 0, relative velocity > 0: saturating branch
    (-0.5, 10.0, -0.4, -0.5, 2.25),  # z < 0, relative velocity > 0: zdot = A (xdot - ydot) exactly
    (0.3, -25.0, 0.1, 0.6, 0.0),    # relative velocity < 0
    (0.0, 0.0, -0.2, 0.1, 0.5),     # piston at rest: only the internal spring and z drive y
])
def test_bouc_wen_rates_and_force_match_the_equations_in_cm(x_cm: float, xdot_cm: float, y_cm: float,
                                                            z_cm: float, u: float) -> None:
    ydot_cm, zdot_cm, force = _spencer_cm(x_cm, xdot_cm, y_cm, z_cm, u)
    cm = 0.01
    ydot, zdot = bouc_wen_rates(BOUC_WEN, x_cm * cm, xdot_cm * cm, y_cm * cm, z_cm * cm, u)
    assert ydot == pytest.approx(ydot_cm * cm, rel=1e-12)
    assert zdot == pytest.approx(zdot_cm * cm, rel=1e-12)
    assert bouc_wen_force(BOUC_WEN, x_cm * cm, xdot_cm * cm, y_cm * cm, z_cm * cm, u) == pytest.approx(force, rel=1e-12)


def test_bouc_wen_rates_by_hand_first_case() -> None:
    # x = 1 cm, xdot = 10 cm/s, y = 0.2 cm, z = 0.3 cm, u = 1 V, worked on paper:
    # alpha = 835 N/cm, c0 = 24.5, c1 = 285.95 N s/cm; ydot = (250.5 + 245 + 37.52) / 310.45 = 1.716927 cm/s;
    # zdot = (10 - ydot) (301 - 2 * 363 * 0.09) = 235.66 * 8.283073 cm/s; F = 285.95 ydot + 5 (1 - 14.3) N.
    ydot, zdot = bouc_wen_rates(BOUC_WEN, 0.01, 0.1, 0.002, 0.003, 1.0)
    assert ydot == pytest.approx(0.01716927, rel=1e-6)
    assert zdot == pytest.approx(0.01 * 235.66 * 8.283073, rel=1e-6)
    assert bouc_wen_force(BOUC_WEN, 0.01, 0.1, 0.002, 0.003, 1.0) == pytest.approx(
        285.95 * 1.716927 - 66.5, rel=1e-6)


def test_bouc_wen_gamma_and_beta_enter_as_written() -> None:
    # With gamma != beta a swap of the two would show.
    p = replace(BOUC_WEN, gamma=500.0e4, beta=-200.0e4)
    for z_cm in (0.3, -0.3):
        _, zdot_cm, _ = _spencer_cm(1.0, 10.0, 0.2, z_cm, 1.0, gamma=500.0, beta=-200.0)
        _, zdot = bouc_wen_rates(p, 0.01, 0.1, 0.002, z_cm * 0.01, 1.0)
        assert zdot == pytest.approx(zdot_cm * 0.01, rel=1e-12)


def test_bouc_wen_reaches_the_closed_form_steady_force() -> None:
    # Without springs, at constant xdot and full current z -> z_bound and F -> c1 (alpha z_b + c0 xdot) / (c0 + c1).
    p = replace(BOUC_WEN, k0=0.0, k1=0.0)
    u, xdot = p.v_max, 0.1
    alpha, c0, c1 = p.alpha_a + p.alpha_b * u, p.c0a + p.c0b * u, p.c1a + p.c1b * u
    expected = c1 * (alpha * p.z_bound + c0 * xdot) / (c0 + c1)
    assert _run_constant_velocity(MRDamper(p), -0.005, xdot, 2.0, steps=100) == pytest.approx(expected, rel=1e-7)


def test_sized_force_at_full_current_and_a_tenth_of_a_metre_per_second() -> None:
    # README: a 75 kg walker's knee needs 0.9-1.7 kN. Measured: 1198.5 N at mid-stroke after 40 ms at 0.1 m/s
    # (the accumulator preload k1 (0 - x0) is -71.5 N of it).
    force = _run_constant_velocity(MRDamper("bouc_wen"), -0.004, 0.1, 2.0, steps=40)
    assert 1000.0 < force < 2000.0
    current = 2.0 * (1.0 - math.exp(-190.0 * 0.04))  # 0.05 % short of i_max after 40 ms
    bingham = _run_constant_velocity(MRDamper("bingham"), -0.004, 0.1, 2.0, steps=40)
    assert bingham == pytest.approx(20.0 + 750.0 * current + 30.0, rel=1e-12)


@pytest.mark.parametrize("model", ["bingham", "bouc_wen"])
@pytest.mark.parametrize("current", [0.0, 1.0, 2.0])
def test_the_force_opposes_the_piston_velocity_both_ways(model: str, current: float) -> None:
    """50 ms from mid-stroke at +-5 cm/s: the force opposes the velocity each way. The two forces differ
    only by the offsets: twice Bouc-Wen's accumulator term k1 (x - x0) (the piston ends at +-2.5 mm, so the
    term's two values average -k1 x0), -143 N, a push towards extension; 0 for Bingham (f0 = 0)."""
    forces = [_run_constant_velocity(MRDamper(model), 0.0, v, current, steps=50) for v in (0.05, -0.05)]
    assert forces[0] > 0 > forces[1]
    offset = -2.0 * BOUC_WEN.k1 * BOUC_WEN.x0 if model == "bouc_wen" else 0.0
    assert forces[0] + forces[1] == pytest.approx(offset, abs=1e-9)


def test_bouc_wen_is_hysteretic_and_passivity_zeroes_the_lagging_force() -> None:
    damper = MRDamper("bouc_wen")
    _run_constant_velocity(damper, -0.005, 0.1, 2.0, steps=30)  # ends at x = -2 mm
    assert damper.force > 1000.0
    x = -0.002 - 1e-4 * 0.1
    damper.step(1e-4, x, -0.1, 2.0)  # velocity reversed: z still near +z_bound
    assert damper.model_force > 0.0
    assert damper.force == 0.0
    for _ in range(20):  # 2 ms later the hysteresis has turned over
        x -= 1e-4 * 0.1
        damper.step(1e-4, x, -0.1, 2.0)
    assert damper.force < -1000.0
    assert damper.force == damper.model_force


# --- integration accuracy and stability ------------------------------------------------------------------

def _triangle_run(params: BoucWenParams, dt: float, t_end: float = 0.06, speed: float = 0.5) -> np.ndarray:
    """Forces every millisecond while the piston moves at +-speed, reversing every 10 ms; current off at 40 ms."""
    damper, x, forces = MRDamper(params), 0.0, []
    per_ms = round(1e-3 / dt)
    for k in range(round(t_end / dt)):
        ms = k // per_ms
        v = speed if (ms // 10) % 2 == 0 else -speed
        x += v * dt
        damper.step(dt, x, v, 2.0 if ms < 40 else 0.0)
        if (k + 1) % per_ms == 0:
            forces.append(damper.model_force)
    return np.array(forces)


def test_bouc_wen_substeps_converge_and_are_stable_at_half_a_metre_per_second() -> None:
    coarse = _triangle_run(BOUC_WEN, 1e-3)
    assert np.all(np.isfinite(coarse))
    assert 2000.0 < np.max(np.abs(coarse)) < 3000.0  # measured 2381 N
    # Halving the internal step, or calling ten times as often, changes the force by far less than a newton
    # (measured 5e-7 N and 3e-7 N).
    halved = _triangle_run(replace(BOUC_WEN, substep_factor=0.25), 1e-3)
    np.testing.assert_allclose(halved, coarse, rtol=0.0, atol=1e-2)
    np.testing.assert_allclose(_triangle_run(BOUC_WEN, 1e-4), coarse, rtol=0.0, atol=1e-2)


def test_bouc_wen_follows_the_current_within_a_long_step() -> None:
    # The current rises from 0 during the step; one 10 ms call must match a hundred 0.1 ms calls.
    results = []
    for n_calls in (1, 100):
        damper = MRDamper("bouc_wen")
        damper.reset(x=-0.001)
        for k in range(1, n_calls + 1):
            damper.step(0.01 / n_calls, -0.001 + 0.1 * 0.01 * k / n_calls, 0.1, 2.0)
        results.append(damper.force)
    assert results[0] > 900.0
    assert results[0] == pytest.approx(results[1], abs=0.05)


def test_bouc_wen_matches_an_independent_stiff_solver_while_the_current_rises() -> None:
    # Reference: scipy's Radau on (I, y, z) with tight tolerances, the piston at 0.02 m/s from rest.
    p, xdot, i_cmd = BOUC_WEN, 0.02, 2.0

    def rhs(t: float, s: np.ndarray) -> list[float]:
        current, y, z = s
        ydot, zdot = bouc_wen_rates(p, xdot * t, xdot, y, z, p.voltage(current))
        return [-p.eta * (current - i_cmd), ydot, zdot]

    times = np.arange(1, 13) * 1e-3
    ref = solve_ivp(rhs, (0.0, times[-1]), [0.0, 0.0, 0.0], method="Radau", t_eval=times, rtol=1e-10,
                    atol=1e-13)
    expected = [bouc_wen_force(p, xdot * t, xdot, y, z, p.voltage(i))
                for t, (i, y, z) in zip(times, ref.y.T, strict=True)]
    damper = MRDamper(p)
    forces = [damper.step(1e-3, xdot * t, xdot, i_cmd) for t in times]
    assert max(expected) > 500.0
    np.testing.assert_allclose(forces, expected, rtol=0.0, atol=1e-2)  # measured: 3e-3 N at most, as z saturates


@pytest.mark.parametrize("z0_over_bound, direction", [(-0.9, 1.0), (0.3, 1.0), (0.9, -1.0), (-0.2, -1.0), (1.0, 1.0)])
def test_bouc_wen_z_along_w_solves_the_hysteresis_law(z0_over_bound: float, direction: float) -> None:
    # Reference: dz/dw = A - gamma sgn(dw) z |z| - beta z^2 (eq. 7 over dw/dt, n = 2) by Radau, over 80 um of w,
    # which takes z against the motion through 0 to its bound where it starts against it.
    p = BOUC_WEN
    z0, w0 = z0_over_bound * p.z_bound, 1e-3
    along = bouc_wen_z_along(w0, z0, direction, p.a, p.z_bound)
    assert along(w0) == pytest.approx(z0, abs=1e-15)
    ws = w0 + direction * np.linspace(0.0, 8e-5, 41)

    def rhs(w: float, z: np.ndarray) -> list[float]:
        return [p.a - p.gamma * direction * z[0] * abs(z[0]) - p.beta * z[0] ** 2]

    ref = solve_ivp(rhs, (ws[0], ws[-1]), [z0], method="Radau", t_eval=ws, rtol=1e-12, atol=1e-15).y[0]
    np.testing.assert_allclose([along(w) for w in ws], ref, rtol=0.0, atol=1e-12 * p.z_bound / 1e-3)
    assert abs(along(ws[-1])) <= p.z_bound


def test_bouc_wen_closed_form_path_agrees_with_the_general_integration() -> None:
    # beta a hair below gamma takes the general (y, z) RK4; the shapes differ by 1e-12 relative, the forces
    # must agree to the closed-form path's accuracy along a random piston motion under a switching current.
    general = replace(BOUC_WEN, beta=BOUC_WEN.gamma * (1.0 - 1e-12), substep_factor=0.1)
    rng = np.random.default_rng(5)
    x, forces, substeps = 0.0, {True: [], False: []}, {}
    steps = [(v, i) for v, i in zip(rng.uniform(-0.3, 0.3, 300), rng.choice([0.0, 2.0], 300), strict=True)]
    for closed in (True, False):
        damper, x = MRDamper(BOUC_WEN if closed else general), 0.0
        for v, i in steps:
            x += v * 1e-3
            forces[closed].append(damper.step(1e-3, x, float(v), float(i)))
        substeps[closed] = damper.substeps
    assert max(map(abs, forces[False])) > 1000.0
    assert 300 <= substeps[True] < substeps[False] / 10  # the closed form ran, with far fewer sub-steps
    # measured: 0.10 N at most (7e-5 of the largest force), the general path within 2e-5 N of a 5x finer one
    np.testing.assert_allclose(forces[True], forces[False], rtol=0.0, atol=0.25)


def test_bouc_wen_closed_form_falls_back_where_w_turns(monkeypatch: pytest.MonkeyPatch) -> None:
    # A slow piston under a current switched every 5 ms: the pre-yield balance moves, and w turns inside
    # sub-steps, where the closed form hands over to the (y, z) equations; against a fine (y, z) run.
    import brhl_gym.mr_damper as mr_damper

    fallbacks = []
    rk4 = mr_damper.rk4_y_z
    monkeypatch.setattr(mr_damper, "rk4_y_z", lambda *args: fallbacks.append(args) or rk4(*args))
    general = replace(BOUC_WEN, beta=BOUC_WEN.gamma * (1.0 - 1e-12), substep_factor=0.02)
    forces = {}
    for name, params in (("closed", BOUC_WEN), ("reference", general)):
        damper, x, forces[name] = MRDamper(params), 0.0, []
        for k in range(300):
            x += 0.002 * 1e-3
            damper.step(1e-3, x, 0.002, 2.0 if (k // 5) % 2 == 0 else 0.0)
            forces[name].append(damper.model_force)
        if name == "closed":
            turns = len(fallbacks)
    assert turns >= 10  # measured: 60
    assert np.ptp(forces["reference"]) > 30.0
    np.testing.assert_allclose(forces["closed"], forces["reference"], rtol=0.0, atol=5e-3)  # measured: 7.6e-4 N


def test_bouc_wen_z_stays_within_its_bound() -> None:
    damper = MRDamper("bouc_wen")
    rng = np.random.default_rng(3)
    x = 0.0
    for v in rng.uniform(-0.5, 0.5, 200):
        x += v * 1e-3
        damper.step(1e-3, x, v, 2.0)
        assert abs(damper.z) <= BOUC_WEN.z_bound * (1.0 + 1e-9)


# --- coil lag --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("n_steps", [1, 7])
def test_coil_lag_time_constant_is_exact(model: str, n_steps: int) -> None:
    damper = MRDamper(model)
    i_max, eta = damper.params.i_max, damper.params.eta
    for _ in range(n_steps):
        damper.step(1.0 / eta / n_steps, 0.0, 0.05, i_max)
    assert damper.current == pytest.approx((1.0 - math.exp(-1.0)) * i_max, abs=1e-9)
    for _ in range(n_steps):  # a negative command is clipped to 0: pure decay
        damper.step(1.0 / eta / n_steps, 0.0, 0.05, -3.0)
    assert damper.current == pytest.approx((1.0 - math.exp(-1.0)) * math.exp(-1.0) * i_max, abs=1e-9)


def test_commands_above_i_max_are_clipped() -> None:
    damper = MRDamper(BinghamParams(i_max=1.5))
    currents = []
    for _ in range(30):
        damper.step(0.01, 0.0, 0.1, 10.0)
        currents.append(damper.current)
    assert max(currents) <= 1.5
    assert currents[-1] == pytest.approx(1.5 * (1.0 - math.exp(-190.0 * 0.3)), abs=1e-12)
    assert damper.force == pytest.approx(20.0 + 750.0 * damper.current + 30.0, rel=1e-12)


# --- passivity -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("params", [replace(BINGHAM, f0=60.0), BOUC_WEN], ids=["bingham_f0", "bouc_wen"])
def test_random_commands_and_motions_never_deliver_power(params: BinghamParams | BoucWenParams) -> None:
    rng = np.random.default_rng(20240611)
    dt, clipped, active = 1e-3, 0, 0
    for _ in range(4):
        amp, freq, phase = rng.uniform(0.002, 0.02), rng.uniform(0.5, 4.0), rng.uniform(0, 2 * math.pi)
        w = 2 * math.pi * freq
        damper = MRDamper(params)
        damper.reset(x=amp * math.sin(phase))
        energy, i_cmd = 0.0, 0.0
        for k in range(1, 400):
            if rng.random() < 0.05:
                i_cmd = rng.uniform(-0.5, 2.5)
            t = k * dt
            x, xdot = amp * math.sin(w * t + phase), amp * w * math.cos(w * t + phase)
            force = damper.step(dt, x, xdot, i_cmd)
            assert force * xdot >= 0.0
            if damper.model_force * xdot < 0.0:
                assert force == 0.0
                clipped += 1
            else:
                assert force == damper.model_force
                active += force != 0.0
            assert damper.dissipated_energy >= energy
            energy += force * xdot * dt
            assert damper.dissipated_energy == pytest.approx(energy, rel=1e-12, abs=1e-15)
    assert clipped > 0  # the limit was exercised
    assert active > clipped


def test_passive_force_elementwise() -> None:
    np.testing.assert_array_equal(passive_force([100.0, -100.0, 100.0, -5.0], [0.1, 0.1, 0.0, -0.2]),
                                  [100.0, 0.0, 100.0, -5.0])


def test_reset_restores_the_initial_state_and_runs_repeat() -> None:
    damper = MRDamper("bouc_wen")
    first = _run_constant_velocity(damper, -0.004, 0.2, 1.0, steps=25)
    assert damper.dissipated_energy > 0.0 and damper.current > 0.0
    damper.reset()
    assert (damper.current, damper.force, damper.model_force, damper.dissipated_energy, damper.z, damper.y) == (
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert _run_constant_velocity(damper, -0.004, 0.2, 1.0, steps=25) == first


# --- control helpers -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("desired", "measured", "expected"), [
    (500.0, 300.0, 2.0),     # same sign, desired larger: full current
    (300.0, 500.0, 0.0),     # same sign, damper already larger
    (-500.0, -300.0, 2.0),
    (-300.0, -500.0, 0.0),
    (500.0, -300.0, 0.0),    # opposite signs
    (-500.0, 300.0, 0.0),
    (400.0, 400.0, 0.0),     # equal
    (500.0, 0.0, 0.0),       # no measured force: H(0) = 0
    (0.0, 300.0, 0.0),
])
def test_clipped_optimal_truth_table(desired: float, measured: float, expected: float) -> None:
    assert clipped_optimal(desired, measured, 2.0) == expected


def test_clipped_optimal_on_arrays() -> None:
    np.testing.assert_array_equal(clipped_optimal([500.0, 300.0, -500.0], [300.0, 500.0, -300.0], 1.5),
                                  [1.5, 0.0, 1.5])


def test_bingham_current_for_inverts_the_bingham_force() -> None:
    for xdot, desired in [(0.1, 800.0), (-0.2, -1200.0), (0.3, 1000.0)]:
        current = bingham_current_for(BINGHAM, desired, xdot)
        assert 0.0 < current < BINGHAM.i_max
        assert bingham_force(BINGHAM, xdot, current) == pytest.approx(desired, rel=1e-12)
    assert bingham_current_for(BINGHAM, 0.1 * 750.0 + 20.0 + 30.0, 0.1) == pytest.approx(0.1)
    assert bingham_current_for(BINGHAM, 5000.0, 0.1) == BINGHAM.i_max   # beyond reach: saturate
    assert bingham_current_for(BINGHAM, 40.0, 0.1) == 0.0               # below the off-state 50 N
    assert bingham_current_for(BINGHAM, -800.0, 0.1) == 0.0             # would need power
    assert bingham_current_for(BINGHAM, 800.0, 0.0) == 0.0              # at rest
    assert bingham_current_for(replace(BINGHAM, f_c1=0.0), 800.0, 0.1) == 0.0
    # An offset can make the affine inverse positive for a force that needs power: still 0.
    assert bingham_current_for(replace(BINGHAM, f0=-100.0), -30.0, 0.1) == 0.0
    assert bingham_current_for(replace(BINGHAM, f0=-100.0), 30.0, 0.1) == pytest.approx(80.0 / 750.0)
    np.testing.assert_allclose(bingham_current_for(BINGHAM, [800.0, -800.0], [0.1, -0.1]),
                               [(800.0 - 50.0) / 750.0] * 2, rtol=1e-12)


# --- argument errors -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "name"), [
    (dict(dt=-1e-3), "dt"), (dict(dt=0.0), "dt"), (dict(dt=math.inf), "dt"),
    (dict(x=math.nan), "x"), (dict(xdot=math.inf), "xdot"), (dict(xdot="fast"), "xdot"),
    (dict(i_cmd=math.nan), "i_cmd"),
])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_step_rejects_bad_arguments(model: str, kwargs: dict, name: str) -> None:
    args = dict(dt=1e-3, x=0.0, xdot=0.1, i_cmd=1.0) | kwargs
    with pytest.raises(ArgumentError, match=rf"^{name} must be"):
        MRDamper(model).step(**args)


def test_unknown_model_lists_the_valid_names() -> None:
    with pytest.raises(ArgumentError, match=r"model must be one of 'bingham', 'bouc_wen'.*got 'spencer'"):
        MRDamper("spencer")
    with pytest.raises(ArgumentError, match="model"):
        MRDamper(3.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(("make", "name"), [
    (lambda: BinghamParams(i_max=-1.0), "i_max"),
    (lambda: BoucWenParams(i_max=0.0), "i_max"),
    (lambda: BinghamParams(eta=0.0), "eta"),
    (lambda: BinghamParams(c0=-1.0), "c0"),
    (lambda: BinghamParams(f0=math.nan), "f0"),
    (lambda: BoucWenParams(c1a=0.0), "c1a"),
    (lambda: BoucWenParams(beta=400.0e4), "beta"),
    (lambda: BoucWenParams(n=0.5), "n"),
    (lambda: BoucWenParams(substep_factor=3.0), "substep_factor"),
])
def test_parameters_are_validated(make, name: str) -> None:
    with pytest.raises(ArgumentError, match=rf"^{name} must be"):
        make()


def test_helpers_reject_bad_arguments() -> None:
    with pytest.raises(ArgumentError, match="^i_max must be"):
        clipped_optimal(100.0, 50.0, -1.0)
    with pytest.raises(ArgumentError, match="^desired_force must be"):
        clipped_optimal(math.nan, 50.0, 1.0)
    with pytest.raises(ArgumentError, match="^damper_force must be"):
        clipped_optimal(100.0, [50.0, math.inf], 1.0)
    with pytest.raises(ArgumentError, match="^desired_force must be"):
        bingham_current_for(BINGHAM, "a lot", 0.1)
    with pytest.raises(ArgumentError, match="^xdot must be"):
        bingham_current_for(BINGHAM, 100.0, math.nan)
    with pytest.raises(ArgumentError, match="^x must be"):
        MRDamper().reset(x=math.nan)
