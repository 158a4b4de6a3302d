"""``BRHL/Experiment-v0``: one episode is K trials of Track-v0 on one drawn plant and gait."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import re

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import brhl_gym  # noqa: F401  (registers BRHL/Experiment-v0)
from brhl_baselines.contract import record_of
from brhl_gym.envs.experiment import BRHLExperimentEnv, make_experiment_vec
from brhl_gym.envs.track import BRHLTrackEnv
from brhl_gym.errors import ArgumentError, TrialOverError
from brhl_gym.experiment_distribution import (
    TRAINING_DISTRIBUTION,
    ExperimentDistribution,
    GaitFamily,
    PlantFamily,
)
from brhl_gym.noise import ParameterMismatch
from brhl_gym.robot.params import BRHLParams, bionic_leg
from brhl_gym.wrappers import PreviousTrial

pytestmark = pytest.mark.integration

N = 160
MISMATCH_WARPED = ExperimentDistribution(
    "mismatch_warped", plants=(PlantFamily("mismatch", (ParameterMismatch(0.1, 0.03),)),),
    gaits=(GaitFamily("warped_reshaped", warp=0.2, amplitude=((0.9, 1.1),) * 3),))
NOMINAL = ExperimentDistribution("nominal", plants=(PlantFamily("nominal"),), gaits=(GaitFamily("winter"),))


@pytest.fixture
def make():
    envs = []

    def build(**kwargs) -> BRHLExperimentEnv:
        env = BRHLExperimentEnv(**kwargs)
        envs.append(env)
        return env

    yield build
    for env in envs:
        env.close()


def _actions(seed: int, steps: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (steps, 3)).astype(np.float32)


def _run(env, seed: int, actions: np.ndarray) -> dict:
    obs, info = env.reset(seed=seed)
    out = {"obs": [obs], "reward": [], "terminated": [], "truncated": [], "info": [info]}
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        for key, value in zip(("obs", "reward", "terminated", "truncated", "info"),
                              (obs, reward, terminated, truncated, info), strict=True):
            out[key].append(value)
        if terminated or truncated:
            break
    return out


def test_it_passes_the_checkers_and_its_space_is_the_tables(make) -> None:
    env = make(trials=2)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (32 + 2 * 6 + 1 + 1,)
    assert env.observation_space.low[-1] == 0 and env.observation_space.high[-1] == 1
    assert make(trials=2, leads=(0,)).observation_space.shape == (32 + 6 + 2,)
    image = make(trials=1, render_mode="rgb_array")
    image.reset(seed=0)
    assert image.render().shape == (240, 320, 3)
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env
    sb3_check_env(make(trials=2), warn=True)


def test_registered_without_a_time_limit_and_truncated_only_by_one() -> None:
    assert gym.spec("BRHL/Experiment-v0").max_episode_steps is None
    env = gym.make("BRHL/Experiment-v0", trials=2, max_episode_steps=100)
    run = _run(env, 0, np.zeros((2 * N, 3), np.float32))
    assert len(run["reward"]) == 100 and run["truncated"][-1] and not any(run["terminated"])
    env.close()


def test_the_episode_is_k_trials_and_terminates_after_the_last(make) -> None:
    env = make(trials=3)
    run = _run(env, 1, np.zeros((10 * N, 3), np.float32))
    assert len(run["reward"]) == 3 * N
    assert run["terminated"] == [False] * (3 * N - 1) + [True] and not any(run["truncated"])
    ends = [i for i, info in enumerate(run["info"][1:]) if "trial" in info]
    assert ends == [N - 1, 2 * N - 1, 3 * N - 1]
    # k / K in the observation: the step that ends trial k shows trial k + 1's first observation
    k_over_k = np.array([o[-1] for o in run["obs"]])
    np.testing.assert_allclose(k_over_k[:N], 1 / 3, rtol=1e-7)
    np.testing.assert_allclose(k_over_k[N:2 * N], 2 / 3, rtol=1e-7)
    np.testing.assert_allclose(k_over_k[2 * N:], 1.0)
    assert [run["info"][1 + i]["trial_index"] for i in ends] == [1, 2, 3]
    with pytest.raises(TrialOverError, match="reset"):
        env.step(np.zeros(3, np.float32))


def test_each_trial_is_track_v0_and_the_memory_is_previous_trials(make) -> None:
    """Bit for bit: the experiment's trials are a plain Track-v0 on the drawn task, wrapped in PreviousTrial."""
    env = make(trials=2, distribution=MISMATCH_WARPED)
    actions = _actions(3, 2 * N)
    run = _run(env, 5, actions)
    task = env.task
    assert task.variant.warped and task.variant.reshaped
    plain = PreviousTrial(BRHLTrackEnv(gait=task.reference(0.8), disturbances=task.plant.disturbances), leads=(0, 3))
    obs, _ = plain.reset(seed=task.seed)
    want_obs, want_rewards = [obs], []
    for k in range(2):
        if k:
            want_obs[-1], _ = plain.reset()  # the step that ended trial 1 shows trial 2's first observation
        for a in actions[k * N:(k + 1) * N]:
            obs, reward, *_ = plain.step(a)
            want_obs.append(obs)
            want_rewards.append(reward)
    plain.close()
    assert np.array_equal(np.array([o[:-1] for o in run["obs"]]), np.array(want_obs))
    assert run["reward"] == want_rewards
    trials = [info for info in run["info"][1:] if "trial" in info]
    assert [t["trial_return"] for t in trials] == [sum(want_rewards[:N]), sum(want_rewards[N:])]
    assert sum(run["reward"]) == pytest.approx(sum(t["trial_return"] for t in trials), rel=1e-12)
    assert [t["trial_rms_deg"] for t in trials] == [t["trial"]["rms_deg"] for t in trials]
    assert not any(t["trial_blown_up"] for t in trials)


def test_the_nominal_winter_experiment_is_track_v0(make) -> None:
    env = make(trials=1, distribution=NOMINAL)
    actions = _actions(0, N)
    run = _run(env, 0, actions)
    track = gym.make("BRHL/Track-v0")
    obs, _ = track.reset(seed=0)
    got = [o[:32] for o in run["obs"]]
    assert np.array_equal(got[0], obs)
    for a, o in zip(actions, got[1:], strict=True):
        assert np.array_equal(track.step(a)[0], o)
    track.close()


def test_same_seed_same_experiment_and_two_seeds_draw_different_tasks(make) -> None:
    env = make(trials=2)
    actions = _actions(1, 2 * N)
    first, again = _run(env, 11, actions), _run(env, 11, actions)
    assert np.array_equal(np.array(first["obs"]), np.array(again["obs"])) and first["reward"] == again["reward"]
    assert first["info"][0]["task"] == again["info"][0]["task"]
    tasks = [env.reset(seed=s)[1]["task"] for s in range(12)]
    assert len({t["plant"] for t in tasks}) >= 3 and len({t["gait"] for t in tasks}) >= 2
    assert len({(t["warp_strength"], t["amplitude"], t["offset_deg"], t["seed"]) for t in tasks}) == 12
    # the same plant family, two seeds: two different mismatched plants
    env = make(trials=1, distribution=MISMATCH_WARPED)
    plants = []
    for s in (0, 1):
        env.reset(seed=s)
        env.step(np.zeros(3, np.float32))
        plants.append(env.track._plant)
    assert plants[0] != plants[1] and plants[0] != BRHLParams()
    # a reset without a seed is the generator's next experiment
    env.reset(seed=3)
    assert env.reset()[1]["task"] != env.reset(seed=3)[1]["task"]


def test_the_effort_penalty_option_reaches_every_trial(make) -> None:
    env = make(trials=2, distribution=NOMINAL, effort_penalty="change")
    env.reset(seed=0)
    a, b = np.full(3, 0.5, np.float32), np.full(3, -0.5, np.float32)
    infos = [env.step(x)[4] for x in (a, b)]
    assert infos[0]["reward_effort"] == 0.0 and infos[1]["reward_effort"] == pytest.approx(-0.01 * 3)
    for _ in range(N - 2):
        env.step(a)
    assert env.step(b)[4]["reward_effort"] == 0.0  # trial 2's first step: no change yet


def test_a_given_task_is_run_as_given(make) -> None:
    env = make(trials=1)
    env.reset(seed=4)
    task = env.task
    env.reset(seed=9)
    obs, info = env.reset(options={"task": task})
    assert env.task == task and info["task"] == task.summary()
    with pytest.raises(ArgumentError, match="bogus"):
        env.reset(options={"bogus": 1})
    with pytest.raises(ArgumentError, match="task"):
        env.reset(options={"task": "mismatch"})


def test_a_blown_up_trial_pays_its_held_steps_and_the_experiment_goes_on(make) -> None:
    strong = dataclasses.replace(BRHLParams(), bionic=dataclasses.replace(bionic_leg(), torque_limits=(1e5,) * 3))
    env = make(trials=2, params=strong, distribution=NOMINAL)
    actions = np.concatenate([np.ones((N, 3), np.float32), np.zeros((N, 3), np.float32)])
    run = _run(env, 0, actions)
    end = next(i for i, info in enumerate(run["info"][1:]) if "trial" in info)
    info = run["info"][1 + end]
    n = info["trial"]["steps"]
    assert end == n - 1 < N - 1 and info["trial_blown_up"] and info["termination_reason"]
    assert not run["terminated"][end]  # the experiment goes on
    last = info["reward_tracking"] + info["reward_effort"]
    assert info["trial_held_reward"] == pytest.approx((N - n) * last)
    assert run["reward"][end] == pytest.approx((N - n + 1) * last)
    assert info["trial_return"] == pytest.approx(sum(run["reward"][:end + 1]))
    # E_RMS as the board scores a blown-up trial: its last error held to the trial's end
    assert info["trial_rms_deg"] == record_of(1, info["trial"], 0.0, N, 4).rms_deg
    assert info["trial_rms_deg"] > 0 and np.isfinite(info["trial_rms_deg"])
    # trial 2 starts from the same state and remembers the blow-up's last error, held
    nxt = run["obs"][1 + end]
    assert nxt[-1] == 1.0 and nxt[-2] == 0.0 and info["trial_index"] == 1
    assert np.array_equal(nxt[:6], run["obs"][0][:6])
    # the experiment still ends after its K-th trial, as terminated
    assert run["terminated"][-1] and sum("trial" in i for i in run["info"][1:]) == 2
    assert np.isfinite(run["reward"]).all() and np.isfinite(np.array(run["obs"])).all()


def test_a_non_finite_blow_up_pays_the_worst_step_and_leaves_no_nan(make, monkeypatch) -> None:
    env = make(trials=2, distribution=NOMINAL)
    env.reset(seed=0)
    real = env.track.step

    def blow_up(action):  # a non-finite state after the third step, as PyBullet can end in
        obs, reward, terminated, truncated, info = real(action)
        if info["time"] < 0.015 - 1e-9:
            return obs, reward, terminated, truncated, info
        obs = obs.copy()
        obs[0:6] = np.nan
        info["trial"] = {"steps": 3, "error": np.full((3, 3), 0.1), "rms_deg": float("nan")}
        return obs, float("nan"), True, False, info

    monkeypatch.setattr(env.track, "step", blow_up)
    rewards = [env.step(np.zeros(3, np.float32))[1] for _ in range(2)]
    obs, reward, terminated, _, info = env.step(np.zeros(3, np.float32))
    worst = -(10.0 * 3 * (2 * np.pi) ** 2 + 0.01 * 3)
    assert info["trial_blown_up"] and not terminated and reward == pytest.approx((N - 3 + 1) * worst)
    assert info["trial_return"] == pytest.approx(sum(rewards) + reward)
    assert np.isfinite(obs).all() and obs[-1] == 1.0  # trial 2 has begun, its memory finite
    assert info["trial_rms_deg"] == pytest.approx(np.degrees(0.1))


def test_copies_continue_the_experiment_bit_for_bit(make) -> None:
    env = make(trials=2, distribution=MISMATCH_WARPED)
    env.reset(seed=2)
    actions = _actions(2, 2 * N)
    for a in actions[:N + 7]:  # into trial 2
        env.step(a)
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    rest = [[e.step(a)[:3] for a in actions[N + 7:]] for e in (env, *twins)]
    for twin in rest[1:]:
        for (o1, r1, d1), (o2, r2, d2) in zip(rest[0], twin, strict=True):
            assert np.array_equal(o1, o2) and r1 == r2 and d1 == d2
    assert rest[0][-1][2]
    for twin in twins:
        twin.close()


def _table_rows(title: str) -> list[list[str]]:
    doc = BRHLExperimentEnv.__doc__
    start = doc.index(f"## {title}")
    section = doc[start:doc.find("\n    ## ", start + 3)]
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in section.splitlines()
            if line.strip().startswith("|") and not set(line.strip()) <= set("|- ")]
    return rows[1:]


def test_the_docstring_tables_are_the_signature_and_the_space(make) -> None:
    import inspect

    sig = inspect.signature(BRHLExperimentEnv.__init__).parameters
    rows = _table_rows("Arguments")
    assert [r[0].strip("`") for r in rows] == [p for p in sig if p != "self"]
    numeric = {r[0].strip("`"): float(r[1]) for r in rows if re.fullmatch(r"[\d.]+", r[1])}
    assert set(numeric) == {"trials", "period", "control_dt", "tracking_weight", "effort_weight"}
    assert all(sig[name].default == value for name, value in numeric.items())
    assert sig["leads"].default == (0, 3) and sig["distribution"].default is TRAINING_DISTRIBUTION
    env = make(trials=2, leads=(0, 3, 5))
    obs_rows = _table_rows("Observation Space")
    size = 32 + 6 * 3 + 2
    assert env.observation_space.shape == (size,) and obs_rows[-1][0] == "33 + 6 L" and obs_rows[-2][0] == "32 + 6 L"
    for i, (_index, _what, bounds, _unit) in zip((size - 2, size - 1), obs_rows[-2:], strict=True):
        assert bounds == "[0, 1]" and env.observation_space.low[i] == 0 and env.observation_space.high[i] == 1
    np.testing.assert_array_equal(env.observation_space.high[:32], env.track.observation_space.high)
    np.testing.assert_array_equal(env.observation_space.high[32:size - 2], np.tile(
        np.float32([2 * np.pi] * 3 + [1.0] * 3), 3))


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"trials": 0}, "trials"), ({"trials": True}, "trials"), ({"trials": 2.0}, "trials"),
    ({"distribution": "train-v0"}, "distribution"), ({"params": "nominal"}, "params"),
    ({"leads": (-1,)}, "leads"), ({"leads": 3}, "leads"), ({"period": -0.8}, "period"),
    ({"reference": "bogus"}, "reference"), ({"effort_penalty": "size"}, "effort_penalty"),
    ({"render_mode": "human"}, "render_mode"),
    ({"distribution": dataclasses.replace(TRAINING_DISTRIBUTION, gaits=(
        GaitFamily("deep_knee", offset_deg=((0, 0), (-5, 0), (0, 0))),))}, "deep_knee"),
])
def test_bad_arguments_name_themselves(kwargs: dict, name: str) -> None:
    with pytest.raises(ArgumentError, match=name):
        BRHLExperimentEnv(**kwargs)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"num_envs": 0}, "num_envs"), ({"vectorization_mode": "threads"}, "vectorization_mode"),
    ({"env_kwargs": [("trials", 2)]}, "env_kwargs"),
])
def test_bad_vector_arguments_name_themselves(kwargs: dict, name: str) -> None:
    with pytest.raises(ArgumentError, match=name):
        make_experiment_vec(**kwargs)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_eight_experiments_side_by_side(mode: str) -> None:
    vec = make_experiment_vec(8, vectorization_mode=mode, env_kwargs={"trials": 2})
    try:
        obs, info = vec.reset(seed=0)
        assert obs.shape == (8, 46) and vec.single_observation_space.shape == (46,)
        assert len({(p, s) for p, s in zip(info["task"]["plant"], info["task"]["seed"], strict=True)}) == 8
        actions = np.random.default_rng(0).uniform(-0.2, 0.2, (5, 8, 3)).astype(np.float32)
        for a in actions:
            obs, reward, terminated, truncated, _ = vec.step(a)
        assert obs.shape == (8, 46) and reward.shape == (8,) and np.isfinite(reward).all()
        assert not terminated.any() and not truncated.any()
        np.testing.assert_allclose(obs[:, -1], 0.5)
    finally:
        vec.close()


def test_stable_baselines3_vectorizes_it_across_a_trial_end() -> None:
    env_util = pytest.importorskip("stable_baselines3.common.env_util")
    vec = env_util.make_vec_env("BRHL/Experiment-v0", n_envs=2, seed=0, env_kwargs={"trials": 1})
    try:
        assert vec.reset().shape == (2, 46)
        for _ in range(N):
            obs, reward, done, infos = vec.step(np.zeros((2, 3), np.float32))
        assert done.all() and all("terminal_observation" in i and i["trial_rms_deg"] > 0 for i in infos)
        np.testing.assert_allclose(obs[:, -1], 1.0)  # the next experiments' first trial (K = 1)
    finally:
        vec.close()


def test_a_gait_family_on_another_data_set(tmp_path, make) -> None:
    from brhl_gym.gait import winter_gait_path

    lines = [line for line in winter_gait_path().read_text().splitlines() if not line.startswith("#")]
    header, rows = lines[0].split(","), [list(map(float, line.split(","))) for line in lines[1:]]
    hip = header.index("hip_flex_deg")
    for row in rows:
        row[hip] += 3.0
    path = tmp_path / "other_gait.csv"
    path.write_text("\n".join([",".join(header)] + [",".join(map(str, r)) for r in rows]) + "\n")
    other = ExperimentDistribution("other", plants=(PlantFamily("nominal"),),
                                   gaits=(GaitFamily("other_warped", gait=str(path), warp=0.1),))
    env = make(trials=1, distribution=other)
    obs, info = env.reset(seed=0)
    assert info["task"]["gait"] == "other_warped" and str(path) in env.track.gait.source
    winter = gym.make("BRHL/Track-v0")
    np.testing.assert_allclose(obs[27], winter.reset(seed=0)[0][27] + np.radians(3.0), atol=1e-6)  # planned hip
    winter.close()
