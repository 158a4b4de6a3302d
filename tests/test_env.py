"""``BRHL/Track-v0``: the Gymnasium contract, the class docstring as the spec, physics and disturbances."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from rollout import run

from brhl_gym.envs.track import BRHLTrackEnv
from brhl_gym.errors import ActionError, ArgumentError, TrialOverError
from brhl_gym.noise import InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.robot import fourbar
from brhl_gym.robot.params import BRHLParams, bionic_leg

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
N_STEPS, DT, PERIOD, DELAY_STEPS = 160, 0.005, 0.8, 80
NOISY = (TorqueNoise(std_nm=2.0), SensorNoise(std_rad=0.002))


# -- helpers ------------------------------------------------------------------------------------------
def random_actions(n: int = N_STEPS, dim: int = 3, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    return (scale * np.random.default_rng(seed).uniform(-1.0, 1.0, (n, dim))).astype(np.float32)


def rollout(env: gym.Env, actions) -> dict:
    """Step ``env`` with ``actions`` until it ends or they run out."""
    out = {"obs": [], "reward": [], "terminated": [], "truncated": [], "info": []}
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        for key, value in zip(out, (obs, reward, terminated, truncated, info), strict=True):
            out[key].append(value)
        if terminated or truncated:
            break
    out["obs"] = np.array(out["obs"])
    out["reward"] = np.array(out["reward"])
    return out


def trial_of(run: dict) -> dict:
    return run["info"][-1]["trial"]


def assert_identical(a, b, where: str = "") -> None:
    """Bit-identical nested dicts / lists / arrays / scalars."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            assert_identical(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_identical(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b), where
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def _connections() -> set[int]:
    """The connected PyBullet client ids (ids are small integers, reused after a disconnect)."""
    return {c for c in range(64) if pb.isConnected(c)}


def obs_hash(obs: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(obs, dtype=np.float32).tobytes()).hexdigest()


# -- Gymnasium / SB3 checkers, rendering ---------------------------------------------------------------
def test_gymnasium_check_env_no_warning(make_env) -> None:
    env = make_env()
    # render check skipped: "human" opens PyBullet's GUI, which needs a display (the constructor refuses it on
    # a headless machine, see test_human_render_needs_a_display); "rgb_array" is checked on its own below.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_sb3_check_env_no_warning(make_env) -> None:
    sb3_check_env = pytest.importorskip("stable_baselines3.common.env_checker").check_env

    env = make_env()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(env.unwrapped, warn=True)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the DISPLAY check is Linux-only")
def test_human_render_needs_a_display(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    before = _connections()
    with pytest.raises(ArgumentError, match="DISPLAY") as exc:
        gym.make("BRHL/Track-v0", render_mode="human")
    assert "rgb_array" in str(exc.value)
    assert _connections() == before  # refused before any PyBullet client was opened


def test_render_mode_is_validated() -> None:
    with pytest.raises(ArgumentError, match="render_mode"):
        BRHLTrackEnv(render_mode="ascii")  # not through gym.make, which warns about the mode first


def test_rgb_array_render(make_env) -> None:
    env = make_env(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # not a constant image: the robot is drawn
    sim = env.unwrapped.sim
    sim.reset_state(np.array([0.9, 1.2, 0.3, -0.5, 1.0, -0.3]), np.zeros(6))
    img2 = env.render()
    assert img2.shape == img.shape
    assert np.count_nonzero(np.any(img != img2, axis=2)) > 100  # another pose, another picture
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame = env_render_passive_checker(env.unwrapped)
    assert np.array_equal(frame, img2)


def test_render_without_mode_returns_none(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    assert env.unwrapped.render() is None


# -- episode structure --------------------------------------------------------------------------------
def test_episode_is_one_trial_then_truncated(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    run = rollout(env, np.zeros((N_STEPS + 5, 3), np.float32))
    assert len(run["obs"]) == N_STEPS
    assert run["truncated"] == [False] * (N_STEPS - 1) + [True]
    assert not any(run["terminated"])
    assert all("trial" not in info for info in run["info"][:-1])
    trial = trial_of(run)
    assert math.isfinite(trial["rms_deg"]) and trial["completed"] and trial["steps"] == N_STEPS
    assert [info["time"] for info in run["info"]] == pytest.approx(DT * np.arange(1, N_STEPS + 1), abs=1e-12)
    with pytest.raises(TrialOverError):
        env.unwrapped.step(np.zeros(3))


def test_iteration_counter(make_env) -> None:
    env = make_env()
    zeros = np.zeros((N_STEPS, 3), np.float32)
    _, info = env.reset(seed=0)
    assert info["iteration"] == 1
    run = rollout(env, zeros[:3])
    assert [i["iteration"] for i in run["info"]] == [1, 1, 1]
    assert env.reset()[1]["iteration"] == 2  # an interrupted trial still counts
    assert env.reset()[1]["iteration"] == 3
    assert trial_of(rollout(env, zeros))["iteration"] == 3
    assert env.reset(seed=0)[1]["iteration"] == 1
    assert env.reset(options={"new_experiment": True})[1]["iteration"] == 1
    assert env.reset()[1]["iteration"] == 2


def test_previous_trial_dict_is_not_overwritten(make_env) -> None:
    env = make_env(disturbances=(TorqueNoise(std_nm=2.0),))
    env.reset(seed=0)
    first = trial_of(rollout(env, np.zeros((N_STEPS, 3), np.float32)))
    saved = {k: v.copy() for k, v in first.items() if isinstance(v, np.ndarray)}
    env.reset()
    second = trial_of(rollout(env, np.zeros((N_STEPS, 3), np.float32)))
    assert not np.array_equal(first["q"], second["q"])  # a new noise realization
    for k, v in saved.items():
        assert np.array_equal(first[k], v), k


@pytest.mark.parametrize("period", [0.6, 1.0])
def test_non_default_period_ends_with_the_trial(make_env, period: float) -> None:
    n = round(period / DT)
    env = make_env(period=period, max_episode_steps=n)
    env.reset(seed=0)
    run = rollout(env, np.zeros((n, 3), np.float32))
    assert len(run["obs"]) == n
    assert run["truncated"][-1] and not any(run["truncated"][:-1])
    assert run["info"][-1]["trial"]["steps"] == n
    # the unwrapped env says so itself
    raw = env.unwrapped
    raw.reset(seed=0)
    ends = [raw.step(np.zeros(3, np.float32))[3] for _ in range(n)]
    assert ends[-1] and not any(ends[:-1])


def test_trial_cut_by_a_short_time_limit_is_reported(make_env) -> None:
    env = make_env(period=1.0)  # the registered TimeLimit of 160 steps is shorter than the 200-step trial
    env.reset(seed=0)
    run = rollout(env, np.zeros((200, 3), np.float32))
    assert len(run["obs"]) == 160 and "trial" not in run["info"][-1]
    with pytest.warns(UserWarning, match="max_episode_steps=200"):
        env.reset()


# -- the docstring is the spec -------------------------------------------------------------------------
def _section(title: str) -> str:
    doc = BRHLTrackEnv.__doc__
    start = doc.index(f"## {title}")
    end = doc.find("\n    ## ", start + 3)
    return doc[start:end]


def _table_rows(section: str) -> list[list[str]]:
    rows = []
    for line in section.splitlines():
        line = line.strip()
        if line.startswith("|") and not set(line) <= set("|- "):
            rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows[1:]  # without the header


def _bound(text: str) -> float:
    assert text.startswith("+-"), text
    return math.pi if text[2:] == "pi" else float(text[2:])


def test_docstring_observation_table_matches_the_space(make_env) -> None:
    env = make_env()
    rows = _table_rows(_section("Observation Space"))
    assert len(rows) == 11
    covered: list[int] = []
    high = env.observation_space.high
    for index, _what, bounds, _unit in rows:
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", index)
        assert m, index
        lo, hi = int(m[1]), int(m[2] or m[1])
        covered += list(range(lo, hi + 1))
        np.testing.assert_array_equal(high[lo:hi + 1], np.float32(_bound(bounds)))
    assert sorted(covered) == list(range(32)) and len(covered) == 32
    assert env.observation_space.shape == (32,)
    np.testing.assert_array_equal(env.observation_space.low, -high)


def test_docstring_action_table_matches_the_limits(params: BRHLParams) -> None:
    rows = _table_rows(_section("Action Space"))
    assert [int(r[0]) for r in rows] == list(range(6))
    limits = [float(r[2]) for r in rows]
    assert limits == [*params.bionic.torque_limits, *params.artificial.torque_limits]


def test_docstring_argument_defaults_match_the_signature() -> None:
    import inspect

    sig = inspect.signature(BRHLTrackEnv.__init__).parameters
    rows = _table_rows(_section("Arguments"))
    assert [r[0].strip("`") for r in rows] == [p for p in sig if p != "self"]
    numeric = {r[0].strip("`"): float(r[1]) for r in rows if re.fullmatch(r"[\d.]+", r[1])}
    assert numeric and all(sig[name].default == value for name, value in numeric.items())
    import ast

    literal = {r[0].strip("`"): ast.literal_eval(r[1].strip("`")) for r in rows
               if re.fullmatch(r'``(".*"|None|\(\))``', r[1])}
    assert {"gait", "reference", "actuated", "disturbances", "render_mode"} <= set(literal)
    assert all(sig[name].default == value for name, value in literal.items())


# -- observation contents -------------------------------------------------------------------------------
def test_observation_is_clipped_to_its_bounds(make_env) -> None:
    env = make_env()
    u = env.unwrapped
    env.reset(seed=0)
    sim = u.sim
    # the artificial hip and the bionic ankle beyond +-pi (and beyond their joint limits, which hold them there)
    pb.resetJointState(sim.body, sim.joint["a_hip"], 4.0, 0.0, physicsClientId=sim.client)
    pb.resetJointState(sim.body, sim.joint["b_ankle"], -4.0, 0.0, physicsClientId=sim.client)
    obs, *_ = env.step(np.zeros(3, np.float32))
    s = sim.read()
    assert s.q[0] > math.pi and s.q[5] < -math.pi
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert obs[21] == env.observation_space.high[21] == np.float32(math.pi)
    assert obs[2] == env.observation_space.low[2] == -np.float32(math.pi)
    # everything within bounds is the float32 of the value read back
    np.testing.assert_array_equal(obs[[0, 1, 3, 4, 22, 23, 25, 26]],
                                  np.float32([s.q[3], s.q[4], s.qd[3], s.qd[4], s.q[1], s.q[2], s.qd[1], s.qd[2]]))


def test_initial_observation(make_env) -> None:
    env = make_env()
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    s = u.sim.read()
    f32 = {"rtol": 1e-6, "atol": 1e-6}
    np.testing.assert_allclose(obs[0:3], s.q[3:], **f32)
    np.testing.assert_allclose(obs[3:6], s.qd[3:], **f32)
    np.testing.assert_allclose(obs[21:24], s.q[:3], **f32)
    np.testing.assert_allclose(obs[24:27], s.qd[:3], **f32)
    np.testing.assert_allclose(obs[27:30], u.gait.angles(0.0), **f32)
    np.testing.assert_allclose(obs[30:32], [0.0, 1.0], **f32)
    # the bionic leg starts half a period behind, on its reference, which previews the delayed plan
    np.testing.assert_allclose(obs[6:9], u.gait.angles(-PERIOD / 2), **f32)
    np.testing.assert_allclose(obs[9:12], u.gait.velocities(-PERIOD / 2), **f32)
    for k, sl in ((2, slice(12, 15)), (5, slice(15, 18)), (10, slice(18, 21))):
        np.testing.assert_allclose(obs[sl], u.gait.angles(k * DT - PERIOD / 2), **f32)
    np.testing.assert_allclose(obs[0:3], obs[6:9], **f32)
    np.testing.assert_allclose(obs[21:24], obs[27:30], **f32)


def test_observation_during_the_trial(make_env) -> None:
    env = make_env()
    u = env.unwrapped
    env.reset(seed=0)
    run = rollout(env, random_actions(scale=0.2))
    for n, (obs, info) in enumerate(zip(run["obs"], run["info"], strict=True), start=1):
        t = n * DT
        np.testing.assert_allclose(obs[27:30], u.gait.angles(t), atol=1e-6)
        np.testing.assert_allclose(obs[30:32], [math.sin(2 * math.pi * t / PERIOD), math.cos(2 * math.pi * t / PERIOD)],
                                   atol=1e-6)
        assert obs[1] == pytest.approx(info["knee_angle"], abs=1e-6)
    trial = trial_of(run)
    # the bionic reference in the observation: the plan shifted by half a period until the master's own
    # measurement half a period earlier exists (steps 81..160: the state after step n - 80)
    for n, obs in enumerate(run["obs"], start=1):
        expected = u.gait.angles(n * DT - PERIOD / 2) if n <= 80 else trial["q_measured"][n - 81, :3]
        np.testing.assert_allclose(obs[6:9], expected, atol=1e-6)
    np.testing.assert_allclose(run["obs"][:, 0:3], trial["q_measured"][:, 3:], atol=1e-6)
    np.testing.assert_allclose(run["obs"][:, 21:24], trial["q_measured"][:, :3], atol=1e-6)
    np.testing.assert_allclose(run["obs"][:, 3:6], trial["qd"][:, 3:], atol=1e-5)


# -- rewards and info -------------------------------------------------------------------------------------
def test_reward_is_tracking_plus_effort(make_env) -> None:
    env = make_env(disturbances=NOISY)
    env.reset(seed=0)
    actions = random_actions(seed=1) * 1.5  # some out of range: the effort uses the clipped action
    run = rollout(env, actions)
    assert len(run["info"]) == N_STEPS
    for a, r, info in zip(actions, run["reward"], run["info"], strict=True):
        assert r == info["reward_tracking"] + info["reward_effort"]
        e = info["tracking_error"]
        assert info["reward_tracking"] == pytest.approx(-10.0 * float(np.sum(e ** 2)), rel=1e-12)
        c = np.clip(a.astype(np.float64), -1, 1)
        assert info["reward_effort"] == pytest.approx(-0.01 * float(np.sum(c ** 2)), rel=1e-12)
        assert info["action_clipped"] == int(np.count_nonzero(np.abs(a) > 1))
        assert info["reward_tracking"] <= 0 and info["reward_effort"] <= 0


def test_effort_beyond_a_reference_and_the_input_change(make_env) -> None:
    """The two effort options against numpy's sums; neither moves the physics or the tracking term."""
    actions = random_actions(seed=2) * 1.5
    reference = random_actions(seed=3, scale=0.5).astype(np.float64)
    runs = {}
    for name, kwargs in (("action", {}), ("reference", {"effort_reference": reference}),
                         ("change", {"effort_penalty": "change"})):
        env = make_env(effort_weight=0.5, **kwargs)
        env.reset(seed=0)
        runs[name] = rollout(env, actions)
    clipped = np.clip(actions.astype(np.float64), -1, 1)
    beyond = np.array([i["reward_effort"] for i in runs["reference"]["info"]])
    np.testing.assert_allclose(beyond, -0.5 * np.sum((clipped - reference) ** 2, axis=1), rtol=1e-12)
    change = np.array([i["reward_effort"] for i in runs["change"]["info"]])
    previous = np.vstack([clipped[:1], clipped[:-1]])  # the first step costs nothing
    np.testing.assert_allclose(change, -0.5 * np.sum((clipped - previous) ** 2, axis=1), rtol=1e-12, atol=0)
    assert change[0] == 0.0 and np.all(change[1:] < 0)
    for name in ("reference", "change"):
        assert_identical(trial_of(runs[name]), trial_of(runs["action"]), name)
        assert [i["reward_tracking"] for i in runs[name]["info"]] == \
            [i["reward_tracking"] for i in runs["action"]["info"]]
    # the previous action of "change" restarts with each trial
    env = make_env(effort_penalty="change")
    env.reset(seed=0)
    rollout(env, actions)
    env.reset()
    assert env.step(actions[0])[4]["reward_effort"] == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"effort_penalty": "torque"}, "effort_penalty"),
    ({"effort_reference": np.zeros((10, 3))}, "effort_reference"),
    ({"effort_reference": np.full((N_STEPS, 3), np.nan)}, "effort_reference"),
    ({"effort_reference": "zeros"}, "effort_reference"),
    ({"effort_reference": np.zeros((N_STEPS, 3)), "effort_penalty": "change"}, "effort_reference"),
])
def test_effort_options_name_a_bad_argument(kwargs, match) -> None:
    with pytest.raises(ArgumentError, match=match):
        BRHLTrackEnv(**kwargs)


def test_reward_weights(make_env) -> None:
    env = make_env(tracking_weight=2.5, effort_weight=0.5)
    env.reset(seed=0)
    a = np.array([0.3, -0.4, 0.5], np.float32)
    _, r, _, _, info = env.step(a)
    e = info["tracking_error"]
    assert info["reward_tracking"] == pytest.approx(-2.5 * float(e @ e), rel=1e-12)
    assert info["reward_effort"] == pytest.approx(-0.5 * float(np.sum(a.astype(float) ** 2)), rel=1e-12)


def test_info_consistency(make_env, params: BRHLParams) -> None:
    env = make_env()
    u = env.unwrapped
    env.reset(seed=0)
    run = rollout(env, random_actions(seed=2, scale=0.3))
    (x1, z1), (x2, z2) = params.bionic.damper_axis
    for n, info in enumerate(run["info"], start=1):
        np.testing.assert_allclose(info["master_error"], u.gait.angles(n * DT) - trial_of(run)["q"][n - 1, :3],
                                   atol=1e-12)
        ix, iz = info["icr"]
        d = abs((x2 - x1) * (iz - z1) - (z2 - z1) * (ix - x1)) / math.hypot(x2 - x1, z2 - z1)
        assert info["d_icr"] == pytest.approx(d, rel=1e-12)
        # the force a damper on that lever needs for the drive torque: T2 r / D_icr, r from the linkage itself
        # (PyBullet's drive joint turns about +y, against the anterior bar's counter-clockwise rate)
        r = -fourbar.joint_rates(params.bionic.fourbar, info["knee_angle"], 1.0).anterior
        assert info["damper_force"] == pytest.approx(info["torque"][4] * r / d, rel=1e-5)
        assert info["torque"].shape == (6,)


def test_e_rms_is_the_knee_rms_on_the_002_s_grid(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    run = rollout(env, random_actions(seed=3, scale=0.3))
    trial = trial_of(run)
    grid = np.arange(3, N_STEPS, 4)
    assert len(grid) == 40 and grid[-1] == 159
    np.testing.assert_array_equal(trial["grid"], grid)
    knee_err = np.array([info["tracking_error"][1] for info in run["info"]])  # from the per-step infos
    np.testing.assert_array_equal(trial["error"][:, 1], knee_err)
    expected = math.degrees(math.sqrt(sum(knee_err[i] ** 2 for i in grid) / 40))
    assert trial["rms_deg"] == pytest.approx(expected, rel=1e-12)
    assert trial["rms_deg_joints"]["knee"] == trial["rms_deg"]
    for j, name in enumerate(("hip", "knee", "ankle")):
        e = trial["error"][grid, j]
        assert trial["rms_deg_joints"][name] == pytest.approx(np.degrees(np.sqrt(np.mean(e ** 2))), rel=1e-12)
    # the grid is not every step: the all-steps RMS is a different number
    assert math.degrees(math.sqrt(np.mean(knee_err ** 2))) != pytest.approx(trial["rms_deg"], rel=1e-6)


# -- master-slave coordination --------------------------------------------------------------------------
@pytest.mark.parametrize("disturbances", [(), (SensorNoise(std_rad=0.002),)], ids=["clean", "sensor-noise"])
def test_master_reference_is_the_artificial_leg_delayed(make_env, disturbances) -> None:
    env = make_env(disturbances=disturbances)
    u = env.unwrapped
    env.reset(seed=0)
    q0_measured = u._q_meas[:3].copy()  # the measured artificial angles at step 0 (reset)
    trial = trial_of(rollout(env, random_actions(seed=4, scale=0.3)))
    ref, qm = trial["reference"], trial["q_measured"]
    for n in range(1, N_STEPS + 1):  # trial arrays: index n - 1 is after step n
        if n < DELAY_STEPS:
            np.testing.assert_allclose(ref[n - 1], u.gait.angles(n * DT - 0.4), rtol=0, atol=1e-12)
        elif n == DELAY_STEPS:
            assert np.array_equal(ref[n - 1], q0_measured)
        else:
            assert np.array_equal(ref[n - 1], qm[n - 1 - DELAY_STEPS, :3]), n
    if disturbances:  # the measured, not the true, angles are followed
        assert not np.array_equal(ref[DELAY_STEPS:], trial["q"][:-DELAY_STEPS, :3])


def test_planned_reference_is_the_shifted_gait(make_env) -> None:
    env = make_env(reference="planned")
    u = env.unwrapped
    env.reset(seed=0)
    trial = trial_of(rollout(env, random_actions(seed=4, scale=0.3)))
    t = np.arange(1, N_STEPS + 1) * DT
    np.testing.assert_allclose(trial["reference"], u.gait.angles(t - 0.4), rtol=0, atol=1e-12)
    assert not np.allclose(trial["reference"][DELAY_STEPS:], trial["q"][:-DELAY_STEPS, :3], atol=1e-9)


def test_master_tracks_the_plan(make_env) -> None:
    env = make_env()
    env.reset(seed=0)
    trial = trial_of(rollout(env, random_actions(seed=5)))
    master = trial["master_rms_deg_joints"]
    assert set(master) == {"hip", "knee", "ankle"}
    assert all(0.0 < v < 0.5 for v in master.values()), master


# -- determinism --------------------------------------------------------------------------------------------
def test_same_seed_same_actions_bit_identical(make_env) -> None:
    actions = random_actions(seed=6)
    runs = []
    for _ in range(2):
        env = make_env(disturbances=NOISY)
        obs0, info0 = env.reset(seed=123)
        runs.append((obs0, info0, rollout(env, actions)))
    assert_identical(runs[0], runs[1])
    env.reset(seed=123)  # the same env, reseeded
    assert_identical(runs[0][2], rollout(env, actions))


_SCRIPT = """
import hashlib, sys
import numpy as np, gymnasium as gym
import brhl_gym
from brhl_gym.noise import SensorNoise, TorqueNoise
env = gym.make("BRHL/Track-v0", disturbances=(TorqueNoise(std_nm=2.0), SensorNoise(std_rad=0.002)))
env.reset(seed=123)
actions = np.random.default_rng(6).uniform(-1.0, 1.0, (160, 3)).astype(np.float32)
obs = np.array([env.step(a)[0] for a in actions], dtype=np.float32)
print(hashlib.sha256(np.ascontiguousarray(obs).tobytes()).hexdigest())
"""


def test_determinism_across_processes(make_env) -> None:
    env = make_env(disturbances=NOISY)
    env.reset(seed=123)
    here = obs_hash(rollout(env, random_actions(seed=6))["obs"])
    environ = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    hashes = [subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, check=True,
                             env=environ, cwd=REPO, timeout=120).stdout.split()[-1] for _ in range(2)]
    assert hashes == [here, here]


# -- disturbances --------------------------------------------------------------------------------------------
def test_zero_level_disturbances_are_bit_identical_to_none(make_env) -> None:
    zero = (TorqueNoise(std_nm=0.0), SensorNoise(std_rad=0.0), InitialStateError(std_rad=0.0),
            ParameterMismatch(mass_std=0.0, length_std=0.0))
    actions = random_actions(seed=7)
    runs = []
    for d in ((), zero):
        env = make_env(disturbances=d)
        assert env.unwrapped.disturbances == ()
        runs.append((env.reset(seed=5), rollout(env, actions), env.reset(), rollout(env, actions)))
    assert_identical(runs[0], runs[1])


@pytest.mark.parametrize("cls, field", [(TorqueNoise, "std_nm"), (SensorNoise, "std_rad"),
                                        (InitialStateError, "std_rad"), (ParameterMismatch, "mass_std")])
def test_positional_level_is_the_level_or_refused(cls, field: str) -> None:
    # the scenarios of the benchmark write TorqueNoise(5.0): the first positional argument is the level
    d = cls(0.5)
    assert getattr(d, field) == 0.5 and d.active and d.repetitive == (cls is ParameterMismatch)
    with pytest.raises(TypeError):
        cls(*[0.5] * len(cls.levels), True)  # repetitive is keyword-only


def test_repetitive_torque_noise(make_env) -> None:
    actions = random_actions(seed=8, scale=0.5)
    obs = {}
    for repetitive in (True, False):
        env = make_env(disturbances=(TorqueNoise(std_nm=3.0, repetitive=repetitive),))
        env.reset(seed=0)
        first = rollout(env, actions)
        env.reset()
        second = rollout(env, actions)
        obs[repetitive] = (first["obs"], second["obs"])
        assert trial_of(first)["iteration"] == 1 and trial_of(second)["iteration"] == 2
    assert np.array_equal(*obs[True])
    assert not np.array_equal(*obs[False])
    assert np.array_equal(obs[True][0], obs[False][0])  # same seed, same stream: iteration 1 is the same
    noise_applied = trial_of(first)["torque"][:, 3:] - actions * np.array([150.0, 100.0, 30.0])
    assert 2.0 < np.std(noise_applied) < 4.0


def test_undisturbed_iterations_are_identical(make_env) -> None:
    env = make_env()
    actions = random_actions(seed=8, scale=0.5)
    env.reset(seed=0)
    first = rollout(env, actions)
    env.reset()
    assert_identical(trial_of(first) | {"iteration": 0}, trial_of(rollout(env, actions)) | {"iteration": 0})


def test_different_seeds_differ(make_env) -> None:
    env = make_env(disturbances=NOISY)
    actions = random_actions(seed=9)
    env.reset(seed=0)
    a = rollout(env, actions)["obs"]
    env.reset(seed=1)
    b = rollout(env, actions)["obs"]
    assert not np.array_equal(a, b)
    env.reset(options={"new_experiment": True})
    c = rollout(env, actions)["obs"]
    assert not np.array_equal(b, c)


def test_adding_a_disturbance_keeps_the_others_realization(make_env) -> None:
    torque = TorqueNoise(std_nm=2.0)
    variants = [(torque,), (torque, SensorNoise(std_rad=0.002)), (SensorNoise(std_rad=0.002), torque),
                (InitialStateError(std_rad=0.01), torque, ParameterMismatch(mass_std=0.05))]
    noise = []
    for d in variants:
        u = make_env(disturbances=d).unwrapped
        u.reset(seed=42)
        first = np.array(u._torque_noise, dtype=float)
        u.reset()
        noise.append((first, np.array(u._torque_noise, dtype=float)))
    for other in noise[1:]:
        assert np.array_equal(noise[0][0], other[0]) and np.array_equal(noise[0][1], other[1])
    assert not np.array_equal(*noise[0])  # non-repetitive: iteration 2 differs
    assert noise[0][0].shape == (N_STEPS, 3) and 1.5 < noise[0][0].std() < 2.5


def test_initial_state_error(make_env) -> None:
    std = 0.02
    clean = make_env().unwrapped
    obs_clean, _ = clean.reset(seed=0)
    u = make_env(disturbances=(InitialStateError(std_rad=std),)).unwrapped
    diffs = []
    for seed in range(20):
        obs, _ = u.reset(seed=seed)
        err = u._initial_error
        np.testing.assert_allclose(obs[21:24] - obs_clean[21:24], err[:3], atol=2e-6)
        np.testing.assert_allclose(obs[0:3] - obs_clean[0:3], err[3:], atol=2e-6)
        np.testing.assert_array_equal(obs[3:21], obs_clean[3:21])  # velocities, references: unchanged
        diffs.append(np.concatenate([obs[21:24] - obs_clean[21:24], obs[0:3] - obs_clean[0:3]]))
    rms = float(np.sqrt(np.mean(np.square(diffs))))
    assert 0.8 * std < rms < 1.2 * std
    # not repetitive by default: the next iteration starts elsewhere
    first = u.reset(seed=0)[0]
    assert not np.array_equal(first, u.reset()[0])


def _masses(sim) -> dict[str, float]:
    return {link: pb.getDynamicsInfo(sim.body, j, physicsClientId=sim.client)[0] for link, j in sim.link.items()}


def test_parameter_mismatch(make_env, params: BRHLParams) -> None:
    zeros = np.zeros((N_STEPS, 3), np.float32)
    nominal = make_env()
    nominal.reset(seed=0)
    base = trial_of(rollout(nominal, zeros))
    base_err = float(np.sum(base["master_error"] ** 2))
    nominal_masses = _masses(nominal.unwrapped.sim)
    env = make_env(disturbances=(ParameterMismatch(mass_std=0.1),))
    u = env.unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        masses, plant = _masses(u.sim), u._plant
        for leg in ("artificial", "bionic"):
            p = leg[0] + "_"
            for seg in ("thigh", "shank", "foot"):
                assert masses[p + seg] == pytest.approx(getattr(getattr(plant, leg), seg).mass, abs=1e-6)
        changed = [k for k in masses if abs(masses[k] / nominal_masses[k] - 1) > 1e-3]
        assert len(changed) >= 5 and not any("bar" in k for k in changed), changed
        trial = trial_of(rollout(env, zeros))
        assert trial["completed"]
        err = float(np.sum(trial["master_error"] ** 2))
        assert math.isfinite(err) and base_err < err
        assert max(trial["master_rms_deg_joints"].values()) < 2.0
    # repetitive: the same plant in iteration 2, so nothing is reloaded
    body_masses = _masses(u.sim)
    env.reset()
    assert _masses(u.sim) == body_masses
    assert u.params == params  # the nominal model is untouched


def test_length_mismatch_changes_the_urdf(make_env) -> None:
    env = make_env(disturbances=(ParameterMismatch(length_std=0.05),))
    u = env.unwrapped
    env.reset(seed=3)
    sim, plant = u.sim, u._plant
    info = pb.getJointInfo(sim.body, sim.joint["a_knee"], physicsClientId=sim.client)
    com = pb.getDynamicsInfo(sim.body, sim.link["a_thigh"], physicsClientId=sim.client)[3]
    assert com[2] + info[14][2] == pytest.approx(-plant.artificial.thigh.length, abs=1e-6)
    assert plant.artificial.thigh.length != pytest.approx(u.params.artificial.thigh.length, rel=1e-4)
    trial = trial_of(rollout(env, np.zeros((N_STEPS, 3), np.float32)))
    assert trial["completed"] and trial["max_loop_error"] < 1e-3


# -- bad input --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("action, words", [
    ([np.nan, 0.0, 0.0], ("finite",)),
    ([0.0, np.inf, 0.0], ("finite",)),
    ([0.0, 0.0, -np.inf], ("finite",)),
    ([0.0, 0.0], ("shape",)),
    (np.zeros((1, 3)), ("shape",)),
    (0.5, ("shape",)),
    (["a", "b", "c"], ("action",)),
])
def test_bad_actions(make_env, action, words) -> None:
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ActionError) as exc:
        env.step(action)
    assert isinstance(exc.value, ValueError)
    for w in words:
        assert w in str(exc.value)
    env.step(np.zeros(3))  # the env is still usable


def test_out_of_range_actions_are_clipped_and_counted(make_env, params: BRHLParams) -> None:
    env = make_env()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([2.0, -3.0, 0.5]))
    assert info["action_clipped"] == 2
    np.testing.assert_array_equal(info["torque"][3:], np.array([1.0, -1.0, 0.5]) * params.bionic.torque_limits)
    assert info["reward_effort"] == pytest.approx(-0.01 * 2.25, rel=1e-12)
    trial = trial_of(rollout(env, np.zeros((N_STEPS, 3))))
    assert trial["actions_clipped"] == 2
    np.testing.assert_array_equal(trial["action"][0], [1.0, -1.0, 0.5])


@pytest.mark.parametrize("kwargs, exc_type, words", [
    ({"period": 0}, ArgumentError, ("period",)),
    ({"period": -1}, ArgumentError, ("period",)),
    ({"period": float("nan")}, ArgumentError, ("period",)),
    ({"period": 0.8031}, ArgumentError, ("period", "multiple")),
    ({"control_dt": 0.003}, ArgumentError, ("multiple", "control_dt")),
    ({"physics_dt": 0.002}, ArgumentError, ("physics_dt",)),
    ({"physics_dt": 0.0003}, ArgumentError, ("physics_dt", "multiple")),
    ({"delay": 0.8}, ArgumentError, ("delay",)),
    ({"delay": 0.0}, ArgumentError, ("delay",)),
    ({"reference": "foo"}, ArgumentError, ("reference", "master", "planned")),
    ({"actuated": "x"}, ArgumentError, ("actuated", "bionic", "all")),
    ({"tracking_weight": -1.0}, ArgumentError, ("tracking_weight",)),
    ({"solver_iterations": 0}, ArgumentError, ("solver_iterations",)),
    ({"solver_residual": 0.0}, ArgumentError, ("solver_residual", "positive")),
    ({"solver_residual": float("inf")}, ArgumentError, ("solver_residual", "finite")),
    ({"solver_residual": "1e-4"}, ArgumentError, ("solver_residual", "m/s")),
    ({"solver_residual": True}, ArgumentError, ("solver_residual",)),
    ({"disturbances": ("noise",)}, ArgumentError, ("disturbances",)),
    ({"params": "nominal"}, ArgumentError, ("params",)),
    ({"gait": "/no/such.csv"}, FileNotFoundError, ("gait", "/no/such.csv")),
])
def test_bad_constructor_arguments(kwargs, exc_type, words) -> None:
    with pytest.raises(exc_type) as exc:
        gym.make("BRHL/Track-v0", **kwargs)
    if exc_type is ArgumentError:
        assert isinstance(exc.value, ValueError)
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_unknown_keyword_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="bogus"):
        gym.make("BRHL/Track-v0", bogus=1)


def test_unknown_reset_option(make_env) -> None:
    env = make_env()
    with pytest.raises(ArgumentError, match="bogus") as exc:
        env.reset(options={"bogus": 1})
    assert "new_experiment" in str(exc.value)


# -- physics ------------------------------------------------------------------------------------------
def test_physics_blow_up_terminates_and_the_env_recovers(make_env) -> None:
    strong = dataclasses.replace(BRHLParams(), bionic=dataclasses.replace(bionic_leg(), torque_limits=(1e5,) * 3))
    env = make_env(params=strong)
    env.reset(seed=0)
    run = rollout(env, np.ones((N_STEPS, 3), np.float32))
    assert run["terminated"][-1] and len(run["obs"]) < N_STEPS
    assert not any(run["terminated"][:-1]) and not any(run["truncated"])
    info = run["info"][-1]
    reason = info["termination_reason"]
    assert isinstance(reason, str) and reason
    trial = info["trial"]
    assert trial["completed"] is False and trial["termination_reason"] == reason
    assert trial["steps"] == len(run["obs"]) == len(trial["q"])
    with pytest.raises(TrialOverError):
        env.unwrapped.step(np.zeros(3))
    env.reset()
    run = rollout(env, np.zeros((N_STEPS, 3), np.float32))
    assert len(run["obs"]) == N_STEPS and not any(run["terminated"]) and run["truncated"][-1]
    assert max(i["loop_error"] for i in run["info"]) < 1e-3
    assert np.all(np.isfinite(run["obs"]))


def test_terminal_observation_is_of_the_terminating_step(make_env) -> None:
    strong = dataclasses.replace(BRHLParams(), bionic=dataclasses.replace(bionic_leg(), torque_limits=(1e5,) * 3))
    env = make_env(params=strong)
    env.reset(seed=0)
    run = rollout(env, np.ones((N_STEPS, 3), np.float32))
    obs, info = run["obs"][-1], run["info"][-1]
    assert run["terminated"][-1]
    t = info["time"]
    np.testing.assert_allclose(obs[30:32], [math.sin(2 * math.pi * t / PERIOD), math.cos(2 * math.pi * t / PERIOD)],
                               atol=1e-6)
    np.testing.assert_allclose(obs[27:30], env.unwrapped.gait.angles(t), atol=1e-6)


def test_loop_closure_under_pd_control(make_env, params: BRHLParams) -> None:
    env = make_env()
    obs, _ = env.reset(seed=0)
    kp, kd = np.array([600.0, 300.0, 60.0]), np.array([30.0, 10.0, 3.0])
    limits = np.array(params.bionic.torque_limits)
    loop, knee, done = [], [], False
    while not done:
        tau = kp * (obs[6:9] - obs[0:3]) + kd * (obs[9:12] - obs[3:6])
        obs, _, terminated, truncated, info = env.step(np.clip(tau / limits, -1, 1).astype(np.float32))
        loop.append(info["loop_error"])
        knee.append(info["knee_angle"])
        done = terminated or truncated
    assert not terminated and len(loop) == N_STEPS
    assert max(loop) < 1e-3
    trial = info["trial"]
    assert trial["max_loop_error"] == max(loop)
    np.testing.assert_array_equal(trial["loop_error"], loop)
    # PyBullet's joint stops are soft: allow 0.5 deg past the knee's limits
    lo, hi = params.bionic.joint_limits[1]
    assert lo - 0.5 * math.pi / 180 <= min(knee) and max(knee) <= hi
    assert max(knee) - min(knee) > 1.0  # a whole gait cycle of knee motion
    assert trial["rms_deg"] < 10.0  # PD tracks, if coarsely


def test_actuated_all(make_env) -> None:
    env = make_env(actuated="all")
    assert env.action_space.shape == (6,)
    with pytest.raises(ActionError, match="shape"):
        env.reset(seed=0)
        env.step(np.zeros(3))
    env.reset(seed=0)
    run = rollout(env, np.zeros((N_STEPS, 6), np.float32))
    trial = trial_of(run)
    assert np.array_equal(trial["torque"], np.zeros((N_STEPS, 6)))  # the master is off
    assert trial["action"].shape == (N_STEPS, 6)
    default = make_env()
    default.reset(seed=0)
    base = trial_of(rollout(default, np.zeros((N_STEPS, 3), np.float32)))
    for joint in ("hip", "knee"):
        assert trial["master_rms_deg_joints"][joint] > 5.0
        assert trial["master_rms_deg_joints"][joint] > 50 * base["master_rms_deg_joints"][joint]
    # and the artificial torques of an action are its limits
    env.reset(seed=0)
    info = env.step(np.array([0, 0, 0, 1.0, -0.5, 0.25], np.float32))[4]
    np.testing.assert_array_equal(info["torque"][:3], [250.0, -50.0, 7.5])


# -- vectorization, resources ----------------------------------------------------------------------------
def test_vector_envs_sync_and_async_agree() -> None:
    actions = np.random.default_rng(11).uniform(-1, 1, (5, 2, 3)).astype(np.float32)
    obs = {}
    for mode in ("sync", "async"):
        venv = gym.make_vec("BRHL/Track-v0", num_envs=2, vectorization_mode=mode,
                            disturbances=(TorqueNoise(std_nm=2.0),))
        try:
            o, _ = venv.reset(seed=[3, 4])
            seq = [o]
            for a in actions:
                o, r, term, trunc, _ = venv.step(a)
                assert o.shape == (2, 32) and r.shape == (2,) and not term.any() and not trunc.any()
                seq.append(o)
        finally:
            venv.close()
        obs[mode] = np.array(seq)
    assert np.array_equal(obs["sync"], obs["async"])
    assert not np.array_equal(obs["sync"][:, 0], obs["sync"][:, 1])


def test_make_close_cycles_leave_no_connection() -> None:
    before = _connections()
    clients = []
    for _ in range(20):
        env = gym.make("BRHL/Track-v0")
        env.reset(seed=0)
        env.step(np.zeros(3, np.float32))
        cid = env.unwrapped.sim.client
        assert pb.isConnected(cid)
        clients.append(cid)
        env.close()
        assert not pb.isConnected(cid)
        env.close()  # twice is fine
    assert not any(pb.isConnected(c) for c in set(clients))
    assert _connections() == before


@pytest.mark.slow
def test_a_thousand_make_close_cycles_leak_neither_clients_nor_memory() -> None:
    def rss_mb() -> float:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        pytest.skip("no /proc/self/status")

    env = gym.make("BRHL/Track-v0")
    env.reset(seed=0)
    env.close()
    before, clients = rss_mb(), set()
    for i in range(1000):
        env = gym.make("BRHL/Track-v0")
        env.reset(seed=i)
        env.step(np.zeros(3, np.float32))
        clients.add(env.unwrapped.sim.client)
        env.close()
    assert not any(pb.isConnected(physicsClientId=c) for c in clients)
    assert max(clients) < 2  # ids are reused: none of the 1000 clients was left connected
    assert rss_mb() - before < 50.0


def test_the_default_solver_residual_is_pybullets_own(monkeypatch) -> None:
    """Setting ``solver_residual`` to its default changes nothing: the run equals one where the env never
    sets PyBullet's threshold (so results from before the argument existed still hold)."""
    default = gym.make("BRHL/Track-v0")
    original = pb.setPhysicsEngineParameter

    def without_threshold(**kwargs):
        kwargs.pop("solverResidualThreshold", None)
        return original(**kwargs)

    monkeypatch.setattr(pb, "setPhysicsEngineParameter", without_threshold)
    untouched = gym.make("BRHL/Track-v0")
    monkeypatch.undo()
    coarse = gym.make("BRHL/Track-v0", solver_residual=1e-3)
    try:
        runs = []
        for env in (default, untouched, coarse):
            env.reset(seed=0)
            runs.append(run(env, random_actions(100, scale=0.6)))
        assert data_equivalence(runs[0], runs[1], exact=True)
        # the argument reaches PyBullet: a coarser threshold stops the solver earlier and moves the joints
        assert not data_equivalence(runs[0], runs[2], exact=True)
    finally:
        for env in (default, untouched, coarse):
            env.close()
