"""``brhl_baselines.contract``: the controller protocol, the evaluator; feedback baselines and presets on the env."""

from __future__ import annotations

import numpy as np
import pytest
from toy import N_STEPS, ToyLiftedEnv, per_degree

from brhl_baselines.contract import Controller, IterationRecord, TrialController, evaluate, record_of
from brhl_baselines.feedback import ComputedTorqueController, PDController
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import PAPER, ILCConfig
from brhl_baselines.presets import TUNED_PATH, make_ilc
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.unit


class PredictOnly:
    """An SB3-model-like controller: ``predict`` and nothing else; a recurrent state counts the steps."""

    def __init__(self, action=(0.05, 0.1, -0.02)) -> None:
        self.action = np.asarray(action, dtype=np.float32)
        self.calls: list[tuple] = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls.append((state, bool(episode_start[0]), deterministic))
        return self.action.copy(), (0 if state is None else state + 1)


def test_controllers_satisfy_the_protocol(make_env) -> None:
    env = make_env()
    for ctrl in (OpenClosedILC.for_env(env, PAPER), PDController.for_env(env), ComputedTorqueController.for_env(env),
                 PredictOnly()):
        assert isinstance(ctrl, Controller)
    assert not isinstance(object(), Controller)


def test_evaluate_records_by_hand() -> None:
    env = ToyLiftedEnv()
    ctrl = OpenClosedILC.for_env(env, ILCConfig(gamma=per_degree(0.2), gamma_prime=per_degree(0.5), lead=1))
    records = evaluate(ctrl, env, 4, seed=3)
    assert len(records) == 4 and all(isinstance(r, IterationRecord) for r in records)
    assert [r.iteration for r in records] == [1, 2, 3, 4]
    assert ctrl.iteration == 4  # end_trial after every trial
    for r in records:
        t = r.trial
        grid = t["grid"]
        err_deg = np.degrees(t["error"][grid])
        assert r.rms_deg == t["rms_deg"]
        assert r.rms_deg == pytest.approx(np.sqrt(np.mean(err_deg[:, 1] ** 2)), rel=1e-12)
        assert r.rms_joints_deg == (t["rms_deg_joints"]["hip"], t["rms_deg_joints"]["knee"],
                                    t["rms_deg_joints"]["ankle"])
        assert r.rms_all_deg == pytest.approx(np.sqrt(np.sum(err_deg**2) / err_deg.size), rel=1e-12)
        assert r.peak_err_deg == pytest.approx(np.max(np.abs(err_deg[:, 1])), rel=1e-12)
        assert r.effort_rms_nm == pytest.approx(np.sqrt(np.sum(t["torque"][:, 3:] ** 2) / (3 * N_STEPS)), rel=1e-12)
        assert r.status == "ok" and r.wall_s > 0
    assert records[-1].rms_deg < records[0].rms_deg  # it learned
    assert "trial" not in repr(records[0])


def test_record_of_a_terminated_trial() -> None:
    env = ToyLiftedEnv(terminate_at=10)
    records = evaluate(PredictOnly(), env, 2)
    assert [r.status for r in records] == ["terminated: toy stop"] * 2
    assert all(r.trial["steps"] == 10 for r in records)
    rec = record_of(7, records[0].trial, 0.5)
    assert rec.iteration == 7 and rec.wall_s == 0.5 and rec.status == "terminated: toy stop"
    grid = records[0].trial["grid"]
    assert grid.size == 2  # the grid points reached before the stop
    assert rec.rms_deg == pytest.approx(float(np.degrees(np.sqrt(np.mean(records[0].trial["error"][grid, 1] ** 2)))))


@pytest.mark.parametrize("iterations", [0, -1, 2.0, None])
def test_evaluate_rejects_bad_iterations(iterations) -> None:
    with pytest.raises(ArgumentError, match="iterations"):
        evaluate(PredictOnly(), ToyLiftedEnv(), iterations)


def test_a_predict_only_controller_runs() -> None:
    ctrl = PredictOnly()
    env = ToyLiftedEnv()
    records = evaluate(ctrl, env, 3, seed=0)
    assert len(records) == 3 and [r.status for r in records] == ["ok"] * 3
    assert len(ctrl.calls) == 3 * N_STEPS
    # state threads through a trial and restarts with it; episode_start only on each trial's first step
    for k in range(3):
        trial_calls = ctrl.calls[k * N_STEPS:(k + 1) * N_STEPS]
        assert [c[0] for c in trial_calls] == [None] + list(range(N_STEPS - 1))
        assert [c[1] for c in trial_calls] == [True] + [False] * (N_STEPS - 1)
        assert all(c[2] for c in trial_calls)
    np.testing.assert_allclose(records[0].trial["torque"][:, 3:], np.broadcast_to(ctrl.action * 100.0, (N_STEPS, 3)),
                               rtol=1e-6)


def test_a_recurrent_state_can_live_on_across_the_trials_of_an_experiment() -> None:
    """With ``carry_state`` the state threads through all trials, ``episode_start`` true only at the first step."""
    ctrl = PredictOnly()
    evaluate(ctrl, ToyLiftedEnv(), 3, seed=0, carry_state=True, deterministic=False)
    assert [c[0] for c in ctrl.calls] == [None] + list(range(3 * N_STEPS - 1))
    assert [c[1] for c in ctrl.calls] == [True] + [False] * (3 * N_STEPS - 1)
    assert not any(c[2] for c in ctrl.calls)  # a stochastic evaluation asks for sampled actions
    again = PredictOnly()
    evaluate(again, ToyLiftedEnv(), 2, seed=0, carry_state=True)  # a new experiment starts afresh
    assert again.calls[0][:2] == (None, True)


@pytest.mark.parametrize("name, value", [("carry_state", 1), ("deterministic", "yes")])
def test_evaluate_names_a_bad_flag(name, value) -> None:
    with pytest.raises(ArgumentError, match=name):
        evaluate(PredictOnly(), ToyLiftedEnv(), 1, **{name: value})


def test_evaluate_needs_the_trial_record() -> None:
    class NoRecord(ToyLiftedEnv):
        def step(self, action):
            obs, reward, terminated, truncated, info = super().step(action)
            info.pop("trial", None)
            return obs, reward, terminated, truncated, info

    with pytest.raises(RuntimeError, match="info\\['trial'\\]"):
        evaluate(PredictOnly(), NoRecord(), 1)


def test_trial_controller_counts_steps() -> None:
    class Echo(TrialController):
        def act(self, observation, step):
            return np.full(3, step / 100.0)

    ctrl = Echo()
    a, state = ctrl.predict(np.zeros(32))  # no begin_trial yet: starts at step 0
    assert state is None and a.dtype == np.float32 and a[0] == 0.0
    assert ctrl.predict(np.zeros(32))[0][0] == pytest.approx(0.01)
    ctrl.begin_trial()
    assert ctrl.predict(np.zeros(32))[0][0] == 0.0
    with pytest.raises(NotImplementedError):
        TrialController().predict(np.zeros(32))


def test_the_float_form_of_act_gives_predict_the_array_forms_actions_bit_for_bit() -> None:
    """PD and ILC predict through ``act_floats``; with it switched off, through ``act``: the same float32 bytes."""
    config = ILCConfig(gamma=(2.0, 0.7, 0.3), gamma_d=(0.05, 0.17, 0.01), saturation=None)
    makers = (lambda: PDController((150.0, 100.0, 30.0)),
              lambda: OpenClosedILC(config, (150.0, 100.0, 30.0), 0.005, 40))
    for make in makers:
        fast, slow = make(), make()
        assert type(fast)._floats
        slow._floats = False  # the array form
        rng = np.random.default_rng(5)
        for step in range(40):
            obs = rng.normal(0.0, 2.0, 32).astype(np.float32)
            if step == 7:
                obs[7] = np.nan
            a, b = fast.predict(obs)[0], slow.predict(obs)[0]
            assert a.dtype == b.dtype == np.float32 and a.tobytes() == b.tobytes(), (type(fast).__name__, step)


def test_a_subclass_that_overrides_act_is_not_bypassed_by_the_float_form() -> None:
    class Halved(PDController):
        def act(self, observation, step):
            return super().act(observation, step) / 2

    class BothForms(Halved):
        def act_floats(self, observation, step):
            return [0.25, 0.25, 0.25]

    obs = np.random.default_rng(6).normal(0.0, 1.0, 32).astype(np.float32)
    full, half = PDController((150.0, 100.0, 30.0)).predict(obs)[0], Halved((150.0, 100.0, 30.0)).predict(obs)[0]
    assert not Halved._floats and BothForms._floats
    assert np.array_equal(half, (full.astype(np.float64) / 2).astype(np.float32))
    assert BothForms((150.0, 100.0, 30.0)).predict(obs)[0].tolist() == [0.25, 0.25, 0.25]


# -- the real environment -----------------------------------------------------------------------------
def test_feedback_baselines_do_not_learn(make_env) -> None:
    env = make_env()
    pd = [r.rms_deg for r in evaluate(PDController.for_env(env), env, 3, seed=0)]
    ct_records = evaluate(ComputedTorqueController.for_env(env), env, 3, seed=0)
    ct = [r.rms_deg for r in ct_records]
    assert all(r.status == "ok" for r in ct_records)
    assert pd[0] == pd[1] == pd[2] and ct[0] == ct[1] == ct[2]  # the nominal env repeats bit for bit
    assert ct[0] < pd[0]


def test_pd_controller_law() -> None:
    ctrl = PDController((150.0, 100.0, 30.0), kp=(600.0, 300.0, 60.0), kd=(30.0, 10.0, 3.0))
    obs = np.zeros(32, dtype=np.float32)
    obs[6:9] = [0.01, 0.02, -0.01]  # reference_q
    obs[0:3] = [0.0, 0.01, 0.0]  # bionic_q
    obs[9:12] = [0.1, 0.0, 0.0]  # reference_qd
    obs[3:6] = [0.0, 0.2, 0.0]  # bionic_qd
    a, _ = ctrl.predict(obs)
    tau = np.array([600 * 0.01 + 30 * 0.1, 300 * 0.01 - 10 * 0.2, 60 * -0.01])
    np.testing.assert_allclose(a, tau / [150.0, 100.0, 30.0], rtol=1e-5)
    obs[6] = 3.0
    assert ctrl.predict(obs)[0][0] == 1.0  # clipped


def test_tuned_open_closed_ilc_learns(make_env) -> None:
    """The tuned preset more than halves E_RMS within five iterations, decreasing at every one of them.

    (Measured with the shipped ilc_tuned.json: 5.37, 2.32, 1.51, 1.28, 1.10 deg.)
    """
    if not TUNED_PATH.is_file():
        pytest.skip(f"{TUNED_PATH.name} is missing: run `python benchmarks/studies/tuning/tune_ilc.py`")
    env = make_env()
    records = evaluate(make_ilc(env, "open_closed", "tuned"), env, 5, seed=0)
    assert all(r.status == "ok" for r in records)
    rms = [r.rms_deg for r in records]
    assert rms[4] < rms[0] / 2, rms
    assert all(b < a for a, b in zip(rms, rms[1:], strict=False)), rms


def test_evaluate_without_a_seed_starts_a_new_experiment(make_env) -> None:
    from brhl_baselines.feedback import PDController

    env = make_env()
    ctrl = PDController.for_env(env)
    evaluate(ctrl, env, 2, seed=0)
    again = evaluate(ctrl, env, 2)  # no seed: a new experiment all the same, counted from 1
    assert [r.iteration for r in again] == [r.trial["iteration"] for r in again] == [1, 2]


def test_a_blown_up_trial_scores_with_its_last_error_held() -> None:
    """Never better than where it ended: the error after the blow-up is held for the rest of the trial."""
    import math

    from brhl_baselines.contract import record_of

    knee = np.array([0.01, 0.02, 0.05])  # rad, three recorded steps of an 8-step trial
    error = np.zeros((3, 3))
    error[:, 1] = knee
    trial = {"steps": 3, "error": error, "grid": np.array([1]), "rms_deg": math.degrees(0.02),
             "rms_deg_joints": {"hip": 0.0, "knee": math.degrees(0.02), "ankle": 0.0}, "torque": np.zeros((3, 6)),
             "completed": False, "termination_reason": "blow-up"}
    held = record_of(1, trial, 0.0, n_steps=8, grid_every=2)  # grid rows 1, 3, 5, 7: 0.02 then 0.05 held
    expected = math.degrees(math.sqrt((0.02**2 + 3 * 0.05**2) / 4))
    assert held.rms_deg == pytest.approx(expected, rel=1e-12)
    assert held.rms_deg > trial["rms_deg"]  # the partial record alone would have scored better
    assert held.peak_err_deg == pytest.approx(math.degrees(0.05))
    assert held.status == "terminated: blow-up"
    assert record_of(1, trial, 0.0).rms_deg == trial["rms_deg"]  # without the trial's length: as recorded
