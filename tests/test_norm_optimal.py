"""Norm-optimal ILC: its gain against the closed-form per-mode contraction, the controller on the toy plant,
and the cached identification of the environment's lifted model."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from studies import load
from toy import GAIN, ToyLiftedEnv, per_degree, run_exact, toy_model

import brhl_baselines.lifted_cache as lifted_cache
from brhl_baselines.contract import evaluate
from brhl_baselines.lifted import LiftedILC
from brhl_baselines.lifted_cache import lifted_model
from brhl_baselines.norm_optimal import NormOptimalConfig, NormOptimalILC, norm_optimal_gain
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import TorqueNoise

pytestmark = pytest.mark.integration

K = 6


def _toeplitz_plant(n: int = 30, seed: int = 0) -> np.ndarray:
    """A lower-triangular Toeplitz P with growing Markov parameters, like a torque-driven joint's."""
    rng = np.random.default_rng(seed)
    markov = 1e-3 * (2 * np.arange(n) + 1) * (1 + 0.3 * rng.standard_normal(n))
    p = np.zeros((n, n))
    for j in range(n):
        p[j:, j] = markov[: n - j]
    return p


@pytest.mark.parametrize("q, r", [(1.0, 1e-6), (2.0, 1e-4), (1.0, 1.0)])
def test_every_error_mode_contracts_by_r_over_r_plus_q_sigma2(q: float, r: float) -> None:
    """With Qw = q I and Rw = r I, I - P L = U diag(r / (r + q s^2)) U' (U, s the SVD of P)."""
    p = _toeplitz_plant()
    u, s, _ = np.linalg.svd(p)
    error_map = np.eye(len(p)) - p @ norm_optimal_gain(p, q, r)
    np.testing.assert_allclose(u.T @ error_map @ u, np.diag(r / (r + q * s**2)), atol=1e-10)


def test_the_gain_minimizes_the_predicted_cost() -> None:
    """L e minimizes ||e - P d||_Q^2 + ||d||_R^2: perturbing the step in any direction raises the cost."""
    rng = np.random.default_rng(1)
    p = _toeplitz_plant(12)
    qw, rw = rng.uniform(0.5, 2.0, 12), rng.uniform(1e-5, 1e-3, 12)
    e = rng.standard_normal(12)
    step = norm_optimal_gain(p, qw, rw) @ e

    def cost(d):
        res = e - p @ d
        return res @ (qw * res) + d @ (rw * d)

    best = cost(step)
    for _ in range(20):
        assert cost(step + 1e-3 * rng.standard_normal(12)) > best


def test_gain_rejects_bad_weights() -> None:
    p = _toeplitz_plant(5)
    with pytest.raises(ArgumentError, match="r_weight"):
        norm_optimal_gain(p, 1.0, 0.0)
    with pytest.raises(ArgumentError, match="q_weight"):
        norm_optimal_gain(p, -1.0, 1e-3)


# -- the controller on the toy plant (exact lifted model) ---------------------------------------------------
def _controller(env: ToyLiftedEnv, **kwargs) -> NormOptimalILC:
    return NormOptimalILC(NormOptimalConfig(**kwargs), toy_model(env), env.limits, env.control_dt)


@pytest.mark.parametrize("r", [1e-5, 1e-4, 1e-3])
def test_toy_error_contracts_per_sample_by_the_closed_form(r: float) -> None:
    """No feedback, y = b u one step later: e_{k+1} = r / (r + b^2) e_k at every sample of joint j."""
    env = ToyLiftedEnv(obs_dtype=np.float64)
    trials = run_exact(_controller(env, r_weight=r), env, K)
    factor = r / (r + GAIN**2)
    assert np.all(factor < 1)
    for a, b in zip(trials, trials[1:], strict=False):
        np.testing.assert_allclose(b["error"], factor * a["error"], rtol=1e-9, atol=1e-15)


def test_toy_with_feedback_follows_the_lifted_recursion() -> None:
    """With a current-cycle loop, e_{k+1} = (I - T L) e_k, T = P H^-1; its modes contract by r/(r + q s^2)."""
    env = ToyLiftedEnv(obs_dtype=np.float64)
    cfg = {"gamma": per_degree((0.3, 0.5, 0.2)), "q_weight": (1.0, 2.0, 0.5), "r_weight": 1e-4}
    ctrl = _controller(env, **cfg)
    t = LiftedILC(toy_model(env), NormOptimalConfig(**cfg).feedback()).feedforward_map()
    error_map = np.eye(len(t)) - t @ ctrl.learning
    trials = run_exact(ctrl, env, K)
    for a, b in zip(trials, trials[1:], strict=False):
        np.testing.assert_allclose(b["error"].ravel(), error_map @ a["error"].ravel(), rtol=0, atol=1e-12)
    # weighted by Qw^(1/2), the map is symmetric with the closed-form spectrum
    w = np.sqrt(np.tile(cfg["q_weight"], env.n_steps))
    s = np.linalg.svd(w[:, None] * t, compute_uv=False)
    eig = np.sort(np.linalg.eigvalsh((w[:, None] * error_map) / w[None, :]))
    np.testing.assert_allclose(eig, np.sort(1e-4 / (1e-4 + s**2)), rtol=1e-8)
    assert trials[-1]["rms_deg"] < 0.5 * trials[1]["rms_deg"]


def test_predict_rms_is_what_the_toy_measures() -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    ctrl = _controller(env, gamma=per_degree(0.2), r_weight=3e-4, q_filter_hz=40.0)
    predicted = ctrl.predict_rms(K)
    measured = [t["rms_deg"] for t in run_exact(ctrl, env, K)]
    np.testing.assert_allclose(predicted, measured, rtol=0, atol=1e-9)


def test_learning_gain_scales_the_step_and_forget_restarts() -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    full, half = _controller(env, r_weight=1e-4), _controller(env, r_weight=1e-4, learning_gain=0.5)
    np.testing.assert_allclose(half.learning, 0.5 * full.learning, rtol=1e-12)
    first = [t["rms_deg"] for t in run_exact(full, env, 3)]
    full.forget()
    assert not full.feedforward.any() and full.iteration == 0
    np.testing.assert_allclose([t["rms_deg"] for t in run_exact(full, env, 3)], first, rtol=0, atol=0)


@pytest.mark.parametrize("kwargs, field", [
    ({"q_weight": (1.0, -1.0, 1.0)}, "q_weight"),
    ({"q_weight": (0.0, 0.0, 0.0)}, "q_weight"),
    ({"q_weight": (1.0, 1.0)}, "q_weight"),
    ({"r_weight": 0.0}, "r_weight"),
    ({"r_weight": float("nan")}, "r_weight"),
    ({"learning_gain": 1.5}, "learning_gain"),
    ({"learning_gain": 0.0}, "learning_gain"),
    ({"gamma": (1.0, -1.0, 1.0)}, "gamma"),
    ({"q_filter_hz": -3.0}, "q_filter_hz"),
])
def test_config_rejects_bad_values_naming_the_field(kwargs, field) -> None:
    with pytest.raises(ArgumentError, match=field):
        NormOptimalConfig(**kwargs)


def test_config_from_dict_round_trip() -> None:
    cfg = NormOptimalConfig(gamma=(1.0, 2.0, 3.0), q_weight=(1.0, 2.0, 0.5), r_weight=1e-6, q_filter_hz=30.0)
    import dataclasses
    import json

    assert NormOptimalConfig.from_dict(json.loads(json.dumps(dataclasses.asdict(cfg)))) == cfg


# -- the cached identification on the real environment (a 0.1 s trial keeps it fast) ----------------------
@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(lifted_cache.CACHE_ENV, str(tmp_path))
    return tmp_path


def test_lifted_model_is_identified_once_and_then_loaded(cache, make_env, monkeypatch) -> None:
    env = make_env(period=0.1, max_episode_steps=20)
    first = lifted_model(env)
    files = list(cache.glob("lifted_*.npz"))
    assert len(files) == 1 and first.n_steps == 20 and first.p.shape == (60, 60)
    assert np.abs(first.p).max() > 0 and not np.triu(first.p.reshape(20, 3, 20, 3).transpose(0, 2, 1, 3)
                                                     .reshape(20, 20, 9).any(axis=2), k=1).any()

    def no_identification(*args, **kwargs):
        raise AssertionError("identify() called although the model is cached")

    monkeypatch.setattr(lifted_cache, "identify", no_identification)
    again = lifted_model(make_env(period=0.1, max_episode_steps=20, disturbances=(TorqueNoise(3.0),)))
    for name in ("p", "pv", "u0", "y0", "r", "grid"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    assert again.control_dt == first.control_dt
    lifted_model(make_env(period=0.1, max_episode_steps=20, tracking_weight=3.0))  # the reward: the same plant
    with pytest.raises(AssertionError, match="cached"):  # another plant: another model
        lifted_model(make_env(period=0.1, max_episode_steps=20, solver_iterations=150))


def test_lifted_model_is_stale_when_the_simulator_code_changes(cache, make_env, monkeypatch) -> None:
    env = make_env(period=0.1, max_episode_steps=20)
    lifted_model(env)
    monkeypatch.setattr(lifted_cache, "code_digest", lambda modules: "another version of the simulator")
    lifted_model(env)
    assert len(list(cache.glob("lifted_*.npz"))) == 2


def test_lifted_model_needs_a_registered_env() -> None:
    from brhl_gym.envs.track import BRHLTrackEnv

    env = BRHLTrackEnv(period=0.1)
    try:
        with pytest.raises(ArgumentError, match="gym.make"):
            lifted_model(env)
    finally:
        env.close()


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("lifted")


@pytest.fixture(scope="module")
def default_model(model_dir):
    """The registered environment's lifted model, identified once for this module (about 10 s)."""
    env = gym.make("BRHL/Track-v0")
    try:
        return lifted_model(env, directory=model_dir)
    finally:
        env.close()


def test_leaderboard_entries_build_from_the_cached_model(default_model, model_dir, make_env, monkeypatch) -> None:
    from brhl_baselines.presets import auto_config
    from brhl_benchmarks.entries import ENTRIES

    monkeypatch.setenv(lifted_cache.CACHE_ENV, str(model_dir))
    monkeypatch.setattr(lifted_cache, "identify", lambda *a, **k: pytest.fail("identify() despite the cache"))
    env = make_env(disturbances=(TorqueNoise(5.0),))  # disturbances do not change the nominal model
    no = ENTRIES["norm_optimal_ilc"].make(env)
    assert isinstance(no, NormOptimalILC) and no.learning.shape == (480, 480)
    np.testing.assert_array_equal(no.lifted.model.p, default_model.p)
    assert ENTRIES["open_closed_ilc_auto"].make(env).config == auto_config()


def test_norm_optimal_reaches_2_degrees_within_3_trials_on_the_environment(default_model, make_env) -> None:
    env = make_env()
    cfg = NormOptimalConfig(gamma=(10.5, 5.2, 1.05), gamma_d=(0.52, 0.17, 0.052), q_filter_hz=30.0)
    ctrl = NormOptimalILC.for_env(env, cfg, model=default_model)
    rms = np.array([r.rms_deg for r in evaluate(ctrl, env, 4, seed=0)])
    assert rms[0] > 4.0 and rms[2] < 2.0 and np.all(np.diff(rms) < 0), rms
    predicted = ctrl.predict_rms(4)
    assert predicted[0] == pytest.approx(rms[0], rel=0.1)  # the linearization holds for the first trial
    with pytest.raises(ArgumentError, match="model"):
        NormOptimalILC.for_env(make_env(period=0.4, max_episode_steps=80), cfg, model=default_model)


def test_the_leaderboards_norm_optimal_ilc_is_the_one_selected_on_tuning_seeds() -> None:
    """presets read tune_norm_optimal's choice; its rule: fewest iterations to settle, then the final error."""
    import json

    from brhl_baselines.presets import NORM_OPTIMAL_TUNED_PATH, norm_optimal_config
    TUNING_RUNS = load("tuning/tune_norm_optimal").TUNING_RUNS
    select = load("tuning/tune_norm_optimal").select

    saved = json.loads(NORM_OPTIMAL_TUNED_PATH.read_text())
    cfg = norm_optimal_config()
    assert (cfg.q_filter_hz, cfg.r_weight) == (saved["best"]["q_filter_hz"], saved["best"]["r_weight"])
    assert saved["ranking"][0]["config"] == saved["best"] and saved["searched"] == len(saved["ranking"])
    assert all(seed >= 1000 for _, seed in TUNING_RUNS)  # never the leaderboard's seeds 0-4
    scores = [{"iterations_to_settle": 3.0, "final_rms_deg": 0.1}, {"iterations_to_settle": 2.0, "final_rms_deg": 0.5},
              {"iterations_to_settle": 2.0, "final_rms_deg": 0.2}]
    assert [s["final_rms_deg"] for s in select(scores)] == [0.2, 0.5, 0.1]


def test_the_design_is_computed_once_per_model_and_configuration() -> None:
    env = ToyLiftedEnv()
    config = NormOptimalConfig(r_weight=1e-3)
    a = NormOptimalILC(config, toy_model(env), env.limits, env.control_dt)
    b = NormOptimalILC(config, toy_model(env), env.limits, env.control_dt)  # an equal model, loaded again
    c = NormOptimalILC(NormOptimalConfig(r_weight=2e-3), toy_model(env), env.limits, env.control_dt)
    assert a.learning is b.learning and a.lifted is b.lifted
    assert c.learning is not a.learning and not np.array_equal(c.learning, a.learning)
    assert not a.learning.flags.writeable  # shared, so read-only
    other = toy_model(env)
    other.p[0, 0] *= 1.5  # a different plant: a design of its own
    assert NormOptimalILC(config, other, env.limits, env.control_dt).learning is not a.learning
