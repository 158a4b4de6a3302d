"""The ILC law of ``brhl_baselines.ilc`` on a toy plant whose trial-to-trial recursion is known in closed form.

Toy plant (tests/toy.py): y(t_{n+1}) = b u(t_n) per joint. With gains per radian gamma_r = gamma * 180/pi,
lead 1, accumulated feedback and S the strict lower shift::

    e_{k+1} = (I + b gamma_r S)^-1 [(I - Q) r + (1 - b gamma'_r) Q e_k],   e_1 = (I + b gamma_r S)^-1 r.

Two ways of running: ``exact`` drives the controller's ``act`` with float64 observations and actions
(the law itself, to 1e-12); ``evaluate`` goes through :func:`brhl_baselines.contract.evaluate` with float32
observations and the float32 actions of ``predict``, so it agrees only to float32 resolution (~1e-8 rad).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from toy import (
    DEG,
    LIMITS,
    N_STEPS,
    ToyLiftedEnv,
    closed_form_errors,
    error_seen,
    per_degree,
    run_exact,
)

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import ClosedLoopILC, OpenClosedILC, OpenLoopILC
from brhl_baselines.ilc_config import PAPER, ILCConfig, gain_matrix
from brhl_baselines.presets import make_ilc, paper_config
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.unit

K = 6


class Runner:
    def __init__(self, kind: str) -> None:
        self.kind = kind
        # float32 observations and actions: ~1e-7 relative; errors here are below 0.3 rad
        self.atol = 1e-12 if kind == "exact" else 1e-6

    def env(self, **kwargs) -> ToyLiftedEnv:
        return ToyLiftedEnv(obs_dtype=np.float64 if self.kind == "exact" else np.float32, **kwargs)

    def run(self, controller, env: ToyLiftedEnv, iterations: int = K) -> list[dict]:
        if self.kind == "exact":
            return run_exact(controller, env, iterations)
        records = evaluate(controller, env, iterations, seed=0)
        return [r.trial for r in records]


@pytest.fixture(params=["exact", "evaluate"])
def runner(request) -> Runner:
    return Runner(request.param)


def assert_errors(trials: list[dict], expected: list[np.ndarray], atol: float) -> None:
    assert len(trials) == len(expected)
    for k, (trial, e) in enumerate(zip(trials, expected, strict=True), start=1):
        np.testing.assert_allclose(trial["error"], e, rtol=0, atol=atol, err_msg=f"trial {k}")


# -- the closed-form recursion ------------------------------------------------------------------------
@pytest.mark.parametrize("q_filter_hz", [None, 20.0])
@pytest.mark.parametrize("x_learning", [0.5, 1.5, 2.5, (0.5, 1.5, 2.5)],
                         ids=["converging", "oscillating", "divergent", "mixed"])
def test_open_closed_ilc_follows_the_closed_form(runner: Runner, x_learning, q_filter_hz) -> None:
    x_feedback = (0.2, 0.3, 0.1)
    env = runner.env()
    cfg = ILCConfig(gamma=per_degree(x_feedback), gamma_prime=per_degree(x_learning), lead=1,
                    q_filter_hz=q_filter_hz)
    trials = runner.run(OpenClosedILC.for_env(env, cfg), env)
    expected = closed_form_errors(x_feedback, x_learning, K, q_filter_hz, env)
    assert_errors(trials, expected, runner.atol)
    # no clipping in the toy: the recursion assumes none
    assert max(np.abs(t["torque"]).max() for t in trials) < 0.9 * LIMITS.min()
    if x_learning == 2.5 and q_filter_hz is None:  # the divergent case does diverge
        assert trials[-1]["rms_deg"] > 1.5 * trials[0]["rms_deg"]
    if x_learning == 0.5 and q_filter_hz is None:
        assert trials[-1]["rms_deg"] < 0.1 * trials[0]["rms_deg"]


@pytest.mark.parametrize("q_filter_hz", [None, 20.0])
@pytest.mark.parametrize("x_learning", [0.5, 1.5, 2.5])
def test_open_loop_ilc_follows_the_closed_form(runner: Runner, x_learning, q_filter_hz) -> None:
    env = runner.env()
    cfg = ILCConfig(gamma_prime=per_degree(x_learning), lead=1, q_filter_hz=q_filter_hz)
    trials = runner.run(OpenLoopILC.for_env(env, cfg), env)
    assert_errors(trials, closed_form_errors(0.0, x_learning, K, q_filter_hz, env), runner.atol)


@pytest.mark.parametrize("q_filter_hz", [None, 20.0])
def test_closed_loop_ilc_follows_the_closed_form(runner: Runner, q_filter_hz) -> None:
    x_feedback = (0.5, 0.3, 0.4)
    env = runner.env()
    cfg = ILCConfig(gamma=per_degree(x_feedback), lead=1, q_filter_hz=q_filter_hz)
    trials = runner.run(ClosedLoopILC.for_env(env, cfg), env)
    expected = closed_form_errors(x_feedback, 0.0, K, q_filter_hz, env)
    assert_errors(trials, expected, runner.atol)
    if q_filter_hz is None:  # e_{k+1} = (I + b gamma_r S)^-1 e_k
        s = np.eye(N_STEPS, k=-1)
        for j, x in enumerate(x_feedback):
            for prev, cur in zip(trials, trials[1:], strict=False):
                np.testing.assert_allclose((np.eye(N_STEPS) + x * s) @ cur["error"][:, j], prev["error"][:, j],
                                           rtol=0, atol=runner.atol)


@pytest.mark.parametrize("x_learning", [0.5, 1.5, 2.5])
def test_open_loop_contracts_every_sample_by_one_minus_b_gamma_prime(runner: Runner, x_learning) -> None:
    env = runner.env()
    x = np.array([x_learning, 0.7, 1.2])
    trials = runner.run(OpenLoopILC.for_env(env, ILCConfig(gamma_prime=per_degree(x), lead=1)), env)
    np.testing.assert_allclose(trials[0]["error"], env.reference, rtol=0, atol=runner.atol)  # f_1 = 0, no feedback
    for prev, cur in zip(trials, trials[1:], strict=False):
        np.testing.assert_allclose(cur["error"], (1.0 - x) * prev["error"], rtol=0, atol=runner.atol)
    # the same per sample: a ratio wherever the error is not ~0 (r(t_N) = 0)
    big = np.abs(trials[-2]["error"]) > 1e-3
    ratio = trials[-1]["error"][big] / trials[-2]["error"][big]
    np.testing.assert_allclose(ratio, np.broadcast_to(1.0 - x, big.shape)[big], rtol=1e-12 if runner.kind == "exact"
                               else 1e-4)


def test_open_loop_ignores_the_feedback_gains(runner: Runner) -> None:
    cfg = ILCConfig(gamma=per_degree(0.4), gamma_d=2.0, gamma_prime=per_degree(0.5), lead=1)
    env = runner.env()
    ctrl = OpenLoopILC.for_env(env, cfg)
    assert np.all(gain_matrix("gamma", ctrl.config.gamma) == 0) and np.all(ctrl._g == 0)
    trials = runner.run(ctrl, env)
    assert_errors(trials, closed_form_errors(0.0, 0.5, K, None, env), runner.atol)
    # bit-identical to the general law with the feedback switched off
    env2 = runner.env()
    ref = runner.run(OpenClosedILC.for_env(env2, ILCConfig(gamma_prime=per_degree(0.5), lead=1)), env2)
    for a, b in zip(trials, ref, strict=True):
        np.testing.assert_array_equal(a["error"], b["error"])
        np.testing.assert_array_equal(a["torque"], b["torque"])


def test_closed_loop_ignores_the_learning_gains(runner: Runner) -> None:
    cfg = ILCConfig(gamma=per_degree(0.4), gamma_prime=per_degree(1.5), gamma_prime_d=3.0, lead=1)
    env = runner.env()
    trials = runner.run(ClosedLoopILC.for_env(env, cfg), env)
    assert_errors(trials, closed_form_errors(0.4, 0.0, K, None, env), runner.atol)
    env2 = runner.env()
    ref = runner.run(OpenClosedILC.for_env(env2, ILCConfig(gamma=per_degree(0.4), lead=1)), env2)
    for a, b in zip(trials, ref, strict=True):
        np.testing.assert_array_equal(a["error"], b["error"])


# -- the learning update itself -----------------------------------------------------------------------
def next_trial(ctrl, env: ToyLiftedEnv) -> dict:
    """One more trial of ``ctrl`` on ``env`` (plain reset), driven through ``act`` in float64."""
    obs, _ = env.reset()
    ctrl.begin_trial()
    for n in range(env.n_steps):
        obs, *_, info = env.step(ctrl.act(np.asarray(obs, dtype=np.float64), n))
    ctrl.end_trial(info["trial"])
    return info["trial"]


def gains_rad(gamma) -> np.ndarray:
    return gain_matrix("g", gamma) * DEG


def test_paper_law_eq2(runner: Runner) -> None:
    """Lead 0, no options, accumulate: f_2 = u_1 + G' e_1 at the same t_n; u_2 = u_1 + G e_2 + G' e_1."""
    cfg = ILCConfig(gamma=(0.3, 0.5, 0.2), gamma_prime=(1.0, 2.0, 0.5))
    env = runner.env()
    ctrl = OpenClosedILC.for_env(env, cfg)
    g, gp = gains_rad(cfg.gamma), gains_rad(cfg.gamma_prime)
    trials = runner.run(ctrl, env, 1)
    u1, e1 = trials[0]["torque"][:, 3:], error_seen(trials[0], lead=0)
    np.testing.assert_allclose(e1[0], 0.0)  # e(t_0): the trial starts on the reference
    np.testing.assert_allclose(e1[1:], trials[0]["error"][:-1])  # input n learns from e(t_n), before it acts
    np.testing.assert_allclose(u1, e1 @ g.T, rtol=0, atol=1e-5)  # f_1 = 0: the first trial is feedback alone
    np.testing.assert_allclose(ctrl.feedforward, u1 + e1 @ gp.T, rtol=0, atol=100 * runner.atol)
    assert ctrl.iteration == 1
    # the next trial applies Eq. 2: u_2 = u_1 + G e_2 + G' e_1
    t2 = next_trial(ctrl, env)
    u2, e2 = t2["torque"][:, 3:], error_seen(t2, lead=0)
    np.testing.assert_allclose(u2, u1 + e2 @ g.T + e1 @ gp.T, rtol=0, atol=100 * runner.atol)


@pytest.mark.parametrize("lead", [0, 1, 2, 5])
def test_lead_shifts_the_learned_error_and_holds_the_last(lead: int) -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    cfg = ILCConfig(gamma=0.3, gamma_prime=(1.0, 2.0, 0.5), lead=lead)
    ctrl = OpenClosedILC.for_env(env, cfg)
    (trial,) = run_exact(ctrl, env, 1)
    seen = error_seen(trial, lead)
    np.testing.assert_allclose(ctrl.feedforward, trial["torque"][:, 3:] + seen @ gains_rad(cfg.gamma_prime).T,
                               rtol=0, atol=1e-12)
    if lead:  # the last inputs learn from e(t_N)
        np.testing.assert_array_equal(seen[-lead:], np.broadcast_to(trial["error"][-1], (lead, 3)))


def test_parallel_architecture_does_not_accumulate_the_feedback(runner: Runner) -> None:
    cfg = ILCConfig(gamma=(0.3, 0.5, 0.2), gamma_prime=(1.0, 2.0, 0.5), accumulate_feedback=False)
    g, gp = gains_rad(cfg.gamma), gains_rad(cfg.gamma_prime)
    env = runner.env()
    ctrl = OpenClosedILC.for_env(env, cfg)
    (t1,) = runner.run(ctrl, env, 1)
    assert np.abs(t1["torque"]).max() > 1.0  # the feedback did act in trial 1 ...
    f2 = error_seen(t1, 0) @ gp.T
    tol = 100 * runner.atol
    np.testing.assert_allclose(ctrl.feedforward, f2, rtol=0, atol=tol)  # ... and is not in f_2
    # trial 2: u_2 = f_2 + G e_2 and f_3 = f_2 + G' e_2
    f2 = ctrl.feedforward.copy()
    t2 = next_trial(ctrl, env)
    e2 = error_seen(t2, 0)
    np.testing.assert_allclose(t2["torque"][:, 3:], f2 + e2 @ g.T, rtol=0, atol=tol)
    np.testing.assert_allclose(ctrl.feedforward, f2 + e2 @ gp.T, rtol=0, atol=tol)


def test_accumulated_and_parallel_differ_only_by_the_feedback() -> None:
    base = dict(gamma=0.4, gamma_prime=1.0, lead=1)
    env = ToyLiftedEnv(obs_dtype=np.float64)
    acc = OpenClosedILC.for_env(env, ILCConfig(**base))
    (t,) = run_exact(acc, env, 1)
    env = ToyLiftedEnv(obs_dtype=np.float64)
    par = OpenClosedILC.for_env(env, ILCConfig(**base, accumulate_feedback=False))
    run_exact(par, env, 1)
    np.testing.assert_allclose(acc.feedforward - par.feedforward, t["torque"][:, 3:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("with_feedback", [False, True])
def test_saturation_bounds_the_learned_input(runner: Runner, with_feedback: bool) -> None:
    sat = 0.1
    cfg = ILCConfig(gamma=0.3 if with_feedback else 0.0, gamma_prime=per_degree(2.5), lead=1, saturation=sat)
    env = runner.env()
    ctrl = OpenClosedILC.for_env(env, cfg)
    bound = sat * LIMITS
    peaks = []
    for _ in range(K):
        runner.run(ctrl, env, 1)  # one trial at a time; the controller keeps learning
        assert np.all(np.abs(ctrl.feedforward) <= bound + 1e-12)
        peaks.append(np.abs(ctrl.feedforward).max(axis=0))
    # the bound is reached (the knee's learned input wants 20 N m after one trial), so the test bites
    assert np.isclose(np.max(peaks), bound.max())
    # without the bound the same configuration goes far beyond it
    free = OpenClosedILC.for_env(env, ILCConfig(gamma=cfg.gamma, gamma_prime=cfg.gamma_prime, lead=1))
    runner.run(free, env, 1)
    assert np.abs(free.feedforward).max() > 1.5 * bound.max()


def test_open_loop_with_saturation_applies_only_the_bounded_input() -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    ctrl = OpenLoopILC.for_env(env, ILCConfig(gamma_prime=per_degree(2.5), lead=1, saturation=0.1))
    trials = run_exact(ctrl, env, 4)
    for t in trials:
        assert np.all(np.abs(t["torque"][:, 3:]) <= 0.1 * LIMITS + 1e-12)


def test_q_filter_is_applied_to_the_whole_learned_input() -> None:
    """f_2 = Q (u_1 + G' e_1), Q the matrix of brhl_baselines.lifted (the filter is linear, per joint)."""
    from brhl_baselines.lifted import q_filter_matrix

    env = ToyLiftedEnv(obs_dtype=np.float64)
    cfg = ILCConfig(gamma=0.2, gamma_prime=1.0, lead=1, q_filter_hz=20.0, q_filter_order=3)
    ctrl = OpenClosedILC.for_env(env, cfg)
    (t,) = run_exact(ctrl, env, 1)
    raw = t["torque"][:, 3:] + error_seen(t, 1) @ gains_rad(1.0).T
    q = q_filter_matrix(cfg, N_STEPS, env.control_dt)
    np.testing.assert_allclose(ctrl.feedforward, q @ raw, rtol=0, atol=1e-12)
    assert np.abs(ctrl.feedforward - raw).max() > 1e-3  # the filter did something


def test_forget_starts_a_new_experiment() -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    ctrl = OpenClosedILC.for_env(env, ILCConfig(gamma=0.2, gamma_prime=1.0, lead=1))
    first = run_exact(ctrl, env, 3)
    assert ctrl.iteration == 3 and np.any(ctrl.feedforward != 0)
    ctrl.forget()
    assert ctrl.iteration == 0 and np.all(ctrl.feedforward == 0)
    again = run_exact(ctrl, env, 3)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a["error"], b["error"])


def test_a_terminated_trial_is_learned_from_what_was_recorded() -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64, terminate_at=10)
    ctrl = OpenClosedILC.for_env(env, ILCConfig(gamma=0.2, gamma_prime=(1.0, 2.0, 0.5), lead=2))
    (t,) = run_exact(ctrl, env, 1)
    assert t["steps"] == 10 and not t["completed"]
    gp = gains_rad((1.0, 2.0, 0.5))
    f = ctrl.feedforward
    assert f.shape == (N_STEPS, 3)
    np.testing.assert_allclose(f[:10], t["torque"][:, 3:] + error_seen(t, 2) @ gp.T, rtol=0, atol=1e-12)
    # beyond the recorded steps: no input was applied, the last error is held
    np.testing.assert_allclose(f[10:], np.broadcast_to(t["error"][-1] @ gp.T, (N_STEPS - 10, 3)), atol=1e-12)


def test_stepping_past_the_trial_is_refused() -> None:
    env = ToyLiftedEnv()
    ctrl = OpenClosedILC.for_env(env, PAPER)
    with pytest.raises(ArgumentError, match="begin_trial"):
        ctrl.act(np.zeros(32), N_STEPS)


# -- validation ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("value, expected", [
    (0, np.zeros((3, 3))),
    (0.0, np.zeros((3, 3))),
    (2.5, 2.5 * np.eye(3)),
    ((1.0, 2.0, 3.0), np.diag([1.0, 2.0, 3.0])),
    ([1, 2, 3], np.diag([1.0, 2.0, 3.0])),
    (np.zeros((3, 3)), np.zeros((3, 3))),
    ([[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 3.0]], [[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 3.0]]),
])
def test_gain_matrix_accepts(value, expected) -> None:
    g = gain_matrix("gamma_prime", value)
    assert g.shape == (3, 3)
    np.testing.assert_array_equal(g, np.asarray(expected, dtype=float))


BAD_GAINS = [
    pytest.param([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric", id="non-symmetric"),
    pytest.param(np.diag([1.0, -1.0, 1.0]), "positive definite", id="indefinite"),
    pytest.param([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "positive definite", id="indefinite-full"),
    pytest.param(-1.0, "positive definite", id="negative"),
    pytest.param((1.0, -2.0, 1.0), "positive definite", id="negative-entry"),
    pytest.param(float("nan"), "finite", id="nan"),
    pytest.param((1.0, float("nan"), 1.0), "finite", id="nan-entry"),
    pytest.param(float("inf"), "finite", id="inf", marks=pytest.mark.filterwarnings("ignore::RuntimeWarning")),
    pytest.param((1.0, 2.0), "shape", id="two-values"),
    pytest.param(np.eye(2), "shape", id="2x2"),
    pytest.param(np.ones((3, 3, 1)), "shape", id="3x3x1"),
    pytest.param(np.ones(9), "shape", id="nine-values"),
    pytest.param("stiff", "number", id="string"),
    pytest.param(None, "must be", id="none"),
]


@pytest.mark.parametrize("value, words", BAD_GAINS)
def test_gain_matrix_rejects(value, words) -> None:
    with pytest.raises(ArgumentError, match="gamma_prime") as info:
        gain_matrix("gamma_prime", value)
    assert words in str(info.value)


def test_infinite_scalar_gain_is_reported_as_given() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ArgumentError, match="gamma_prime") as info:
            gain_matrix("gamma_prime", float("inf"))
    assert "nan" not in str(info.value)


@pytest.mark.parametrize("field", ["gamma", "gamma_prime", "gamma_d", "gamma_prime_d"])
@pytest.mark.parametrize("value, words", BAD_GAINS[:3] + BAD_GAINS[5:6] + BAD_GAINS[8:9])
def test_config_rejects_bad_gains_naming_the_field(field, value, words) -> None:
    with pytest.raises(ArgumentError, match=f"^{field} must") as info:
        ILCConfig(**{field: value})
    assert words in str(info.value)


@pytest.mark.parametrize("kwargs, field", [
    ({"lead": -1}, "lead"),
    ({"lead": 1.5}, "lead"),
    ({"q_filter_hz": 0.0}, "q_filter_hz"),
    ({"q_filter_hz": -5.0}, "q_filter_hz"),
    ({"q_filter_hz": float("nan")}, "q_filter_hz"),
    ({"q_filter_hz": float("inf")}, "q_filter_hz"),
    ({"q_filter_order": 0}, "q_filter_order"),
    ({"saturation": 0.0}, "saturation"),
    ({"saturation": -0.1}, "saturation"),
    ({"saturation": float("nan")}, "saturation"),
])
def test_config_rejects_bad_options(kwargs, field) -> None:
    with pytest.raises(ArgumentError, match=f"^{field} must"):
        ILCConfig(**kwargs)


def test_config_accepts_the_documented_options() -> None:
    cfg = ILCConfig(gamma=1.0, gamma_prime=(1.0, 2.0, 3.0), gamma_d=np.eye(3), lead=0, q_filter_hz=12.5,
                    q_filter_order=4, accumulate_feedback=False, saturation=0.5)
    assert cfg.lead == 0 and cfg.q_filter_hz == 12.5


@pytest.mark.parametrize("hz", [100.0, 150.0])
def test_q_filter_above_nyquist_is_rejected(hz: float) -> None:
    with pytest.raises(ArgumentError, match="q_filter_hz.*Nyquist"):
        OpenClosedILC(ILCConfig(q_filter_hz=hz), LIMITS, control_dt=0.005, n_steps=N_STEPS)
    OpenClosedILC(ILCConfig(q_filter_hz=99.0), LIMITS, control_dt=0.005, n_steps=N_STEPS)  # just below: fine
    # Nyquist follows the control period
    with pytest.raises(ArgumentError, match="q_filter_hz"):
        OpenClosedILC(ILCConfig(q_filter_hz=hz / 2), LIMITS, control_dt=0.01, n_steps=N_STEPS)


@pytest.mark.parametrize("limits", [(100.0, 100.0), (100.0, 0.0, 100.0), (100.0, -1.0, 100.0)])
def test_torque_limits_are_validated(limits) -> None:
    with pytest.raises(ArgumentError, match="torque_limits"):
        OpenClosedILC(PAPER, limits)


def test_for_env_takes_the_sizes_of_the_env() -> None:
    env = ToyLiftedEnv(n_steps=24, control_dt=0.01, torque_limits=(50.0, 60.0, 70.0))
    ctrl = OpenClosedILC.for_env(env, PAPER)
    assert ctrl.n_steps == 24 and ctrl.control_dt == 0.01
    np.testing.assert_array_equal(ctrl.limits, [50.0, 60.0, 70.0])
    assert ctrl.feedforward.shape == (24, 3)


def test_action_is_the_normalized_torque() -> None:
    env = ToyLiftedEnv(torque_limits=(50.0, 60.0, 70.0))
    cfg = ILCConfig(gamma=(1.0, 2.0, 3.0))
    ctrl = OpenClosedILC.for_env(env, cfg)
    obs = np.zeros(32)
    obs[6:9] = np.radians([1.0, 1.0, 1.0])  # 1 deg of error on every joint
    a, state = ctrl.predict(obs)
    assert state is None and a.dtype == np.float32
    np.testing.assert_allclose(a, np.array([1.0, 2.0, 3.0]) / np.array([50.0, 60.0, 70.0]), rtol=1e-6)
    obs[6:9] = [10.0, -10.0, 0.0]  # the torque limits clip
    np.testing.assert_allclose(ctrl.predict(obs)[0], [1.0, -1.0, 0.0])


def test_paper_gains() -> None:
    assert PAPER.gamma == 1.0 and PAPER.gamma_prime == 25.0
    assert PAPER.lead == 0 and PAPER.q_filter_hz is None and PAPER.saturation is None and PAPER.accumulate_feedback
    assert paper_config("open_closed") == PAPER
    assert paper_config("open_loop").gamma == 0.0 and paper_config("open_loop").gamma_prime == 25.0
    assert paper_config("closed_loop").gamma_prime == 0.0 and paper_config("closed_loop").gamma == 1.0
    with pytest.raises(ArgumentError, match="scheme"):
        paper_config("bang_bang")


def test_make_ilc_presets() -> None:
    env = ToyLiftedEnv()
    for scheme, cls in (("open_closed", OpenClosedILC), ("open_loop", OpenLoopILC), ("closed_loop", ClosedLoopILC)):
        ctrl = make_ilc(env, scheme, "paper")
        assert type(ctrl) is cls and ctrl.n_steps == N_STEPS
    with pytest.raises(ArgumentError, match="preset"):
        make_ilc(env, "open_closed", "best")
    with pytest.raises(ArgumentError, match="scheme"):
        make_ilc(env, "bang_bang", "paper")
    # the model-designed preset exists for the open-closed law only, read from ilc_auto.json
    import json

    from brhl_baselines.presets import AUTO_PATH

    auto = make_ilc(env, "open_closed", "auto")
    assert type(auto) is OpenClosedILC
    assert list(auto.config.gamma) == json.loads(AUTO_PATH.read_text())["best"]["config"]["gamma"]
    with pytest.raises(ArgumentError, match="open_closed"):
        make_ilc(env, "closed_loop", "auto")


def test_gains_are_per_degree() -> None:
    """1 N m/deg of G' learns 180/pi N m per rad of error."""
    env = ToyLiftedEnv(obs_dtype=np.float64)
    ctrl = OpenLoopILC.for_env(env, ILCConfig(gamma_prime=1.0, lead=1))
    (t,) = run_exact(ctrl, env, 1)
    np.testing.assert_allclose(ctrl.feedforward, t["error"] * (180.0 / math.pi), rtol=1e-13)


def test_no_warning_without_feedthrough() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        OpenClosedILC(ILCConfig(gamma_prime=1e3), LIMITS)


def test_the_paper_gains_read_per_radian_are_57_times_smaller() -> None:
    deg, rad = paper_config("open_closed", "deg"), paper_config("open_closed", "rad")
    assert rad.gamma == pytest.approx(deg.gamma * math.pi / 180.0)
    assert rad.gamma_prime == pytest.approx(25.0 * math.pi / 180.0)
    assert paper_config("open_loop", "rad").gamma == 0.0
    with pytest.raises(ArgumentError, match="reading"):
        paper_config("open_closed", "grad")


def test_initial_input_model_starts_from_the_model_feedforward(make_env) -> None:
    """Open-loop ILC's first trial applies exactly the model's torques; that is computed torque at zero error."""
    import gymnasium as gym

    from brhl_baselines.feedback import ComputedTorqueController, model_feedforward
    from brhl_gym.envs.track import OBS_INDEX

    env = make_env()
    raw = env.unwrapped
    f0 = model_feedforward(env)
    limits = np.asarray(raw.params.bionic.torque_limits)
    assert f0.shape == (raw.n_steps, 3) and np.all(np.abs(f0) <= limits)
    # the computed-torque controller on an observation exactly on the reference gives the same torque
    ct = ComputedTorqueController.for_env(env)
    t = np.arange(raw.n_steps) * raw.control_dt - raw.delay
    q, qd, _ = raw.bionic_gait.sample(t)
    for n in (0, 40, 97):
        obs = np.zeros(gym.spaces.flatdim(env.observation_space))
        obs[OBS_INDEX["bionic_q"]] = obs[OBS_INDEX["reference_q"]] = q[n]
        obs[OBS_INDEX["bionic_qd"]] = obs[OBS_INDEX["reference_qd"]] = qd[n]
        np.testing.assert_allclose(ct.act(obs, n) * limits, np.clip(f0[n], -limits, limits), atol=1e-9)
    ilc = OpenLoopILC.for_env(env, ILCConfig(gamma_prime=0.5, initial_input="model"))
    trial = evaluate(ilc, env, 1, seed=0)[0].trial
    np.testing.assert_allclose(trial["action"] * limits, f0, atol=1e-4)  # float32 actions
    zero = evaluate(OpenLoopILC.for_env(env, ILCConfig(gamma_prime=0.5)), env, 1, seed=0)[0]
    assert evaluate(ilc, env, 1, seed=0)[0].rms_deg < 0.5 * zero.rms_deg  # the model's input is much better


def test_initial_input_is_checked() -> None:
    with pytest.raises(ArgumentError, match="initial_input"):
        ILCConfig(initial_input="random")
    with pytest.raises(ArgumentError, match="initial_feedforward"):
        OpenClosedILC(ILCConfig(initial_input="model"), (100.0, 100.0, 30.0))


# -- a policy's trial as the first input (warm start) ---------------------------------------------------
class ConstantPolicy:
    """A controller of the contract that always asks for one normalized action, counting its hooks."""

    def __init__(self, action) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.calls = {"predict": 0, "forget": 0, "begin_trial": 0, "end_trial": 0}

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls["predict"] += 1
        return self.action, None

    def forget(self) -> None:
        self.calls["forget"] += 1

    def begin_trial(self) -> None:
        self.calls["begin_trial"] += 1

    def end_trial(self, trial) -> None:
        self.calls["end_trial"] += 1


@pytest.mark.parametrize("accumulate", [True, False])
def test_an_initial_policy_runs_the_first_trial_and_the_law_learns_from_its_input(accumulate: bool) -> None:
    env = ToyLiftedEnv(obs_dtype=np.float64)
    policy = ConstantPolicy([0.1, -0.2, 0.3])
    config = ILCConfig(gamma=0.2, gamma_prime=(1.0, 2.0, 0.5), lead=1, accumulate_feedback=accumulate)
    ctrl = OpenClosedILC.for_env(env, config, initial_policy=policy)
    (first,) = run_exact(ctrl, env, 1)
    # the first trial is the policy's alone: its torque, no feedback of the law's added
    np.testing.assert_array_equal(first["torque"][:, 3:], np.broadcast_to(policy.action * LIMITS, (N_STEPS, 3)))
    # f_2 = u_1 + G' e_1(t_{n+1}): the policy's input is the base, in either architecture
    f2 = first["torque"][:, 3:] + error_seen(first, 1) @ gains_rad((1.0, 2.0, 0.5)).T
    np.testing.assert_allclose(ctrl.feedforward, f2, rtol=0, atol=1e-12)
    # from the second trial on the law acts alone: exactly the law started from f_2
    (second,) = run_exact(ctrl, env, 1)
    alone = OpenClosedILC.for_env(env, config)
    alone.feedforward = f2.copy()
    (same,) = run_exact(alone, env, 1)
    np.testing.assert_array_equal(second["torque"], same["torque"])
    # the policy acted in the first trial only and saw that trial's end; it forgot once, when the ILC was made
    assert (policy.calls["predict"], policy.calls["end_trial"], policy.calls["forget"]) == (N_STEPS, 1, 1)
    # a new experiment starts from the policy's trial again
    ctrl.forget()
    (again,) = run_exact(ctrl, env, 1)
    np.testing.assert_array_equal(again["torque"], first["torque"])


def test_an_initial_policy_needs_a_controller_and_the_zero_initial_input() -> None:
    env = ToyLiftedEnv()
    with pytest.raises(ArgumentError, match="initial_policy.*predict"):
        OpenClosedILC.for_env(env, PAPER, initial_policy=object())
    model_start = ILCConfig(initial_input="model")
    with pytest.raises(ArgumentError, match="initial_input.*'zero'"):
        OpenClosedILC(model_start, LIMITS, env.control_dt, N_STEPS, initial_feedforward=np.zeros((N_STEPS, 3)),
                      initial_policy=ConstantPolicy([0.0, 0.0, 0.0]))


def test_the_plain_float_step_equals_the_matrix_step_bit_for_bit() -> None:
    """Diagonal gains take the per-step float path; it must give the matrix path's action and records exactly."""
    config = ILCConfig(gamma=(2.0, 0.7, 0.3), gamma_d=(0.05, 0.17, 0.01), saturation=None)
    fast, slow = (OpenClosedILC(config, (150.0, 100.0, 30.0), 0.005, 40) for _ in range(2))
    slow._diagonal = None  # the matrix form
    assert fast._diagonal is not None
    rng = np.random.default_rng(3)
    for c in (fast, slow):
        c.feedforward = np.random.default_rng(4).normal(0.0, 60.0, (40, 3))
    for step in range(40):
        obs = rng.normal(0.0, 2.0, 32)
        if step == 7:
            obs[7] = np.nan  # a non-finite error goes the matrix way on both
        a, b = fast.act(obs, step), slow.act(obs, step)
        assert a.tobytes() == b.tobytes(), step
    for name in ("_u", "_e", "_de"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name), equal_nan=True), name
