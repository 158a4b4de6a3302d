"""The held-out suite's disturbances: actuator delay, torque bias, joint friction and a payload on the shank.

Each is checked against what it claims: an exact identity at level zero, the applied torques read back from
``info["torque"]`` and the trial record against the commanded ones, the bias's statistics over many
experiments, the friction law, and the payload's mass and inertia read back from PyBullet.
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import brhl_gym  # noqa: F401  (registers the environments)
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import (
    ActuatorDelay,
    Disturbance,
    DisturbanceStreams,
    InitialStateError,
    JointFriction,
    ParameterMismatch,
    Payload,
    SensorNoise,
    TorqueBias,
    TorqueNoise,
    friction_torque,
)
from brhl_gym.robot.params import BRHLParams

pytestmark = pytest.mark.unit

N = 20
"""Steps of the short rollouts (of the trial's 160)."""
NEW = (ActuatorDelay, TorqueBias, JointFriction, Payload)
ENVS = ("BRHL/Track-v0", "BRHL/Walk-v0")


# -- helpers ------------------------------------------------------------------------------------------------
def actions(seed: int, scale: float = 0.5, n: int = N) -> np.ndarray:
    """Fixed actions inside [-1, 1] (nothing clipped), float32 as the action space."""
    return (scale * np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 3))).astype(np.float32)


def rollout(env: gym.Env, acts: np.ndarray) -> dict:
    """Step ``env`` through ``acts``: observations, rewards and the applied torques (N m, 6 each)."""
    obs, rewards, torques, infos = [], [], [], []
    for a in acts:
        o, r, terminated, truncated, info = env.step(a)
        obs.append(o)
        rewards.append(r)
        torques.append(info["torque"])
        infos.append(info)
        assert not terminated and not truncated
    return {"obs": np.array(obs), "reward": np.array(rewards), "torque": np.array(torques), "info": infos}


def commanded(env: gym.Env, acts: np.ndarray) -> np.ndarray:
    """The bionic torques (n, 3) N m that ``acts`` command: the action times the leg's torque limits."""
    return acts.astype(np.float64) * np.array(env.unwrapped.params.bionic.torque_limits)


def to_end(env: gym.Env) -> dict:
    """Step zero actions to the trial's end; its record."""
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(3, np.float32))
        if terminated or truncated:
            return info["trial"]


# -- level zero and the streams ---------------------------------------------------------------------------------
ZERO = [ActuatorDelay(0), TorqueBias(0.0), JointFriction(0.0, 0.0), Payload(0.0),
        (ActuatorDelay(0), TorqueBias(0.0), JointFriction(), Payload(0.0, position=1.0))]


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("zero", ZERO, ids=["delay", "bias", "friction", "payload", "all"])
def test_level_zero_is_bit_identical(make_env, env_id: str, zero) -> None:
    acts = actions(seed=1)
    runs = []
    for disturbances in ((), zero if isinstance(zero, tuple) else (zero,)):
        env = make_env(env_id, disturbances=disturbances)
        assert env.unwrapped.disturbances == ()  # dropped: nothing of it reaches the hot path
        first = env.reset(seed=4)[0]
        runs.append((first, rollout(env, acts)))
    (obs0, a), (obs1, b) = runs
    assert np.array_equal(obs0, obs1)
    for key in ("obs", "reward", "torque"):
        assert a[key].dtype == b[key].dtype and np.array_equal(a[key], b[key]), key


def test_kinds_are_unique_and_stable() -> None:
    # the kind seeds the stream: renaming one would change every realization recorded under it
    kinds = {cls: cls.kind for cls in (TorqueNoise, SensorNoise, InitialStateError, ParameterMismatch, *NEW)}
    assert len(set(kinds.values())) == len(kinds)
    assert [kinds[c] for c in NEW] == ["actuator_delay", "torque_bias", "joint_friction", "payload"]


def test_new_kinds_leave_the_existing_streams_alone() -> None:
    old = (TorqueNoise(2.0), SensorNoise(0.01), InitialStateError(0.02), ParameterMismatch(0.1, 0.05))
    new = (ActuatorDelay(2), TorqueBias(1.0), JointFriction(1.0, 0.2), Payload(1.0))
    alone = DisturbanceStreams(old, root_seed=11)
    mixed = DisturbanceStreams(new[:2] + old[:2] + new[2:] + old[2:], root_seed=11)
    for _ in range(2):
        expected = [v for _, v in alone.next_iteration(N)]
        got = {type(d): v for d, v in mixed.next_iteration(N)}
        for d, v in zip(old, expected, strict=True):
            assert np.array_equal(got[type(d)], v), type(d).__name__


@pytest.mark.parametrize("cls", NEW)
def test_positional_level_and_keyword_only_repetitive(cls: type[Disturbance]) -> None:
    d = cls(*[1] * len(cls.levels))
    assert d.active and d.repetitive  # deterministic ones and the bias are repetitive by default
    assert all(getattr(d, name) == 1 for name, _ in cls.levels)
    with pytest.raises(TypeError):
        cls(*[1] * len(cls.levels), True)


# -- actuator delay -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("k", [1, 3])
def test_delay_applies_the_command_of_k_steps_ago(make_env, env_id: str, k: int) -> None:
    env = make_env(env_id, disturbances=(ActuatorDelay(k),))
    for iteration, seed in enumerate((2, 3)):
        env.reset(seed=0) if iteration == 0 else env.reset()
        acts = actions(seed)
        applied = rollout(env, acts)["torque"][:, 3:]
        wanted = commanded(env, acts)
        # the command of step n - k, the trial's first command until k commands have been given; a new
        # trial starts its queue afresh (iteration 2's actions differ, so a carried-over queue would show)
        assert np.array_equal(applied, wanted[np.maximum(np.arange(N) - k, 0)])
        assert not np.array_equal(applied, wanted)
        trial = to_end(env)
        assert np.array_equal(trial["torque"][:N, 3:], applied)  # the record says the same
        assert trial["torque"][N + k - 1, 3:].tolist() == wanted[-1].tolist()


def test_delay_composes_with_torque_noise_and_copies(make_env) -> None:
    acts = actions(seed=5, n=2 * N)
    env = make_env(disturbances=(ActuatorDelay(2), TorqueNoise(1.0)))
    env.reset(seed=6)
    head = rollout(env, acts[:N])
    twin = copy.deepcopy(env)  # mid-trial: the queue is part of the state that a copy continues
    tail, twin_tail = rollout(env, acts[N:]), rollout(twin, acts[N:])
    assert np.array_equal(tail["obs"], twin_tail["obs"]) and np.array_equal(tail["torque"], twin_tail["torque"])
    twin.close()
    alone = make_env(disturbances=(TorqueNoise(1.0),))
    alone.reset(seed=6)
    noise = rollout(alone, acts)["torque"][:, 3:] - commanded(alone, acts)  # the same stream: the same noise
    delayed = commanded(env, acts)[np.maximum(np.arange(2 * N) - 2, 0)]
    applied = np.concatenate([head["torque"], tail["torque"]])[:, 3:]
    np.testing.assert_allclose(applied, delayed + noise, rtol=0, atol=1e-12)  # noise adds after the delay


# -- torque bias ------------------------------------------------------------------------------------------------
def bias_of(env: gym.Env, seed: int | None) -> np.ndarray:
    """The bias (N, 3) N m that zero actions see in one trial: the applied bionic torque."""
    env.reset(seed=seed) if seed is not None else env.reset()
    return rollout(env, np.zeros((N, 3), np.float32))["torque"][:, 3:]


def test_bias_is_constant_repetitive_and_seeded(make_env) -> None:
    env = make_env(disturbances=(TorqueBias(3.0),))
    first, second, other = bias_of(env, 0), bias_of(env, None), bias_of(env, 1)
    assert np.all(first == first[0]) and np.all(first[0] != 0.0)  # constant within the trial, on every joint
    assert np.array_equal(first, second)  # the same in the next iteration
    assert not np.any(other[0] == first[0])  # another experiment, another bias
    assert np.array_equal(bias_of(env, 0), first)  # the same seed, the same bias
    fresh = make_env(disturbances=(TorqueBias(3.0, repetitive=False),))
    a, b = bias_of(fresh, 0), bias_of(fresh, None)
    assert np.array_equal(a, first)  # the same stream: iteration 1 is the same
    assert np.all(b == b[0]) and not np.any(b[0] == a[0])  # a new bias per iteration, constant within it


def test_bias_has_the_std_it_claims() -> None:
    # 3 joints x 4000 experiments: the sample std of n = 12000 normal draws has a relative standard error
    # of 1 / sqrt(2 n) = 0.65 %, the mean a standard error of std / sqrt(n) = 0.9 % of std; the tolerances are
    # about four of them (seeded, so the test is deterministic; four errors are what an honest law passes)
    std = 2.0
    draws = np.array([DisturbanceStreams((TorqueBias(std),), root_seed=s).next_iteration(N)[0][1]
                      for s in range(4000)])
    assert draws.shape == (4000, 3)
    assert draws.std() == pytest.approx(std, rel=0.026)
    assert abs(draws.mean()) < 0.036 * std
    assert np.abs(np.corrcoef(draws.T) - np.eye(3)).max() < 0.04  # independent joints (4 / sqrt(n_exp) = 0.063)


# -- joint friction ---------------------------------------------------------------------------------------------
def test_friction_torque_formula() -> None:
    assert friction_torque([2.0, -0.5, 0.0], 1.5, 0.4) == [-1.5 - 0.8, 1.5 + 0.2, 0.0]


@pytest.mark.parametrize("env_id", ENVS)
def test_friction_opposes_the_rates_of_the_step_start(make_env, env_id: str) -> None:
    coulomb, viscous = 2.0, 0.5
    env = make_env(env_id, disturbances=(JointFriction(coulomb, viscous),))
    env.reset(seed=0)
    acts = actions(seed=7)
    qd0 = env.unwrapped._initial_state()[1]  # the initial rates: the planned gait's
    applied = rollout(env, acts)["torque"][:, 3:]
    trial = to_end(env)
    rates = np.vstack([qd0, trial["qd"][:N - 1]])[:, 3:]  # at each step's start: the last read-out's
    wanted = commanded(env, acts)
    friction = -coulomb * np.sign(rates) - viscous * rates
    assert np.array_equal(applied, wanted + friction)  # the law, the knee's from its relative rate qd[4]
    extra = applied - wanted
    assert np.all(rates != 0.0) and np.all(extra * rates < 0)  # it opposes the motion
    assert np.all(np.abs(extra) >= coulomb - 1e-9)


def test_friction_acts_beside_the_damper(make_env) -> None:
    # with the MR-damper knee the friction adds to the drive torque that the damper does not produce
    env = make_env(disturbances=(JointFriction(1.0, 0.0),), knee_actuator="mr_damper")
    plain = make_env(knee_actuator="mr_damper")
    for e in (env, plain):
        e.reset(seed=0)
    a, b = rollout(env, np.zeros((N, 3), np.float32)), rollout(plain, np.zeros((N, 3), np.float32))
    assert not np.array_equal(a["torque"][:, 4], b["torque"][:, 4])


# -- payload ----------------------------------------------------------------------------------------------------
def shank_dynamics(env: gym.Env) -> tuple:
    """PyBullet's (mass kg, local inertia diagonal kg m^2, inertial position m) of the bionic shank."""
    sim = env.unwrapped.sim
    info = pb.getDynamicsInfo(sim.body, sim.link["b_shank"], physicsClientId=sim.client)
    return info[0], np.array(info[2]), np.array(info[3])


@pytest.mark.parametrize("env_id", ENVS)
@pytest.mark.parametrize("position", [0.0, 0.5, 1.0])
def test_payload_read_back_from_pybullet(make_env, env_id: str, position: float) -> None:
    mass = 1.5
    nominal_env = make_env(env_id)
    nominal_env.reset(seed=0)
    m0, inertia0, com0 = shank_dynamics(nominal_env)
    env = make_env(env_id, disturbances=(Payload(mass, position=position),))
    env.reset(seed=0)
    m, inertia, com = shank_dynamics(env)
    shank = env.unwrapped.params.bionic.shank  # the nominal model: untouched
    assert m0 == shank.mass and m == pytest.approx(shank.mass + mass, rel=1e-12)
    # the same rigid body computed another way: the inertia about the knee, then moved to the new centre
    length, c = shank.length, shank.com
    c_new = (shank.mass * c + mass * position) / (shank.mass + mass)
    about_knee = shank.inertia + shank.mass * (c * length) ** 2 + mass * (position * length) ** 2
    expected = about_knee - (shank.mass + mass) * (c_new * length) ** 2
    assert inertia[1] == pytest.approx(expected, rel=1e-9) and inertia[0] == pytest.approx(expected, rel=1e-9)
    assert inertia0[1] == pytest.approx(shank.inertia, rel=1e-12)
    assert com[2] - com0[2] == pytest.approx(-(c_new - c) * length, abs=1e-12)  # along the shank's axis
    assert com[0] == com0[0]
    env.reset()
    assert shank_dynamics(env)[0] == m  # repetitive: the same plant in the next iteration
    trial = to_end(env)
    assert trial["completed"]


def test_payload_at_the_centre_of_mass_keeps_the_inertia() -> None:
    nominal = BRHLParams()
    shank = nominal.bionic.shank
    plant = Payload.apply(nominal, Payload(0.8, position=shank.com).sample(np.random.default_rng(0), N))
    assert plant.bionic.shank.mass == pytest.approx(shank.mass + 0.8)
    assert plant.bionic.shank.com == pytest.approx(shank.com)
    assert plant.bionic.shank.inertia == pytest.approx(shank.inertia, rel=1e-12)  # a point at the COM
    assert plant.artificial == nominal.artificial and plant.bionic.foot == nominal.bionic.foot


# -- together and bad levels ----------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENVS)
def test_all_compose_with_the_existing_ones(make_env, env_id: str) -> None:
    disturbances = (ActuatorDelay(1), TorqueBias(0.5), JointFriction(0.3, 0.05), Payload(0.5), TorqueNoise(0.5),
                    SensorNoise(0.001), InitialStateError(0.005), ParameterMismatch(0.05))
    runs = []
    for _ in range(2):
        env = make_env(env_id, disturbances=disturbances)
        env.reset(seed=9)
        runs.append(rollout(env, actions(seed=8)))
    assert len(env.unwrapped.disturbances) == len(disturbances)
    assert np.array_equal(runs[0]["obs"], runs[1]["obs"])  # seeded: the same experiment twice
    assert np.isfinite(runs[0]["obs"]).all()


@pytest.mark.parametrize("make, name", [
    (lambda v: ActuatorDelay(v), "steps"),
    (lambda v: TorqueBias(v), "std_nm"),
    (lambda v: JointFriction(v, 0.0), "coulomb_nm"),
    (lambda v: JointFriction(0.0, v), "viscous_nm_s"),
    (lambda v: Payload(v), "mass_kg"),
])
@pytest.mark.parametrize("bad", [-1, -0.5, float("nan"), float("inf")])
def test_bad_levels_raise_naming_the_argument(make, name: str, bad: float) -> None:
    with pytest.raises(ArgumentError, match=name):
        make(bad)


@pytest.mark.parametrize("bad", [1.5, 2.0, True, "2"])
def test_delay_is_a_whole_number_of_steps(bad) -> None:
    with pytest.raises(ArgumentError, match="steps"):
        ActuatorDelay(bad)


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), True])
def test_payload_position_on_the_shank(bad) -> None:
    with pytest.raises(ArgumentError, match="position"):
        Payload(1.0, position=bad)


def test_what_draws_from_its_generator_says_so() -> None:
    """``draws`` is what sample() does: two generators of other seeds give different realizations or the same."""
    from brhl_gym.noise import ActuatorDelay, InitialStateError, JointFriction, Payload, TorqueBias, TorqueNoise

    for d in (ActuatorDelay(2), JointFriction(1.0, 0.5), Payload(1.0), TorqueBias(3.0), TorqueNoise(5.0),
              InitialStateError(0.03)):
        a, b = (d.sample(np.random.default_rng(seed), 160) for seed in (0, 1))
        assert d.draws == (not np.array_equal(a, b)), type(d).__name__
