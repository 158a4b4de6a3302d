"""``brhl_gym.wrappers.PreviousTrial``: the space, the checkers, and enough information for Eq. 2."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import brhl_gym  # noqa: F401
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import TorqueNoise
from brhl_gym.wrappers import PreviousTrial

pytestmark = pytest.mark.unit


def test_the_wrapped_env_passes_the_checkers_and_declares_its_space(make_env) -> None:
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env

    env = PreviousTrial(make_env(), leads=(0, 3, 5))
    assert env.observation_space.shape == (32 + 3 * 6 + 1,)
    check_env(env, skip_render_check=True)
    sb3_check_env(PreviousTrial(make_env()), warn=True)


def test_first_iteration_flag_and_a_new_experiment(make_env) -> None:
    env = PreviousTrial(make_env(), leads=(0,))
    obs, _ = env.reset(seed=0)
    assert obs[-1] == 1.0 and not obs[32:-1].any()
    while not any(env.step(env.action_space.sample())[2:4]):
        pass
    obs, info = env.reset()
    # at step 0 the error was 0 (the leg starts on its reference); the action was not
    assert info["iteration"] == 2 and obs[-1] == 0.0 and not obs[32:35].any() and obs[35:38].any()
    obs, info = env.reset(seed=1)  # a new experiment: nothing to learn from
    assert info["iteration"] == 1 and obs[-1] == 1.0 and not obs[32:-1].any()


def test_a_linear_policy_on_the_wrapped_observation_is_the_open_closed_ilc(make_env) -> None:
    """u_k[n] = u_{k-1}[n] + G e_k[n] + Gd de_k[n] + G' e_{k-1}[n + m], to float tolerance over 4 trials.

    Eq. 2 with a lead and no Q-filter, plus the current-cycle D term of the tuned preset (with P feedback
    alone this rig's inner loop oscillates and its trials blow up).
    """
    lead = 3
    gamma, gamma_d, gamma_prime = (10.5, 5.2, 1.05), (0.52, 0.17, 0.052), (5.0, 2.5, 0.5)
    config = ILCConfig(gamma=gamma, gamma_d=gamma_d, gamma_prime=gamma_prime, lead=lead)
    noise = (TorqueNoise(2.0),)
    plain, wrapped = make_env(disturbances=noise), PreviousTrial(make_env(disturbances=noise), leads=(0, lead))
    ilc = OpenClosedILC.for_env(plain, config)
    limits = np.asarray(plain.unwrapped.params.bionic.torque_limits)
    per_rad = 180.0 / math.pi  # the gains are per degree
    g, gd, gp = (per_rad * np.array(x) for x in (gamma, gamma_d, gamma_prime))
    u_prev_0 = slice(32 + 3, 32 + 6)  # the first lead's (j = 0) action
    e_prev_lead = slice(32 + 6, 32 + 9)  # the second lead's (j = m) error

    def linear_policy(obs: np.ndarray) -> np.ndarray:
        o = obs.astype(float)
        e = o[OBS_INDEX["reference_q"]] - o[OBS_INDEX["bionic_q"]]
        de = o[OBS_INDEX["reference_qd"]] - o[OBS_INDEX["bionic_qd"]]
        u = o[u_prev_0] * limits + gp * o[e_prev_lead] + g * e + gd * de  # N m
        return (np.clip(u, -limits, limits) / limits).astype(np.float32)

    obs_a, _ = plain.reset(seed=0, options={"new_experiment": True})
    obs_b, _ = wrapped.reset(seed=0, options={"new_experiment": True})
    worst, rms = 0.0, []
    for k in range(4):
        if k:
            obs_a, _ = plain.reset()
            obs_b, _ = wrapped.reset()
        ilc.begin_trial()
        while True:
            a, _ = ilc.predict(obs_a)
            b = linear_policy(obs_b)
            worst = max(worst, float(np.max(np.abs(a - b))))
            obs_a, _, term_a, trunc_a, info_a = plain.step(a)
            obs_b, *_ = wrapped.step(b)
            if term_a or trunc_a:
                break
        ilc.end_trial(info_a["trial"])
        assert info_a["trial"]["completed"]
        rms.append(info_a["trial"]["rms_deg"])
    assert worst < 1e-5, worst
    assert np.abs(ilc.feedforward).max() > 1.0 and len(set(rms)) == 4  # the law learned: trials differ


def test_it_composes_with_make_vec(make_env) -> None:
    vec = gym.make_vec("BRHL/Track-v0", num_envs=2, vectorization_mode="sync",
                       wrappers=[lambda e: PreviousTrial(e, leads=(0, 2))])
    try:
        obs, _ = vec.reset(seed=0)
        assert obs.shape == (2, 32 + 12 + 1) and np.all(obs[:, -1] == 1.0)
        obs, *_ = vec.step(np.zeros((2, 3), np.float32))
        assert vec.single_observation_space.contains(obs[0])
    finally:
        vec.close()


def test_bad_leads_are_refused(make_env) -> None:
    for leads in ((), (-1,), (1.5,), (True,)):
        with pytest.raises(ArgumentError, match="leads"):
            PreviousTrial(make_env(), leads=leads)
