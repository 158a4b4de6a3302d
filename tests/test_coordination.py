"""Master-slave coordination: what the bionic reference is in the first half-period, in every mode."""

from __future__ import annotations

import numpy as np
import pytest

from brhl_gym.errors import ArgumentError
from brhl_gym.noise import SensorNoise

pytestmark = pytest.mark.unit


def trials(env, k: int, seed: int | None = 0) -> list[dict]:
    out = []
    env.reset(seed=seed)
    for i in range(k):
        if i:
            env.reset()
        while True:
            *_, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
            if terminated or truncated:
                out.append(info["trial"])
                break
    return out


def test_master_mode_takes_the_planned_gait_before_dt_and_the_measured_master_after(make_env) -> None:
    env = make_env(disturbances=(SensorNoise(0.01),))
    u = env.unwrapped
    d = u.slave.delay_steps
    for trial in trials(env, 2):
        # reference row n - 1 is the reference of step n
        np.testing.assert_array_equal(trial["reference"][: d - 1], np.array(u.slave.planned_q[1:d]))
        np.testing.assert_array_equal(trial["reference"][d:], trial["q_measured"][: -d, :3])


def test_master_previous_takes_the_first_half_from_the_previous_trials_measured_master(make_env) -> None:
    noise = (SensorNoise(0.01),)
    master, previous = make_env(disturbances=noise), make_env(disturbances=noise, reference="master_previous")
    first, second = trials(previous, 2)
    (same, _) = trials(master, 2)
    for key in ("reference", "q", "torque", "reference_velocity"):  # nothing to take from in trial 1
        np.testing.assert_array_equal(first[key], same[key])
    n, d = previous.unwrapped.n_steps, previous.unwrapped.slave.delay_steps
    shift = n - d  # step s of this trial takes the master's step s + shift of the previous one
    np.testing.assert_array_equal(second["reference"][: d - 1], first["q_measured"][shift: n - 1, :3])
    np.testing.assert_array_equal(second["reference_velocity"][: d - 1], first["qd"][shift: n - 1, :3])
    np.testing.assert_array_equal(second["reference"][d:], second["q_measured"][: -d, :3])
    # the measured master differs from the plan (noise and the master's own error): the modes differ
    assert not np.array_equal(second["reference"][: d - 1], np.array(previous.unwrapped.slave.planned_q[1:d]))


def test_every_trial_starts_from_the_planned_state_in_master_previous_mode(make_env) -> None:
    env = make_env(reference="master_previous")
    u = env.unwrapped
    env.reset(seed=0)
    start = u.sim.read()
    trials(env, 1)
    env.reset()
    assert u.slave.q[0] != u.slave.planned_q[0]  # the reference at t = 0 is the previous trial's master
    assert u.sim.read() == start
    np.testing.assert_allclose(start.q[3:], u.slave.planned_q[0], atol=1e-9)


def test_a_new_experiment_forgets_the_previous_trial(make_env) -> None:
    env = make_env(reference="master_previous")
    trials(env, 2)
    (again,) = trials(env, 1, seed=1)
    d = env.unwrapped.slave.delay_steps
    np.testing.assert_array_equal(again["reference"][: d - 1], np.array(env.unwrapped.slave.planned_q[1:d]))


def test_an_unknown_reference_mode_names_the_three(make_env) -> None:
    with pytest.raises(ArgumentError, match="master_previous"):
        make_env(reference="previous")
