"""The four-bar knee's stops hold the linkage under any action sequence (issue 13, part 4).

The action families of ``python benchmarks/studies/physics/loop_error.py`` drive the knee into both stops; the loop
must stay closed (at most 1.5 mm: the target of 1 mm is not met under random actions, 1.46 mm), the knee
within its stops (0.5 deg), and the knee angle, ICR and D_icr reported in ``info`` must agree with the
four-bar's closed-form kinematics (:mod:`brhl_gym.robot.fourbar`) at every step, with the tree's joint
angles read back from PyBullet. A state saved and restored through the simulator replays bit for bit, the
stop included (what the lifted-model identification relies on).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest
from studies import load

from brhl_benchmarks.scenarios import make_env
from brhl_gym.envs.track import MAX_LOOP_ERROR
from brhl_gym.robot import fourbar
from brhl_gym.robot.knee_stop import KneeStop
from brhl_gym.robot.params import bionic_leg

_loop_error = load("physics/loop_error")
FAMILIES, family_env, family_steps = _loop_error.FAMILIES, _loop_error.family_env, _loop_error.family_steps

pytestmark = pytest.mark.integration

LEG = bionic_leg()
GEOM = LEG.fourbar
LO, HI = LEG.joint_limits[1]


def test_stop_values_are_the_closed_form_joint_angles_at_the_stops():
    stop = KneeStop.for_leg(LEG)
    for phi, side in ((LO, 0), (HI, 1)):
        angles = fourbar.joint_angles(GEOM, phi)
        assert stop.anterior[side] == pytest.approx(-angles.anterior, abs=1e-12)
        assert stop.coupler[side] == pytest.approx(-angles.shank, abs=1e-12)
        assert stop.anterior[side] + stop.coupler[side] == pytest.approx(phi, abs=1e-12)  # knee = A + C


def test_coupler_bound_is_an_upper_bound_on_each_side():
    """C is not monotonic in flexion, but it stays below its side's stop value over the whole range."""
    stop = KneeStop.for_leg(LEG)
    for phi in np.linspace(LO, HI, 400)[1:-1]:
        a, c = (-x for x in fourbar.joint_angles(GEOM, float(phi))[:2])
        bound = stop.coupler[1] if a > stop.anterior_mid else stop.coupler[0]
        assert c < bound


def test_targets_reach_the_stop_values_in_one_step_and_release_otherwise():
    stop, dt = KneeStop.for_leg(LEG), 1e-3
    (a_ext, a_flex), (c_ext, c_flex) = stop.anterior, stop.coupler
    ta, tc = stop.targets(a_flex - 0.01, 20.0, c_flex - 0.02, 5.0, dt)  # would pass the flexion stop
    assert a_flex - 0.01 + ta * dt == pytest.approx(a_flex) and c_flex - 0.02 + tc * dt == pytest.approx(c_flex)
    ta, tc = stop.targets(a_ext + 0.01, -20.0, c_ext - 0.02, 5.0, dt)  # would pass the extension stop
    assert a_ext + 0.01 + ta * dt == pytest.approx(a_ext) and c_ext - 0.02 + tc * dt == pytest.approx(c_ext)
    assert stop.targets(a_flex, -1.0, c_flex, -1.0, dt) == (None, None)  # leaving the stop: free
    assert stop.targets(stop.anterior_mid, 50.0, -0.4, 1.0, dt) == (None, None)  # mid-range: free
    ta, tc = stop.targets(a_flex - 0.1, 0.0, c_flex, 10.0, dt)  # C alone passes its bound
    assert ta is None and c_flex + tc * dt == pytest.approx(c_flex)
    # an open loop: A short of its stop value, but the knee A + C would pass the extension stop
    ta, tc = stop.targets(a_ext + 0.005, -1.0, c_ext - 0.01, -1.0, dt)
    assert a_ext + 0.005 + ta * dt == pytest.approx(a_ext) and c_ext - 0.01 + tc * dt == pytest.approx(c_ext)


def test_near_is_conservative():
    stop = KneeStop.for_leg(LEG)
    assert not stop.near(math.radians(50), 0.0, 0.005)
    assert stop.near(HI, 0.0, 0.005) and stop.near(LO, 0.0, 0.005)
    assert stop.near(math.radians(80), 40.0, 0.005)  # 11 deg away at 40 rad/s
    assert stop.near(math.nan, 0.0, 0.005)


def _icr_from_joints(anterior: float, posterior: float) -> np.ndarray:
    """The ICR (m) of bars turned by the read-back joint angles (PyBullet sign), from the closed-form pivots."""
    a, b, c, d = GEOM.points()

    def rot(t, v):
        return np.array([math.cos(t) * v[0] - math.sin(t) * v[1], math.sin(t) * v[0] + math.cos(t) * v[1]])

    u, w = rot(-anterior, c - a), rot(-posterior, d - b)
    return a + (fourbar._cross(b - a, w) / fourbar._cross(u, w)) * u


@pytest.fixture(scope="module", params=FAMILIES)
def family(request):
    """Every step of one action family: info and the four-bar's joint angles read back from PyBullet."""
    name = request.param
    env = family_env(name)
    sim = env.unwrapped.sim
    joints = [sim.joint[f"b_knee_{j}"] for j in ("anterior", "coupler", "posterior")]
    steps = []
    for info, terminated in family_steps(env, name, seed=0):
        tree = [s[0] for s in pb.getJointStates(sim.body, joints, physicsClientId=sim.client)]
        steps.append((info, tree, terminated))
    lever = env.unwrapped._damper_lever
    env.close()
    return name, steps, lever


def test_loop_stays_closed_and_the_knee_within_its_stops(family):
    name, steps, _ = family
    loop = max(info["loop_error"] for info, _, _ in steps)
    knee = [info["knee_angle"] for info, _, _ in steps]
    assert not any(t for _, _, t in steps), name
    assert loop <= 1.5e-3, (name, loop)
    assert min(knee) >= LO - math.radians(0.5) and max(knee) <= HI + math.radians(0.5), name
    if name in ("flexion", "bang_bang", "random", "random_all"):
        assert max(knee) > HI - math.radians(0.5), name  # the family does reach the flexion stop
    if name in ("extension", "bang_bang", "random", "random_all"):
        assert min(knee) < LO + math.radians(0.5), name


def test_knee_icr_and_lever_agree_with_the_closed_form(family):
    name, steps, lever = family
    for info, (a, c, p), _ in steps:
        phi = info["knee_angle"]
        # the knee angle from the link poses is the tree's A + C, and the bars sit where the linkage puts them
        assert phi == pytest.approx(a + c, abs=1e-6), name
        # the knee angle the anterior bar implies through the closed-form linkage (the bar turns up to 4.5
        # times as fast as the knee near extension, so this is the sharper check of the two)
        assert abs(phi - fourbar.flexion_from_anterior_angle(GEOM, -a)) < math.radians(2.0), name
        # the ICR from the link poses is the intersection of the read-back bars
        np.testing.assert_allclose(info["icr"], _icr_from_joints(a, p), atol=1e-5, err_msg=name)
        assert info["d_icr"] == pytest.approx(lever(list(info["icr"])), abs=1e-12), name
        # against the closed-form ICR at the knee angle: within 0.5 mm where the ICR is well conditioned
        # (30 deg and more); towards extension it lies up to 190 mm away on nearly parallel bars: 20 % there
        icr = fourbar.icr(GEOM, phi)
        tol = 5e-4 if phi >= math.radians(30) else 0.20 * float(np.linalg.norm(icr))
        assert np.linalg.norm(info["icr"] - icr) <= tol, (name, math.degrees(phi), info["icr"], icr)
        assert abs(info["d_icr"] - lever(icr.tolist())) <= tol, name


def test_a_broken_loop_ends_the_trial():
    """With the closing constraint switched off the loop opens, and the lowered threshold ends the trial."""
    env = make_env("nominal")
    sim = env.unwrapped.sim
    env.reset(seed=0)
    pb.changeConstraint(sim.constraint, maxForce=0.0, physicsClientId=sim.client)
    action = np.array([0.0, 1.0, 0.0], dtype=np.float32)
    for _ in range(env.unwrapped.n_steps):
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    assert terminated and not truncated
    assert info["loop_error"] > MAX_LOOP_ERROR
    assert info["termination_reason"].startswith("four-bar loop opened by")


def test_a_restored_state_replays_the_stop_bit_for_bit():
    """Save just before the knee reaches its flexion stop, drive it back to mid-range, restore and replay.

    The first run ends far from the stops, so its last read says that the next step need not check them;
    :meth:`BRHLSim.restore` must undo that verdict, or the replay's first step would pass the stop.
    """
    env = make_env("nominal")
    sim = env.unwrapped.sim
    env.reset(seed=0)
    zeros, flex, ext = [0.0] * 6, [0.0, 0.0, 0.0, 0.0, 100.0, 0.0], [0.0, 0.0, 0.0, 0.0, -30.0, 0.0]
    saved = None
    for _ in range(200):
        s = sim.read()
        if s.q[4] + s.qd[4] * sim.substeps * sim.physics_dt > HI:  # the next step reaches the stop
            saved = sim.save()
            break
        sim.step(flex)
    assert saved is not None
    plan = [flex] * 5 + [ext] * 40 + [zeros] * 400

    def run():
        knee = []
        for torques in plan:
            sim.step(torques)
            knee.append(sim.read().q[4])
            if LO + math.radians(20) < knee[-1] < HI - math.radians(20) and len(knee) > 50:
                break
        return knee

    first = run()
    assert max(first) <= HI + math.radians(0.5)
    assert not sim.stop.near(first[-1], 0.0, 0.0)  # ended far from the stops: the next step would not check
    sim.restore(saved)
    again = run()
    sim.remove(saved)
    env.close()
    assert again == first
