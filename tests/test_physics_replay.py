"""The replay of a trial's PyBullet commands: the trial's physics bit for bit, and PyBullet left as it was."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.feedback import PDController
from brhl_benchmarks.overhead import RECORDED, LastTrialPhysics, joint_states, recording

pytestmark = pytest.mark.integration

ORIGINALS = {name: getattr(pb, name) for name in RECORDED}


def _probe(env_id: str, iterations: int = 2, **kwargs):
    env = gym.make(env_id, **kwargs)
    probe = LastTrialPhysics(env, iterations)
    records = evaluate(PDController.for_env(env), probe, iterations, seed=0)
    return env, probe, records


@pytest.mark.parametrize("env_id, kwargs, link_reads", [
    ("BRHL/Track-v0", {}, 1),
    ("BRHL/Track-v0", {"knee_actuator": "mr_damper"}, 1),
    ("BRHL/Walk-v0", {}, 2),  # the robot's state and the rig's feet
])
def test_the_last_trial_replayed_ends_in_its_state_bit_for_bit(env_id, kwargs, link_reads):
    env, probe, records = _probe(env_id, **kwargs)
    try:
        assert all(getattr(pb, name) is f for name, f in ORIGINALS.items())  # restored after the trial
        steps = records[-1].trial["steps"]
        calls = probe._calls
        assert sum(f is pb.stepSimulation for f, *_ in calls) == steps * env.unwrapped.sim.substeps
        assert sum(f is pb.getLinkStates for f, *_ in calls) == link_reads * steps  # the queries too
        result = probe.replay()
        assert result["physics_identical"] is True
        assert 0.0 < result["physics_step_s"] < 0.1
    finally:
        env.close()


def test_a_replay_that_differs_from_its_trial_is_reported():
    """One physics step left out of the record: the replay ends elsewhere, and says so."""
    env, probe, _ = _probe("BRHL/Track-v0")
    try:
        last = max(i for i, (f, *_) in enumerate(probe._calls) if f is pb.stepSimulation)
        del probe._calls[last]
        assert probe.replay()["physics_identical"] is False
    finally:
        env.close()


def test_the_record_copies_list_arguments_and_the_block_restores_pybullet_on_error():
    env = gym.make("BRHL/Track-v0")
    sim = env.unwrapped.sim
    env.reset(seed=0)
    forces = [0.0] * 6
    try:
        with pytest.raises(RuntimeError), recording() as calls:
            pb.setJointMotorControlArray(sim.body, sim.torque_joints, pb.TORQUE_CONTROL, forces=forces,
                                         physicsClientId=sim.client)
            forces[0] = 5.0  # the caller reuses its list: the record keeps what was sent
            raise RuntimeError("inside the block")
        assert all(getattr(pb, name) is f for name, f in ORIGINALS.items())
        (function, args, kwargs), = calls
        assert function is ORIGINALS["setJointMotorControlArray"] and kwargs["forces"] == [0.0] * 6
        assert joint_states(sim).shape == (pb.getNumJoints(sim.body, physicsClientId=sim.client), 2)
    finally:
        env.close()


def test_an_evaluation_that_raises_leaves_pybullet_as_it_was():
    class Failing(PDController):
        def act(self, observation, step):
            if step == 10:
                raise ValueError("controller failed")
            return super().act(observation, step)

    env = gym.make("BRHL/Track-v0")
    probe = LastTrialPhysics(env, 1)
    try:
        with pytest.raises(ValueError):
            evaluate(Failing.for_env(env), probe, 1, seed=0)
        probe.stop()
        assert all(getattr(pb, name) is f for name, f in ORIGINALS.items())
        assert probe.replay() == {}  # no finished trial, nothing to replay
        assert np.isfinite(joint_states(env.unwrapped.sim)).all()
    finally:
        env.close()


def test_without_a_simulator_nothing_is_recorded():
    env = gym.make("BRHL/Track-v0")
    probe = LastTrialPhysics(env, 1)
    probe.sim = None  # as for an environment without a BRHLSim
    try:
        evaluate(PDController.for_env(env), probe, 1, seed=0)
        assert probe.replay() == {}
        assert all(getattr(pb, name) is f for name, f in ORIGINALS.items())
    finally:
        env.close()


def test_the_recording_changes_nothing_the_controller_sees():
    """The records of an evaluation through the recording wrapper equal those without it, bit for bit."""
    env, _, recorded = _probe("BRHL/Track-v0", iterations=3)
    env.close()
    plain = gym.make("BRHL/Track-v0")
    try:
        records = evaluate(PDController.for_env(plain), plain, 3, seed=0)
    finally:
        plain.close()
    assert [(r.rms_deg, r.effort_rms_nm, r.status) for r in records] == \
        [(r.rms_deg, r.effort_rms_nm, r.status) for r in recorded]
    assert np.array_equal(records[-1].trial["q"], recorded[-1].trial["q"])
