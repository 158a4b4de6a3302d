"""The simulator's public read-out and its one substep loop (issue 28, item 4).

The read-out (:attr:`BRHLSim.read_joints`, :attr:`BRHLSim.read_links`, :attr:`BRHLSim.torque_joints`) must
name the joints and links PyBullet reports under the model's names and be what :meth:`BRHLSim.read` and
:meth:`BRHLSim.step` use. The substep loop must send the ideal knee's step without any joint-state query,
and the damper's brake (:class:`brhl_gym.sim.DriveBrake`) must report to the actuator the torque it sent.
"""

from __future__ import annotations

import contextlib
import math
from unittest import mock

import pybullet as pb
import pytest

from brhl_gym.knee_actuator import DamperKnee
from brhl_gym.rig import BoomRig
from brhl_gym.robot.params import BRHLParams
from brhl_gym.sim import ACTUATED, BRHLSim

pytestmark = pytest.mark.unit

READ_JOINT_NAMES = ("a_hip", "a_knee", "a_ankle", "b_hip", "b_ankle", "b_knee_anterior", "b_knee_coupler")
READ_LINK_NAMES = ("b_thigh", "b_anterior_bar", "b_posterior_bar", "b_shank")
LOGGED = ("getJointState", "getJointStates", "getLinkStates", "setJointMotorControl2",
          "setJointMotorControlArray", "stepSimulation")
TORQUES = [3.0, -2.0, 1.0, -4.0, 0.5, 2.0]
# a pose in the middle of the knee's range, far from its stops (rad, rad/s)
Q = [0.3, 0.4, -0.1, 0.2, 0.6, 0.05]


@pytest.fixture
def sim():
    s = BRHLSim(BRHLParams())
    yield s
    s.close()


def _names(sim: BRHLSim, indices, field: int) -> tuple[str, ...]:
    """PyBullet's own names (field 1: joint, 12: link) of ``indices``."""
    return tuple(pb.getJointInfo(sim.body, j, physicsClientId=sim.client)[field].decode() for j in indices)


@contextlib.contextmanager
def logged_calls():
    """Record the names of the PyBullet functions of :data:`LOGGED` called inside the block, with their kwargs."""
    calls: list[tuple[str, dict]] = []
    patches = []
    for name in LOGGED:
        original = getattr(pb, name)

        def logged(*args, _name=name, _original=original, **kwargs):
            calls.append((_name, {k: list(v) if isinstance(v, list) else v for k, v in kwargs.items()}))
            return _original(*args, **kwargs)

        patches.append(mock.patch.object(pb, name, logged))
    with contextlib.ExitStack() as stack:
        for p in patches:
            stack.enter_context(p)
        yield calls


def _place(sim: BRHLSim, knee_rate: float = 0.0) -> None:
    """Put both legs at :data:`Q` with the bionic knee turning at ``knee_rate`` and read the state once."""
    qd = [0.0, 0.0, 0.0, 0.0, knee_rate, 0.0]
    sim.reset_state(Q, qd, None if sim.ground is None else (0.0, 0.9, 0.0, 0.0))
    sim.read()


@pytest.mark.parametrize("rig", [None, BoomRig()], ids=["track", "walk"])
def test_read_out_names_the_model_joints_and_links(rig):
    s = BRHLSim(BRHLParams(), rig=rig)
    try:
        assert _names(s, s.read_joints, 1) == READ_JOINT_NAMES
        assert _names(s, s.read_links, 12) == READ_LINK_NAMES
        torque_names = ACTUATED + (() if rig is None else ("boom_z",))
        assert _names(s, s.torque_joints, 1) == torque_names
        assert all(isinstance(v, tuple) for v in (s.read_joints, s.read_links, s.torque_joints))
    finally:
        s.close()


def test_read_out_is_read_only(sim):
    for name in ("read_joints", "read_links", "torque_joints"):
        with pytest.raises(AttributeError):
            setattr(sim, name, ())
    assert len(set(sim.read_joints)) == len(READ_JOINT_NAMES) and len(set(sim.read_links)) == len(READ_LINK_NAMES)


def test_read_queries_exactly_the_read_out(sim):
    """What one read sends PyBullet is the read-out; a raw query with it gives read's angles and rates."""
    _place(sim, knee_rate=1.5)
    sim.step(TORQUES)
    with logged_calls() as calls:
        state = sim.read()
    assert [name for name, _ in calls] == ["getJointStates", "getLinkStates"]
    raw = pb.getJointStates(sim.body, sim.read_joints, physicsClientId=sim.client)
    # a_hip, a_knee, a_ankle, b_hip are q[0:4]; b_ankle is q[5]
    for k, i in enumerate((0, 1, 2, 3, 5)):
        assert state.q[i] == raw[k][0] and state.qd[i] == raw[k][1]
    # the bionic knee is the relative thigh-to-shank pitch of the read-out's first and last links
    thigh, *_, shank = pb.getLinkStates(sim.body, sim.read_links, computeLinkVelocity=1,
                                        computeForwardKinematics=1, physicsClientId=sim.client)
    pitch = [2.0 * math.atan2(o[1], o[3]) for o in (thigh[5], shank[5])]
    assert state.q[4] == pitch[1] - pitch[0]
    assert state.qd[4] == shank[7][1] - thigh[7][1]
    # the drive and coupler joints (the stop's) sum to the knee's flexion
    assert raw[5][0] + raw[6][0] == pytest.approx(state.q[4], abs=1e-6)


@pytest.mark.parametrize("rig", [None, BoomRig()], ids=["track", "walk"])
def test_ideal_step_queries_no_joint_state(rig):
    """Far from the stops, the ideal knee's step is one torque command and one physics step per substep."""
    s = BRHLSim(BRHLParams(), rig=rig)
    try:
        _place(s)
        with logged_calls() as calls:
            s.step(TORQUES)
        assert [name for name, _ in calls] == ["setJointMotorControlArray", "stepSimulation"] * s.substeps
        sent = TORQUES + ([] if rig is None else [s.ground.support_force])
        assert all(kw["forces"] == sent for name, kw in calls if name == "setJointMotorControlArray")
    finally:
        s.close()


def test_damper_step_reads_the_drive_joint_once_per_substep(sim):
    """The damper's brake reads the drive joint after every physics step, and before the first without a read."""
    knee = DamperKnee(sim.params.bionic.fourbar, "bingham", sim.physics_dt)
    _place(sim)
    knee.begin_step(Q[4], 0.05, 0.0)
    with logged_calls() as calls:
        sim.step(TORQUES, knee)
    names = [name for name, _ in calls]
    assert names.count("getJointState") == sim.substeps and names.count("stepSimulation") == sim.substeps
    assert names[-1] == "getJointState"
    # no read since that step: the next one starts by reading the drive joint's rate
    knee.begin_step(Q[4], 0.05, 0.0)
    with logged_calls() as calls:
        sim.step(TORQUES, knee)
    names = [name for name, _ in calls]
    assert names[0] == "getJointState" and names.count("getJointState") == sim.substeps + 1


def _sent_drive_torques(calls) -> list[float]:
    return [kw["forces"][4] for name, kw in calls if name == "setJointMotorControlArray"]


def test_weak_brake_is_an_explicit_torque_that_the_knee_records(sim):
    """A fast knee and a weak damper: the motor is switched off once, then the brake rides in the torque command."""
    knee = DamperKnee(sim.params.bionic.fourbar, "bingham", sim.physics_dt)
    _place(sim, knee_rate=3.0)
    drive_rate = pb.getJointState(sim.body, sim.torque_joints[4], physicsClientId=sim.client)[1]
    torques = list(TORQUES)
    knee.begin_step(Q[4], 0.05, 0.0)
    with logged_calls() as calls:
        sim.step(torques, knee)
    assert torques == TORQUES  # the caller's list is not changed
    motor = [kw for name, kw in calls if name == "setJointMotorControl2"]
    assert len(motor) == 1 and motor[0]["force"] == 0.0
    brake = [t - TORQUES[4] for t in _sent_drive_torques(calls)]
    assert len(brake) == sim.substeps and all(t != 0.0 for t in brake)
    assert sum(brake) / len(brake) == pytest.approx(knee.mean_torque, rel=1e-12)
    # against the drive joint's motion
    assert drive_rate != 0.0 and all(t * drive_rate < 0.0 for t in brake)
    assert knee.step_work < 0.0


def test_strong_brake_is_a_velocity_motor_bounded_by_the_damper(sim):
    """A slow knee and a strong damper: a velocity motor at every substep, the torque command untouched."""
    knee = DamperKnee(sim.params.bionic.fourbar, "bingham", sim.physics_dt)
    _place(sim, knee_rate=0.01)
    knee.begin_step(Q[4], 0.05, 30.0)
    with logged_calls() as calls:
        sim.step(TORQUES, knee)
    motor = [kw for name, kw in calls if name == "setJointMotorControl2"]
    assert len(motor) == sim.substeps
    assert all(kw["targetVelocity"] == 0.0 and kw["force"] > 0.0 for kw in motor)
    assert _sent_drive_torques(calls) == [TORQUES[4]] * sim.substeps
    assert abs(knee.mean_torque) <= max(kw["force"] for kw in motor)
    assert knee.step_work <= 1e-12
