"""Copies of an environment: pickle and deepcopy give independent envs that continue the same experiment."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from rollout import random_actions as actions
from rollout import run

import brhl_gym  # noqa: F401
from brhl_gym.noise import InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.sim import BRHLSim

pytestmark = pytest.mark.integration

NOISY = (TorqueNoise(3.0), SensorNoise(0.005), InitialStateError(0.02))


@pytest.mark.parametrize("copier", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy],
                         ids=["pickle", "deepcopy"])
def test_gymnasiums_pickle_procedure(copier) -> None:
    """Gymnasium's own env test: the copy's reset and step equal the original's (no seed given)."""
    env = gym.make("BRHL/Track-v0", disturbances=NOISY)
    copied = copier(env)
    try:
        assert data_equivalence(env.reset(), copied.reset(), exact=True)
        action = env.action_space.sample()
        assert data_equivalence(env.step(action), copied.step(action), exact=True)
        assert copied.unwrapped.sim.client != env.unwrapped.sim.client
    finally:
        env.close()
        copied.close()


@pytest.mark.parametrize("kwargs", [
    {"disturbances": NOISY},
    {"disturbances": (ParameterMismatch(0.1, 0.03),), "knee_actuator": "mr_damper", "damper_model": "bouc_wen"},
    {"actuated": "all", "disturbances": (InitialStateError(0.02),)},
    {"solver_residual": 1e-3, "solver_iterations": 150},
], ids=["noisy", "damper_mismatch", "all", "solver"])
def test_a_copy_taken_mid_trial_continues_the_experiment_bit_for_bit(kwargs) -> None:
    env = gym.make("BRHL/Track-v0", **kwargs)
    shape = env.action_space.shape
    env.reset(seed=3)
    run(env, actions(160 + 37, 0, shape))  # into the second trial
    copied = copy.deepcopy(env)
    try:
        later = actions(300, 1, shape)  # to the end of trial 2, then all of trial 3 and part of trial 4
        assert data_equivalence(run(env, later), run(copied, later), exact=True)
        assert copied.unwrapped.iteration == env.unwrapped.iteration == 4
    finally:
        env.close()
        copied.close()


def test_stepping_a_copy_leaves_the_original_as_a_fresh_env_would_be() -> None:
    env, fresh = gym.make("BRHL/Track-v0", disturbances=NOISY), gym.make("BRHL/Track-v0", disturbances=NOISY)
    first, rest = actions(60, 0), actions(200, 2)
    env.reset(seed=5)
    fresh.reset(seed=5)
    run(env, first)
    run(fresh, first)
    copied = copy.deepcopy(env)
    try:
        run(copied, actions(250, 9))  # a different future for the copy, across a reset
        copied.reset()
        assert data_equivalence(run(env, rest), run(fresh, rest), exact=True)
    finally:
        for e in (env, fresh, copied):
            e.close()


def test_a_copy_works_after_the_original_is_closed() -> None:
    env = gym.make("BRHL/Track-v0")
    env.reset(seed=0)
    copied = pickle.loads(pickle.dumps(env))
    env.close()
    try:
        obs, *_ = copied.step(np.zeros(3, np.float32))
        assert copied.observation_space.contains(obs)
        copied.reset()
        assert copied.unwrapped.iteration == 2
    finally:
        copied.close()


def test_a_closed_env_copies_as_closed_and_a_gui_sim_refuses_to_copy(params) -> None:
    env = gym.make("BRHL/Track-v0")
    env.reset(seed=0)
    env.close()
    assert copy.deepcopy(env).unwrapped.sim.client == -1
    sim = BRHLSim(params)
    try:
        sim.gui = True  # as if built with gui=True, which needs a display this test does not have
        with pytest.raises(TypeError, match="render_mode='human'"):
            pickle.dumps(sim)
    finally:
        sim.close()
