"""``brhl_baselines.lifted``: the paper's convergence condition and the lifted error map, checked on the toy plant."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import butter, freqz
from toy import DT, GAIN, LIMITS, ToyLiftedEnv, per_degree, run_exact, toy_model

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import ClosedLoopILC, OpenClosedILC, OpenLoopILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.lifted import LiftedILC, paper_condition, q_filter_matrix

pytestmark = pytest.mark.unit

K = 6


# -- the paper's condition ----------------------------------------------------------------------------
def test_paper_condition_scalar_by_hand() -> None:
    g, gp, d = 1.0, 25.0, 0.01
    assert paper_condition(g, gp, d) == pytest.approx((1 - 25 * 0.01) / (1 + 1 * 0.01), rel=1e-14)  # 0.7426
    assert paper_condition(np.array([[g]]), np.array([[gp]]), np.array([[d]])) == pytest.approx(0.75 / 1.01)


def test_paper_condition_diagonal_is_the_worst_joint() -> None:
    g, gp, d = np.diag([1.0, 2.0, 0.5]), np.diag([10.0, 5.0, 40.0]), np.diag([0.02, 0.05, 0.01])
    by_hand = [abs(1 - a * c) / (1 + b * c) for a, b, c in zip(np.diag(gp), np.diag(g), np.diag(d), strict=True)]
    assert paper_condition(g, gp, d) == pytest.approx(max(by_hand), rel=1e-12)


def test_paper_condition_converging_and_diverging() -> None:
    assert paper_condition(1.0, 25.0, 0.01) < 1.0
    assert paper_condition(0.0, 50.0, 0.02) == pytest.approx(0.0, abs=1e-15)  # deadbeat: g' d = 1
    rho = paper_condition(1.0, 30.0, 0.1)  # g' d = 3
    assert rho == pytest.approx(2.0 / 1.1, rel=1e-14) and rho > 1.0
    assert paper_condition(0.0, 3.0, 1.0) == pytest.approx(2.0)
    # a torque-driven joint has D = 0: the condition degenerates to rho(I) = 1
    assert paper_condition(np.eye(3), 25 * np.eye(3), np.zeros((3, 3))) == pytest.approx(1.0)


def test_a_violating_config_warns_when_the_feedthrough_is_given() -> None:
    d = 0.1 * np.eye(3)  # deg per N m
    with pytest.warns(UserWarning, match="sufficient condition"):
        OpenClosedILC(ILCConfig(gamma=1.0, gamma_prime=30.0), LIMITS, feedthrough=d)
    with pytest.warns(UserWarning, match="sufficient condition"):  # D = 0: rho = 1 is not < 1
        OpenClosedILC(ILCConfig(gamma=1.0, gamma_prime=25.0), LIMITS, feedthrough=np.zeros((3, 3)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        OpenClosedILC(ILCConfig(gamma=1.0, gamma_prime=5.0), LIMITS, feedthrough=d)  # |1 - 0.5| / 1.1 < 1


# -- the lifted model of the toy plant ----------------------------------------------------------------

def test_toy_model_shape_and_feedthrough() -> None:
    m = toy_model(ToyLiftedEnv())
    assert m.n_steps == 40 and m.p.shape == (120, 120)
    np.testing.assert_allclose(m.feedthrough_deg(), np.degrees(np.diag(GAIN)))


@pytest.mark.parametrize("hz, order", [(20.0, 2), (12.0, 3), (8.0, 2)])
def test_q_filter_matrix_is_a_zero_phase_butterworth(hz: float, order: int) -> None:
    """Away from the trial's edges Q multiplies a sinusoid by |H(f)|^2 with no phase shift; DC passes."""
    n = 160
    np.testing.assert_array_equal(q_filter_matrix(ILCConfig(), n, DT), np.eye(n))
    q = q_filter_matrix(ILCConfig(q_filter_hz=hz, q_filter_order=order), n, DT)
    np.testing.assert_allclose(q @ np.ones(n), np.ones(n), rtol=0, atol=1e-9)
    b, a = butter(order, hz / (0.5 / DT))
    t = np.arange(n) * DT
    inner = slice(50, 110)
    for f in (2.5, 10.0, 25.0, 50.0):
        x = np.cos(2 * np.pi * f * t + 0.3)
        gain2 = np.abs(freqz(b, a, worN=[f], fs=1 / DT)[1][0]) ** 2
        np.testing.assert_allclose((q @ x)[inner], gain2 * x[inner], rtol=0, atol=2e-3)


def test_q_filter_does_not_amplify() -> None:
    cfg = ILCConfig(gamma_prime=per_degree(0.01), lead=1, q_filter_hz=12.0)  # b gamma'_r = 0.01
    for n in (40, 160):
        q = q_filter_matrix(cfg, n, DT)
        assert np.max(np.abs(np.linalg.eigvals(q))) <= 1.0 + 1e-9
    # the consequence: open-loop ILC with a small gain converges without Q (rho = 0.99) ...
    env = ToyLiftedEnv()
    no_q = LiftedILC(toy_model(env), ILCConfig(gamma_prime=cfg.gamma_prime, lead=1)).error_map()
    assert no_q.spectral_radius == pytest.approx(0.99)
    # ... and should with it
    assert LiftedILC(toy_model(env), cfg).error_map().spectral_radius < 1.0


X_LEARN = (0.5, 1.5, 2.5)  # per joint: converging, oscillating, diverging


@pytest.mark.parametrize("scheme, x_feedback, x_learning", [
    ("open_loop", 0.0, X_LEARN),
    ("open_loop", 0.0, (0.5, 0.2, 1.2)),
    ("open_closed", (0.2, 0.3, 0.1), X_LEARN),
    ("open_closed", (0.2, 0.3, 0.1), (0.5, 0.2, 1.2)),
])
def test_spectral_radius_is_the_worst_one_minus_b_gamma_prime(scheme, x_feedback, x_learning) -> None:
    cfg = ILCConfig(gamma=per_degree(x_feedback), gamma_prime=per_degree(x_learning), lead=1)
    em = LiftedILC(toy_model(ToyLiftedEnv()), cfg).error_map()
    expected = np.max(np.abs(1.0 - np.asarray(x_learning)))
    assert em.spectral_radius == pytest.approx(expected, rel=1e-9)
    assert em.asymptotic == (expected < 1.0)
    if scheme == "open_loop":  # the map is diagonal: norm = spectral radius
        assert em.norm == pytest.approx(expected, rel=1e-9)
        assert em.monotonic == (expected < 1.0)


def test_closed_loop_alone_has_unit_spectral_radius() -> None:
    cfg = ILCConfig(gamma=per_degree(0.4), lead=1)
    em = LiftedILC(toy_model(ToyLiftedEnv()), cfg).error_map()
    assert em.spectral_radius == pytest.approx(1.0, rel=1e-9)  # unit-diagonal triangular map
    assert not em.asymptotic


SCHEMES = [
    pytest.param(OpenLoopILC, 0.0, X_LEARN, id="open_loop"),
    pytest.param(ClosedLoopILC, (0.5, 0.3, 0.4), 0.0, id="closed_loop"),
    pytest.param(OpenClosedILC, (0.2, 0.3, 0.1), X_LEARN, id="open_closed"),
    pytest.param(OpenClosedILC, (0.2, 0.3, 0.1), (1.5, 0.5, 1.0), id="open_closed_2"),
]


@pytest.mark.parametrize("q_filter_hz", [None, 20.0])
@pytest.mark.parametrize("cls, x_feedback, x_learning", SCHEMES)
def test_predict_rms_is_what_the_controller_measures(cls, x_feedback, x_learning, q_filter_hz) -> None:
    cfg = ILCConfig(gamma=per_degree(x_feedback), gamma_prime=per_degree(x_learning), lead=1, q_filter_hz=q_filter_hz)
    env = ToyLiftedEnv(obs_dtype=np.float64)
    predicted = LiftedILC(toy_model(env), cfg).predict_rms(K)
    measured = np.array([t["rms_deg"] for t in run_exact(cls.for_env(env, cfg), env, K)])
    np.testing.assert_allclose(predicted, measured, rtol=0, atol=1e-9)
    # through the evaluator (float32 observations and actions)
    env32 = ToyLiftedEnv()
    records = evaluate(cls.for_env(env32, cfg), env32, K, seed=0)
    np.testing.assert_allclose(predicted, [r.rms_deg for r in records], rtol=1e-5)


@pytest.mark.parametrize("options", [
    pytest.param({"lead": 0}, id="lead0"),
    pytest.param({"lead": 3}, id="lead3"),
    pytest.param({"lead": 2, "accumulate_feedback": False}, id="parallel"),
    pytest.param({"lead": 2, "q_filter_hz": 15.0, "q_filter_order": 3, "accumulate_feedback": False},
                 id="parallel_q"),
])
def test_predict_rms_agrees_for_every_option(options) -> None:
    """Lead (with the held last error), the parallel architecture and the Q-filter agree with the controller."""
    cfg = ILCConfig(gamma=per_degree((0.2, 0.3, 0.1)), gamma_prime=per_degree((0.8, 0.6, 1.1)), **options)
    env = ToyLiftedEnv(obs_dtype=np.float64)
    predicted = LiftedILC(toy_model(env), cfg).predict_rms(K)
    measured = [t["rms_deg"] for t in run_exact(OpenClosedILC.for_env(env, cfg), env, K)]
    np.testing.assert_allclose(predicted, measured, rtol=0, atol=1e-9)


def test_map_f_is_the_learned_input_recursion() -> None:
    """f_{k+1} - f* = map_f (f_k - f*): consecutive learned inputs of the controller obey the lifted map."""
    cfg = ILCConfig(gamma=per_degree(0.2), gamma_prime=per_degree((0.5, 1.5, 0.9)), lead=1, q_filter_hz=20.0)
    env = ToyLiftedEnv(obs_dtype=np.float64)
    lifted = LiftedILC(toy_model(env), cfg)
    ctrl = OpenClosedILC.for_env(env, cfg)
    fs = [ctrl.feedforward.ravel().copy()]
    for _ in range(4):
        run_exact(ctrl, env, 1)
        fs.append(ctrl.feedforward.ravel().copy())
    for a, b, c in zip(fs, fs[1:], fs[2:], strict=False):  # differences cancel the constant term
        np.testing.assert_allclose(c - b, lifted.map_f @ (b - a), rtol=0, atol=1e-9)


# -- identification on the real environment (a short trial keeps it fast) ------------------------------
class Replay:
    """Applies a given torque sequence (N m) through the contract."""

    def __init__(self, torques: np.ndarray, limits) -> None:
        self.actions = (np.asarray(torques) / np.asarray(limits)).astype(np.float32)
        self.n = 0

    def begin_trial(self) -> None:
        self.n = 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.n += 1
        return self.actions[self.n - 1], None


def test_identify_on_a_short_trial(make_env) -> None:
    """identify() on a 0.2 s trial about a soft PD's input (no torque at its limit: identify does not clip)."""
    from brhl_baselines.feedback import PDController
    from brhl_baselines.lifted import identify, nominal_input

    env = make_env(period=0.2, max_episode_steps=40)
    n = env.unwrapped.n_steps
    limits = np.asarray(env.unwrapped.params.bionic.torque_limits)
    u0 = nominal_input(env, PDController.for_env(env, kp=(60.0, 30.0, 6.0), kd=(3.0, 1.0, 0.3)))
    assert u0.shape == (n, 3) and np.all(np.abs(u0) < 0.95 * limits)
    model = identify(env, u0)
    (nominal,) = evaluate(Replay(u0, limits), env, 1, seed=0)
    # the replay without the master (artificial leg unactuated) reproduces the env's bionic trajectory
    np.testing.assert_allclose(model.y0, nominal.trial["q"][:, 3:], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(model.r, nominal.trial["reference"])
    np.testing.assert_array_equal(model.grid, nominal.trial["grid"])
    assert model.control_dt == 0.005 and model.n_steps == n
    # each joint's response to its own torque pulse grows over the first steps, as for a rigid joint under
    # zero-order hold (p_j ~ Ts^2 (2j - 1) / 2J: ratios 3 and 5; measured 2.6-2.7 and 4.2-4.4)
    blocks = model.p.reshape(n, 3, n, 3)
    for i in range(3):
        own = blocks[:3, i, 0, i]
        assert 0 < own[0] < own[1] < own[2] and 2.0 < own[1] / own[0] < 3.2, own
    assert np.all(np.diag(model.feedthrough_deg()) > 0)  # a torque moves its own joint the same way at once
    # columns against independent perturbed trials of the env (master on, float32 actions)
    delta = 0.05
    for j, i in ((0, 0), (5, 1), (12, 1), (39, 2)):
        u = u0.copy()
        u[j, i] += delta
        (perturbed,) = evaluate(Replay(u, limits), env, 1, seed=0)
        dy = (perturbed.trial["q"][:, 3:] - nominal.trial["q"][:, 3:]).ravel() / delta
        col = model.p[:, 3 * j + i]
        np.testing.assert_allclose(dy, col, rtol=0, atol=5e-3 * np.abs(col).max(), err_msg=f"column {(j, i)}")


@pytest.mark.parametrize("cls, x_feedback, x_learning", SCHEMES[:3])
def test_predict_rms_from_an_initial_input_is_what_the_controller_measures(cls, x_feedback, x_learning) -> None:
    """initial_input="model": f_1 is a given feed-forward; the lifted prediction starts from it too."""
    cfg = ILCConfig(gamma=per_degree(x_feedback), gamma_prime=per_degree(x_learning), lead=1, initial_input="model")
    env = ToyLiftedEnv(obs_dtype=np.float64)
    raw = env.unwrapped
    n = raw.n_steps
    f0 = np.outer(np.sin(np.linspace(0.0, np.pi, n)), [2.0, -1.0, 0.5])  # N m, a smooth first input
    ctrl = cls(replace(cfg, initial_input="model"), raw.params.bionic.torque_limits, raw.control_dt, n,
               initial_feedforward=f0)
    predicted = LiftedILC(toy_model(env), ctrl.config).predict_rms(K, initial=f0)
    measured = [t["rms_deg"] for t in run_exact(ctrl, env, K)]
    np.testing.assert_allclose(predicted, measured, rtol=0, atol=1e-9)
    zero = LiftedILC(toy_model(env), replace(ctrl.config, initial_input="zero")).predict_rms(K)
    assert not np.allclose(predicted[0], zero[0])  # the initial input changed the first trial
