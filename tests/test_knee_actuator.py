"""The bionic knee driven by the MR damper: the torque map by hand, passivity read back from PyBullet,
the environment's options and info."""

from __future__ import annotations

import math

import numpy as np
import pytest
from studies import load

from brhl_gym.errors import ArgumentError
from brhl_gym.knee_actuator import DamperKnee, DriveRatio, piston_length
from brhl_gym.mr_damper import BinghamParams
from brhl_gym.robot import fourbar
from brhl_gym.robot.params import BRHLParams

pytestmark = pytest.mark.unit

DT = 0.001
GEOMETRY = BRHLParams().bionic.fourbar


def _knee(model: str = "bingham") -> DamperKnee:
    return DamperKnee(GEOMETRY, model, DT)


def test_desired_force_is_the_drive_torque_through_ratio_and_lever() -> None:
    knee = _knee()
    phi, lever, t2 = 0.4, 0.08, 15.0
    knee.begin_step(phi, lever, t2)
    r = -fourbar.joint_rates(GEOMETRY, phi, 1.0).anterior
    assert knee.desired_force == pytest.approx(t2 * r / lever, rel=1e-5)  # r from a 0.1 deg table


@pytest.mark.parametrize("t2", [-20.0, 20.0])
def test_a_dissipative_request_is_met_once_the_coil_has_settled(t2: float) -> None:
    """At a constant joint rate that the request opposes, the Bingham inverse gives the requested T2."""
    knee = _knee()
    phi, lever = 0.4, 0.08
    r = -fourbar.joint_rates(GEOMETRY, phi, 1.0).anterior
    rate = -math.copysign(2.0, t2)  # the drive joint turns against the requested torque
    knee.begin_step(phi, lever, t2)
    for _ in range(60):  # 60 ms, eleven time constants of the coil
        out = knee.substep(rate)
    xdot = -lever * rate / r
    p = BinghamParams()
    assert knee.desired_force * xdot > 0  # dissipative, so the driver may serve it
    current = ((knee.desired_force - p.c0 * xdot) * math.copysign(1.0, xdot) - p.f_c0) / p.f_c1
    assert 0 < current < p.i_max
    assert knee.damper.current == pytest.approx(current, rel=1e-4)
    assert out == pytest.approx(t2, rel=1e-4)


def test_a_request_that_needs_power_gets_no_current() -> None:
    """The same torque with the joint turning along it: current 0, only the damper's residual resistance."""
    knee = _knee()
    phi, lever, t2, rate = 0.4, 0.08, 20.0, 2.0
    r = -fourbar.joint_rates(GEOMETRY, phi, 1.0).anterior
    knee.begin_step(phi, lever, t2)
    for _ in range(30):
        out = knee.substep(rate)
    assert knee.damper.current == 0.0
    xdot = -lever * rate / r
    p = BinghamParams()
    residual = (p.f_c0 * math.copysign(1.0, xdot) + p.c0 * xdot) * lever / r  # zero-current Bingham force as T2
    assert out == pytest.approx(residual, rel=1e-5) and out * rate < 0  # it still resists the motion


def test_work_is_the_applied_torque_times_the_mean_rate() -> None:
    knee = _knee()
    knee.begin_step(0.3, 0.1, 10.0)
    knee.substep(-1.0)
    knee.applied(4.0, -3.0)
    knee.substep(2.0)
    knee.applied(-3.0, 1.0)
    assert knee.work == pytest.approx((4.0 * -2.0 + -3.0 * 1.5) * DT, rel=1e-12)
    assert knee.mean_torque == pytest.approx(0.5)
    assert knee.dissipated_energy == -knee.work
    knee.reset()
    assert knee.work == 0.0 and knee.damper.current == 0.0 and knee.x == 0.0


def test_unknown_damper_model_is_refused() -> None:
    with pytest.raises(ArgumentError, match="damper_model"):
        DamperKnee(GEOMETRY, "magic", DT)


# -- in the environment -------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["bingham", "bouc_wen"])
def test_the_damper_never_delivers_power_to_the_knee(make_env, model: str) -> None:
    """Random commands over two trials: the work read back from PyBullet is never positive beyond integration
    error. Any step's positive work stays below 0.1 % of a trial's dissipated energy and all of it below 1 %;
    the dissipated energy only grows (up to the same error)."""
    env = make_env(knee_actuator="mr_damper", damper_model=model)
    rng = np.random.default_rng(7)
    power, energy = [], []
    env.reset(seed=0)
    for k in range(2):
        if k:
            env.reset()
        for _ in range(env.unwrapped.n_steps):
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
            power.append(info["knee_power"])
            energy.append(info["damper_energy"])
            assert 0 <= info["damper_current"] <= 2.0
            if terminated or truncated:
                break
    work = np.array(power).reshape(2, -1) * env.unwrapped.control_dt  # J per step
    e = np.array(energy).reshape(2, -1)
    dissipated = e[:, -1]
    assert dissipated.min() > 1.0 and work.min() < -0.05  # it works: joules are dissipated
    positive = np.maximum(work, 0.0)
    assert np.all(positive.max(axis=1) <= 1e-3 * dissipated), positive.max(axis=1)
    assert np.all(positive.sum(axis=1) <= 1e-2 * dissipated), positive.sum(axis=1)
    np.testing.assert_allclose(e[:, -1], -work.sum(axis=1), rtol=1e-9)  # the energy is the work, accumulated
    assert np.all(np.diff(e, axis=1) >= -1e-3 * dissipated[:, None])


def test_damper_torque_and_force_are_related_by_the_lever(make_env) -> None:
    env = make_env(knee_actuator="mr_damper")
    env.reset(seed=0)
    u = env.unwrapped
    for _ in range(40):
        state = u._state
        _, _, _, _, info = env.step(np.array([0.0, -0.8, 0.0], np.float32))
        r = -fourbar.joint_rates(GEOMETRY, state.q[4], 1.0).anterior
        lever = u._damper_lever(state.icr)  # the lever of the step's start
        assert info["damper_force"] == pytest.approx(info["torque"][4] * r / lever, rel=1e-5)


def test_ideal_knee_has_no_damper_and_no_damper_info(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(3, np.float32))
    assert env.unwrapped.knee is None
    assert not {"damper_current", "damper_energy", "knee_power"} & set(info)


def test_the_damper_costs_tracking_accuracy(make_env) -> None:
    """Computed torque asks for power the damper cannot give: its error grows several-fold."""
    from brhl_baselines.contract import evaluate
    from brhl_baselines.feedback import ComputedTorqueController

    rms = {}
    for actuator in ("ideal", "mr_damper"):
        env = make_env(knee_actuator=actuator)
        rms[actuator] = evaluate(ComputedTorqueController.for_env(env), env, 1, seed=0)[0].rms_deg
    assert rms["ideal"] < 2.0 and rms["mr_damper"] > 3 * rms["ideal"], rms


@pytest.mark.parametrize("kwargs, field", [
    ({"knee_actuator": "hydraulic"}, "knee_actuator"),
    ({"knee_actuator": "mr_damper", "damper_model": "spring"}, "damper_model"),
    ({"damper_model": None}, "damper_model"),
])
def test_bad_actuator_arguments_are_refused(make_env, kwargs, field) -> None:
    with pytest.raises(ArgumentError, match=field):
        make_env(**kwargs)


def test_damper_runs_are_deterministic_and_repeat_per_trial(make_env) -> None:
    """Same seed and actions: identical trials; every trial restarts the damper (no current, no energy)."""
    actions = np.random.default_rng(3).uniform(-1, 1, (160, 3)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = make_env(knee_actuator="mr_damper", damper_model="bouc_wen")
        obs_seen = []
        env.reset(seed=5)
        for k in range(2):
            if k:
                env.reset()
            for a in actions:
                obs, *_, info = env.step(a)
                obs_seen.append(obs)
        runs.append(np.array(obs_seen))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0][:160], runs[0][160:])  # no disturbance: each trial the same


def test_drive_ratio_table_matches_the_linkage() -> None:
    from brhl_gym.knee_actuator import DriveRatio

    ratio = DriveRatio(GEOMETRY)
    for deg in (-5.0, -2.6, 0.0, 7.3, 30.0, 64.9, 100.0):
        phi = math.radians(deg)
        assert ratio(phi) == pytest.approx(-fourbar.joint_rates(GEOMETRY, phi, 1.0).anterior, rel=1e-5)


def test_a_lever_of_zero_transmits_nothing() -> None:
    knee = _knee()
    for lever in (0.0, math.nan):
        knee.begin_step(0.3, lever, 50.0)
        assert knee.desired_force == 0.0 and knee.substep(2.0) == 0.0


# -- the signs, from the geometry ---------------------------------------------------------------------
MOUNTS = BRHLParams().bionic.damper_axis


@pytest.mark.parametrize(("deg", "length_mm"), [(0.0, 450.0), (30.0, 368.0), (60.0, 269.9), (90.0, 159.9)])
def test_piston_length_is_the_mounts_distance(deg: float, length_mm: float) -> None:
    """At extension both mounts lie on the vertical x = -110 mm, 450 mm apart; flexion brings them closer."""
    assert piston_length(GEOMETRY, MOUNTS, math.radians(deg)) * 1e3 == pytest.approx(length_mm, abs=0.05)


def _sweep(make_env, start_deg: float, end_deg: float) -> tuple[list[float], list[float], list[float]]:
    """Drive the knee from ``start_deg`` to ``end_deg`` at 1 rad/s through a DamperKnee (no request), the
    lever from the env's piston axis: the knee angles (rad), the knee's x and the mounts' distance (m)."""
    u = make_env(knee_actuator="mr_damper").unwrapped
    knee, sign = _knee(), math.copysign(1.0, end_deg - start_deg)
    phi, phis, xs = math.radians(start_deg), [], []
    for _ in range(round(abs(math.radians(end_deg - start_deg)) / DT)):
        if len(phis) % 5 == 0:  # a control step of five physics steps
            knee.begin_step(phi, u._damper_lever(list(fourbar.icr(GEOMETRY, phi))), 0.0)
        knee.substep(knee.ratio(phi) * sign)  # the drive joint's rate at a flexion rate of +-1 rad/s
        phi += sign * DT
        phis.append(phi)
        xs.append(knee.x)
    return phis, xs, [piston_length(GEOMETRY, MOUNTS, p) for p in phis]


@pytest.mark.parametrize(("start_deg", "end_deg"), [(-5.0, 100.0), (100.0, -5.0)])
def test_the_piston_displacement_follows_the_mounts_distance(make_env, start_deg: float, end_deg: float) -> None:
    """Over the knee's range, in flexion and in extension, x moves the way the mounts' distance does: it
    falls in flexion. Near extension, where the axis fixed in the thigh is the line through the mounts, at
    the same rate; further on the fixed axis's lever is shorter than the moving line's (x travels 160 mm
    from 0 to 90 deg, the mounts 290 mm)."""
    phis, xs, lengths = _sweep(make_env, start_deg, end_deg)
    dx, dl = np.diff(xs), np.diff(lengths)
    assert np.all(np.sign(dx) == np.sign(dl)), np.degrees(np.array(phis[1:]))[np.sign(dx) != np.sign(dl)]
    assert np.all(np.sign(dl) == (-1.0 if end_deg > start_deg else 1.0))
    i = int(np.argmin(np.abs(np.array(phis[1:]))))  # at extension
    assert dx[i] == pytest.approx(dl[i], rel=0.05)  # the lever is held over each 5 ms (0.3 deg) step


def test_the_drive_ratio_is_pybullets_drive_rate_per_flexion_rate(make_env) -> None:
    """r, read back from PyBullet while the knee flexes from 16 to 81 deg: the drive joint's rate over the
    knee's flexion rate, positive (within 3 %: the loop is closed by a soft constraint)."""
    import pybullet as pb

    env = make_env()
    env.reset(seed=0)
    u = env.unwrapped
    sim, ratio = u.sim, DriveRatio(GEOMETRY)
    for _ in range(20):
        env.step(np.array([0.0, 0.2, 0.0], np.float32))
        state = u._state
        drive = pb.getJointState(sim.body, sim.joint["b_knee_anterior"], physicsClientId=sim.client)[1]
        assert state.qd[4] > 1.0 and ratio(state.q[4]) > 0
        assert drive / state.qd[4] == pytest.approx(ratio(state.q[4]), rel=0.03)


@pytest.mark.parametrize("model", ["bingham", "bouc_wen"])
@pytest.mark.parametrize("phi_dot", [1.0, -1.0])
def test_each_model_resists_the_piston_both_ways(model: str, phi_dot: float) -> None:
    """Flexion compresses the piston and extension extends it; the damper's force opposes the piston's
    velocity and its drive torque the drive joint's rate. Beyond that, Bouc-Wen's accumulator term
    k1 (x - x0) is negative (x < x0): it pushes the piston out, that is, the knee towards extension."""
    knee, phi, lever = _knee(model), 0.4, 0.08
    rate = knee.ratio(phi) * phi_dot
    knee.begin_step(phi, lever, -20.0 * phi_dot)  # a request against the motion
    for _ in range(60):
        out = knee.substep(rate)
    xdot = -lever * phi_dot
    assert math.copysign(1.0, knee.x) == math.copysign(1.0, xdot) == -phi_dot
    damper = knee.damper
    assert damper.current > 0.1 and damper.force * xdot > 0 and out * rate < 0
    if model == "bouc_wen":
        p = damper.params
        accumulator = p.k1 * (knee.x - p.x0)
        assert accumulator < 0 and (damper.model_force - accumulator) * xdot > 0


def test_the_drive_ratio_of_a_nan_angle_is_nan_not_an_error(params) -> None:
    """A blown-up state reaches the ratio before the environment ends the trial."""
    import math

    from brhl_gym.knee_actuator import DriveRatio

    ratio = DriveRatio(params.bionic.fourbar)
    assert math.isnan(ratio(math.nan)) and math.isfinite(ratio(0.3))


# -- the brake: the velocity motor only where one step of the damper could stop the joint ----------------------
def test_an_unknown_brake_is_refused() -> None:
    with pytest.raises(ArgumentError, match="brake"):
        DamperKnee(GEOMETRY, "bingham", DT, brake="spring")


def test_the_knee_inverse_inertia_read_back_from_pybullet_stays_under_the_bound(make_env) -> None:
    """The hybrid brake's premise: a drive torque impulse changes the knee's rate by at most the bound's
    share, at states along a tracking trial (measured from saved states, one physics step each)."""
    knee_inverse_inertia = load("physics/damper_brake").knee_inverse_inertia
    from brhl_gym.knee_actuator import KNEE_INVERSE_INERTIA_BOUND

    values = knee_inverse_inertia(make_env(), "random", every=8)
    assert len(values) >= 15
    assert min(values) > 0.5  # a real response, in the right direction
    assert max(values) < KNEE_INVERSE_INERTIA_BOUND / 1.5


def test_the_hybrid_brake_moves_the_knee_as_the_motor_does(make_env) -> None:
    """The explicit steps of ``"hybrid"`` brake as the motor would have: the same tracking trial ends within
    a small fraction of its error, with a large share of the physics steps taken without the motor."""
    count_explicit = load("physics/damper_brake").count_explicit
    make = load("common").make_knee_env
    tracking_trials = load("common").tracking_trials

    knees, counts = {}, {}
    for brake in ("motor", "hybrid"):
        env = make("bingham", brake)
        counts[brake] = count_explicit(env.unwrapped.knee)
        knees[brake] = np.array([info["knee_angle"] for info, _ in tracking_trials(env)])
        env.close()
    assert counts["motor"][0] == 0 and counts["hybrid"][0] > 0.3 * counts["hybrid"][1]
    assert np.max(np.abs(knees["hybrid"] - knees["motor"])) < math.radians(0.05)  # measured: 0.006 deg
    assert not np.array_equal(knees["hybrid"], knees["motor"])  # two formulations, not one
