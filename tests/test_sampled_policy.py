"""Sampled actions of the shipped PPO exports: SB3's Gaussian in numpy, seeded, and on the board by name."""

from __future__ import annotations

import numpy as np
import pytest

from brhl_baselines.contract import Sampled, evaluate
from brhl_baselines.numpy_policy import NumpyPolicy
from brhl_baselines.rl import MODELS
from brhl_benchmarks.entries import ENTRIES, SEED_MARK, default_entries
from brhl_benchmarks.scenarios import make_env
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.integration



def unclipped_observation(policy: NumpyPolicy) -> np.ndarray:
    """The first of fixed random observations whose mean action is far from the clip at +-1."""
    draws = np.random.default_rng(7).normal(0.0, 0.1, (200, 32)).astype(np.float32)
    return next(o for o in draws if np.abs(policy.predict(o)[0]).max() < 0.6)


def test_samples_have_the_policys_mean_and_standard_deviation() -> None:
    policy = NumpyPolicy(MODELS / "ppo_residual.npz")
    obs = unclipped_observation(policy)  # so that the samples are the Gaussian's, hardly clipped
    mean, _ = policy.predict(obs)
    policy.seed_noise(0)
    samples = np.array([policy.predict(obs, deterministic=False)[0] for _ in range(4000)])
    std = np.exp(policy.log_std)
    assert np.all(np.abs(samples.mean(axis=0) - mean) < 4 * std / np.sqrt(4000))
    np.testing.assert_allclose(samples.std(axis=0), std, rtol=0.05)


def test_samples_follow_sb3s_distribution() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    model = PPO.load(MODELS / "ppo_residual.zip", device="cpu")
    policy = NumpyPolicy(MODELS / "ppo_residual.npz")
    obs = unclipped_observation(policy)
    policy.seed_noise(1)
    ours = np.array([policy.predict(obs, deterministic=False)[0] for _ in range(2000)])
    theirs = np.array([model.predict(obs, deterministic=False)[0] for _ in range(2000)])
    np.testing.assert_allclose(ours.std(axis=0), theirs.std(axis=0), rtol=0.1)
    assert np.all(np.abs(ours.mean(axis=0) - theirs.mean(axis=0)) < 4 * theirs.std(axis=0) / np.sqrt(1000))


def test_the_same_seed_samples_the_same_experiment_and_another_does_not() -> None:
    env = make_env("nominal")
    try:
        runs = [evaluate(ENTRIES["ppo_sampled"].make(env), env, 2, seed=s) for s in (3, 3, 4)]
        deterministic = evaluate(ENTRIES["ppo"].make(env), env, 2, seed=3)
    finally:
        env.close()
    a, b, c = ([r.trial["torque"] for r in run] for run in runs)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0], a[1])  # the noise goes on from trial to trial
    assert not np.array_equal(a[0], deterministic[0].trial["torque"])
    assert deterministic[0].rms_deg == deterministic[1].rms_deg  # the mean acts the same every trial


def test_sampled_entries_by_name_and_the_learning_agents_by_default() -> None:
    default = default_entries()
    assert "ppo_learned_gain_sampled" in default and f"ppo_learned_gain_sampled{SEED_MARK}1" in default
    assert "ppo_sampled" not in default and f"ppo_sampled{SEED_MARK}1" in ENTRIES
    assert ENTRIES[f"ppo_sampled{SEED_MARK}2"].training_seed_of == "ppo_sampled"
    assert ENTRIES["ppo_sampled"].agent == "ppo"
    with pytest.raises(ArgumentError, match="controller"):
        Sampled(object())
