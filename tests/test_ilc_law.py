"""The learned ILC law: its structure (action 0 is the tuned law, anti-windup, leakage, gains) and its environment."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_law import ACTION_NAMES, SUMMARY_NAMES, AdaptiveILC, log_error_reward
from brhl_baselines.ilc_law_env import ILCLawEnv
from brhl_baselines.presets import make_ilc, tuned_config
from brhl_benchmarks.scenarios import make_env
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.errors import ArgumentError, TrialOverError

pytestmark = pytest.mark.integration

N = 160
LIMITS = (100.0, 100.0, 50.0)


def law() -> AdaptiveILC:
    return AdaptiveILC(tuned_config("open_closed"), LIMITS, 0.005, N)


def synthetic_trial(controller, error_rad: float) -> dict:
    """A trial of N steps whose every bionic error is ``error_rad`` (rate 0), acted on; its record."""
    obs = np.zeros(32)
    obs[OBS_INDEX["reference_q"]] = error_rad
    controller.begin_trial()
    for n in range(N):
        controller.act(obs, n)
    return {"steps": N, "reference": np.full((N, 3), error_rad), "q_measured": np.zeros((N, 6)),
            "reference_velocity": np.zeros((N, 3)), "qd": np.zeros((N, 6))}


def test_action_zero_learns_as_the_tuned_law_where_no_input_saturates() -> None:
    plain, adaptive = OpenClosedILC(tuned_config("open_closed"), LIMITS, 0.005, N), law()
    rng = np.random.default_rng(0)
    error = np.cumsum(rng.normal(0.0, 0.001, (N, 1)), axis=0)  # a smooth error of a few tenths of a degree
    for controller in (plain, adaptive):
        controller.begin_trial()
        for n in range(N):
            obs = np.zeros(32)
            obs[OBS_INDEX["reference_q"]] = error[n]
            controller.act(obs, n)
    trial = {"steps": N, "reference": np.repeat(error, 3, axis=1), "q_measured": np.zeros((N, 6)),
             "reference_velocity": np.zeros((N, 3)), "qd": np.zeros((N, 6))}
    plain.end_trial(trial)
    adaptive.observe(trial)
    adaptive.learn(np.zeros(len(ACTION_NAMES)))
    assert adaptive.summary[SUMMARY_NAMES.index("saturated")] == 0.0
    assert np.abs(plain.feedforward).max() > 0.1 and np.array_equal(adaptive.feedforward, plain.feedforward)


def test_on_the_board_the_first_trial_is_the_tuned_laws_and_the_policy_changes_the_rest() -> None:
    env = make_env("mismatch")
    try:
        tuned = evaluate(make_ilc(env, "open_closed", "tuned"), env, 3, seed=2)
        zero = evaluate(AdaptiveILC.for_env(env), env, 3, seed=2)
    finally:
        env.close()
    assert zero[0].rms_deg == tuned[0].rms_deg and (zero[0].trial["torque"] == tuned[0].trial["torque"]).all()
    # trial 1 saturates the knee here, and the law with anti-windup learns otherwise from it
    assert zero[1].rms_deg != tuned[1].rms_deg


def test_anti_windup_stops_learning_into_a_saturated_input() -> None:
    plain = OpenClosedILC(tuned_config("open_closed"), LIMITS, 0.005, N)
    plain.end_trial(synthetic_trial(plain, 1.0))  # 57 deg of error: every input sits at its limit
    assert (plain.feedforward > 1.0).all()  # the tuned law learns on, into the limits
    adaptive = law()
    adaptive.observe(synthetic_trial(adaptive, 1.0))
    assert adaptive.summary[SUMMARY_NAMES.index("saturated")] == 1.0
    adaptive.learn(np.zeros(len(ACTION_NAMES)))
    assert np.array_equal(adaptive.feedforward, np.zeros((N, 3)))


def learned_after(action_first, action_second, error_second: float) -> np.ndarray:
    controller = law()
    controller.observe(synthetic_trial(controller, 0.002))
    controller.learn(action_first)
    controller.observe(synthetic_trial(controller, error_second))
    controller.learn(action_second)
    return controller.feedforward


def test_leakage_forgets_a_fraction_of_the_learned_input() -> None:
    zero = np.zeros(len(ACTION_NAMES))
    leak = zero.copy()
    leak[ACTION_NAMES.index("leakage")] = -1.0
    kept, leaked = learned_after(zero, zero, 0.0), learned_after(zero, leak, 0.0)
    assert np.abs(kept).max() > 0.5  # a feed-forward was learned from the first trial
    np.testing.assert_allclose(leaked, 0.95 * kept, rtol=1e-12, atol=1e-12)  # the Q-filter is linear


def test_the_gain_factors_scale_the_learning_increment() -> None:
    zero, up = np.zeros(len(ACTION_NAMES)), np.zeros(len(ACTION_NAMES))
    up[:6] = 1.0  # every learning gain times 4
    controller, boosted = law(), law()
    for c, a in ((controller, zero), (boosted, up)):
        c.observe(synthetic_trial(c, 0.002))
        c.learn(a)
    np.testing.assert_allclose(boosted.feedforward, 4.0 * controller.feedforward, rtol=1e-12, atol=1e-12)


def test_a_bad_action_names_the_argument() -> None:
    controller = law()
    controller.observe(synthetic_trial(controller, 0.01))
    with pytest.raises(ArgumentError, match="action"):
        controller.learn(np.zeros(5))
    with pytest.raises(ArgumentError, match="accumulate_feedback"):
        AdaptiveILC(tuned_config("closed_loop"), LIMITS)


def test_the_reward_is_minus_the_log_error_and_bounded() -> None:
    assert log_error_reward(1.0) == 0.0
    assert log_error_reward(math.e) == pytest.approx(-1.0)
    assert log_error_reward(float("nan")) == -10.0 and log_error_reward(0.0) == 10.0


def test_the_env_passes_gymnasiums_checks_and_terminates_after_trial_k() -> None:
    env = ILCLawEnv(trials=3)
    try:
        check_env(env, skip_render_check=True)
        summary, info = env.reset(seed=5)
        assert summary.shape == (len(SUMMARY_NAMES),) and env.observation_space.contains(summary)
        _, reward, terminated, _, info = env.step(np.zeros(8, dtype=np.float32))
        assert not terminated and info["trial_index"] == 2 and reward == log_error_reward(info["trial_rms_deg"])
        *_, terminated, truncated, info = env.step(np.zeros(8, dtype=np.float32))
        assert terminated and not truncated and info["trial_index"] == 3
        with pytest.raises(TrialOverError):
            env.step(np.zeros(8, dtype=np.float32))
    finally:
        env.close()


def test_the_env_is_deterministic_and_copies_continue_bit_for_bit() -> None:
    action = np.linspace(-1, 1, 8).astype(np.float32)
    env = ILCLawEnv(trials=4)
    try:
        first, _ = env.reset(seed=11)
        again, info = env.reset(seed=11)
        assert np.array_equal(first, again)
        env.step(action)
        copy = pickle.loads(pickle.dumps(env))
        try:
            a, b = env.step(action), copy.step(action)
            assert np.array_equal(a[0], b[0]) and a[1] == b[1]
        finally:
            copy.close()
    finally:
        env.close()


def test_the_shipped_law_is_a_board_entry_with_a_seed_entry_per_training_seed() -> None:
    from brhl_benchmarks.entries import ENTRIES, SEED_MARK, design_effort, in_sample_scenarios, trained
    from brhl_benchmarks.scenarios import HELD_OUT

    seeds = sorted(n for n in ENTRIES if n.startswith(f"ppo_ilc_law{SEED_MARK}"))
    assert len(seeds) == 4 and all(ENTRIES[n].training_seed_of == "ppo_ilc_law" for n in seeds)
    assert trained("ppo_ilc_law") and "mismatch" in in_sample_scenarios("ppo_ilc_law")
    assert not set(in_sample_scenarios("ppo_ilc_law")) & set(HELD_OUT)
    assert [e for e, _ in design_effort("ppo_ilc_law")] == ["ppo_ilc_law", "open_closed_ilc"]
    env = make_env("mismatch")
    try:
        law = ENTRIES[seeds[0]].make(env)
        records = evaluate(law, env, 3, seed=4)
    finally:
        env.close()
    assert isinstance(law, AdaptiveILC) and law.policy is not None
    assert np.abs(law.action).max() > 0.01  # the policy chose a law other than the tuned one
    assert records[-1].rms_deg < records[0].rms_deg / 2

