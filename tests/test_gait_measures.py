"""Gait-lab measures: analytic cases of each function, and their values on a stride of Walk-v0."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import brhl_gym  # noqa: F401
from brhl_gym.gait_measures import (
    cost_of_transport,
    impact_and_loading,
    knee_function,
    longest_run,
    minimum_toe_clearance,
    positive_work,
    saturated_sign_flips,
    step_lengths,
    symmetry_index,
    touchdowns,
)


@pytest.mark.unit
def test_a_ramp_to_a_peak_gives_its_height_and_slope() -> None:
    dt, weight = 0.001, 500.0
    ramp = np.concatenate([np.zeros(10), np.linspace(50.0, 1000.0, 20), np.full(100, 600.0)])  # 50 N per ms
    peak, rate = impact_and_loading(ramp, dt, weight)
    assert peak == pytest.approx(2.0)  # 1000 N / 500 N
    # 20 % -> 80 % of 1000 N is 200 -> 800 N: crossed at samples 4 and 16 of the ramp, 12 ms apart
    assert rate == pytest.approx(0.6 * 1000.0 / (12 * dt) / weight)
    assert impact_and_loading(np.full(50, 300.0), dt, weight) == (0.0, 0.0)  # no touchdown: no impact
    assert list(touchdowns([0, 0, 5, 5, 0, 3])) == [2, 5]


@pytest.mark.unit
def test_toe_clearance_is_the_lowest_of_the_middle_of_the_longest_swing() -> None:
    stance = np.array([1] * 10 + [0] * 20 + [1] * 5 + [0] * 3, dtype=bool)
    toe = np.concatenate([np.zeros(10), np.linspace(0.0, 0.1, 20), np.zeros(5), np.full(3, -1.0)])
    # the middle half of the 20 swing samples is samples 15-24: the lowest, the 6th of the ramp
    assert minimum_toe_clearance(toe, stance) == pytest.approx(0.1 * 5 / 19)
    assert minimum_toe_clearance(toe, np.ones(38, dtype=bool)) == 0.0  # never left the ground


@pytest.mark.unit
def test_knee_function_reads_swing_peak_heel_strike_and_stance_flexion() -> None:
    # a stride that opens in swing (the bionic leg's): swing 0-39 peaking at 60, heel strike at 40 with the
    # knee at 5, flexing to 18 in the first half of the stance (40-99), then 30 in its second half
    knee = np.concatenate([60.0 * np.sin(np.linspace(0.0, np.pi, 40)),
                           5.0 + 13.0 * np.sin(np.linspace(0, np.pi, 30)), np.full(30, 30.0)])
    stance = np.arange(100) >= 40
    peak, strike, flexion = knee_function(knee, stance)
    assert peak == pytest.approx(60.0 * np.sin(np.pi * 20 / 39)) and strike == 5.0
    assert flexion == pytest.approx(5.0 + 13.0 * np.sin(np.pi * 14 / 29))  # 30 lies in the second half
    assert knee_function(knee, np.ones(100, dtype=bool)) == (0.0, knee[0], knee[:50].max())  # no swing: stance from 0
    assert knee_function(knee, np.zeros(100, dtype=bool))[1:] == (0.0, 0.0)  # no stance
    assert longest_run([1, 1, 0, 1, 1, 0]) == (2, 3) and longest_run([0, 0]) == (0, 0)  # the later of equal runs


@pytest.mark.unit
def test_symmetry_step_lengths_work_and_cost() -> None:
    assert symmetry_index(1.0, 1.0) == 0.0 and symmetry_index(0.9, 1.1) == pytest.approx(20.0)
    heel = np.array([[0.0, 0.5], [0.1, 0.5], [0.8, 0.5], [0.8, 0.6]])
    stance = np.array([[0, 1], [0, 1], [1, 1], [1, 1]], dtype=bool)
    a, b = step_lengths(heel, stance)
    assert a == pytest.approx(0.3) and b == 0.0  # the bionic foot never touches down in the record
    torque = np.array([[2.0, -1.0], [2.0, 1.0]])
    q = np.array([[0.5, 0.5], [0.25, 1.0]])
    # joint 0: 2 x 0.5 = 1 J, then 2 x -0.25 < 0 (not counted); joint 1 not asked for
    assert positive_work(torque, q, np.zeros(2), (0,)) == pytest.approx(1.0)
    assert cost_of_transport(98.1, 10.0, 1.0) == pytest.approx(1.0) and cost_of_transport(1, 1, 0) == math.inf
    assert symmetry_index(0.0, 0.0) == 0.0 and symmetry_index(0.2, -0.4) == math.inf


@pytest.mark.unit
def test_a_bang_bang_torque_counts_its_flips_and_a_smooth_reversal_none() -> None:
    assert saturated_sign_flips(np.array([-200.0, 100.0, -200.0, 196.0, 150.0]), 200.0) == 3
    assert saturated_sign_flips(200.0 * np.sin(np.linspace(0, 6 * np.pi, 160)), 200.0) == 0
    assert saturated_sign_flips(np.array([-40.0, 40.0, -40.0]), 200.0) == 0  # far from the limits


@pytest.mark.integration
def test_a_walking_stride_records_its_measures_and_its_physics_steps_add_up() -> None:
    env = gym.make("BRHL/Walk-v0")
    try:
        env.reset(seed=0)
        info = {}
        for _ in range(env.unwrapped.n_steps):
            *_, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
            if terminated or truncated:
                break
        trial = info["trial"]
    finally:
        env.close()
    substeps = env.unwrapped.sim.substeps
    physics = trial["grf_vertical_physics"]
    assert physics.shape == (trial["steps"] * substeps, 2)
    # the control step's mean ground reaction is the mean of its physics steps'
    np.testing.assert_allclose(physics.reshape(trial["steps"], substeps, 2).mean(axis=1), trial["grf_vertical"],
                               rtol=1e-12, atol=1e-9)
    weight = physics.sum(axis=1).mean() / trial["mean_grf_ratio"]
    for foot in (0, 1):
        assert 0.0 <= trial["impact_peak_bw"][foot] <= physics[:, foot].max() / weight + 1e-12
    assert trial["positive_work"] > 0 and trial["cost_of_transport"] > 0
    assert trial["saturated_sign_flips"].shape == (3,) and trial["saturated_sign_flips"].dtype.kind == "i"
    knees = trial["knee_function_deg"]  # per leg: the recorded knee angles' own peak, heel strike, stance flexion
    assert knees.shape == (2, 3) and trial["knee_function_reference_deg"].shape == (3,)
    for leg, joint in ((0, 1), (1, 4)):
        assert knees[leg, 0] <= np.degrees(trial["q"][:, joint].max()) + 1e-9
        assert np.degrees(trial["q"][:, joint].min()) - 1e-9 <= knees[leg, 1] <= knees[leg, 2]
    clearance = trial["min_toe_clearance"]
    assert clearance.shape == (2,) and np.all(clearance > -env.unwrapped.rig.max_penetration)  # above the ground
    assert not any(np.isnan(np.atleast_1d(v)).any() for v in trial.values() if isinstance(v, float | np.ndarray)
                   and np.asarray(v).dtype.kind == "f")


@pytest.mark.integration
def test_load_cells_observe_the_steps_ground_reaction_in_body_weights() -> None:
    from gymnasium.utils.env_checker import check_env

    from brhl_gym.envs.walk import WALK_OBS_INDEX

    env = gym.make("BRHL/Walk-v0", load_cells=True)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        obs, _ = env.reset(seed=2)
        assert obs.shape == (41,) and env.observation_space.shape == (41,) and not obs[37:].any()
        ground = env.unwrapped.sim.ground
        weight = ground.weight - ground.support_force
        for _ in range(60):
            obs, *_, info = env.step(np.zeros(3, dtype=np.float32))
        cells = obs[WALK_OBS_INDEX["load_cells"]]
        np.testing.assert_allclose(cells, (info["grf"] / weight).ravel().astype(np.float32), rtol=1e-6)
        # the named slices tile the rig's observations, from Track-v0's 32 to the last
        slices = list(WALK_OBS_INDEX.values())
        assert slices[0].start == 32 and slices[-1].stop == obs.size
        assert all(a.stop == b.start for a, b in zip(slices, slices[1:], strict=False))
        assert obs[37] + obs[39] > 0.5  # the feet carry the body
    finally:
        env.close()
    with pytest.raises(ValueError, match="load_cells"):
        gym.make("BRHL/Walk-v0", load_cells="yes")
