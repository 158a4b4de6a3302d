"""RL baselines: tiny-budget training, save/load round trip, the common evaluator, the YAML table."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from studies import load

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from brhl_baselines.contract import Controller, evaluate  # noqa: E402
from brhl_baselines.feedback import PDController  # noqa: E402
from brhl_baselines.rl import (  # noqa: E402
    ALGORITHMS,
    RESIDUAL_SCALE,
    ResidualPD,
    RLController,
    algorithm_class,
    hyperparameters,
    make_training_env,
)
from brhl_baselines.train_rl import Settings, budget_steps, main  # noqa: E402
from brhl_gym.envs.track import OBS_INDEX  # noqa: E402
from brhl_gym.errors import ArgumentError  # noqa: E402

pytestmark = pytest.mark.integration

TINY = {"ppo": {"n_steps": 160, "batch_size": 80, "n_epochs": 1}, "sac": {"learning_starts": 80},
        "td3": {"learning_starts": 80}}


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGORITHMS)
def test_tiny_training_saves_loads_and_predicts_identically(tmp_path: Path, algo: str) -> None:
    save = tmp_path / f"{algo}_torque.zip"
    record = main(Settings(algo=algo, variant="torque", steps=160, eval_every=1, eval_seeds=(0,), out=tmp_path,
                           save=save, progress=False, extra=TINY[algo]))
    assert save.is_file() and save.with_suffix(".json").is_file()
    assert record["total_steps"] == 160 and record["episodes"] == 1
    # the untrained policy (episode 0) and the policy after the one training episode were evaluated
    assert [c["episode"] for c in record["curve"]] == [0, 1]
    assert all(np.isfinite(c["rms_deg"]) for c in record["curve"])

    env = gym.make("BRHL/Track-v0")
    loaded = RLController.load(save, "torque", env)
    assert isinstance(loaded, Controller)
    obs = np.random.default_rng(0).normal(size=(8, 32)).astype(np.float32) * 0.3
    raw = algorithm_class(algo).load(save, device="cpu")
    for o in obs:
        # the loaded model is the numpy export saved beside the zip: SB3's action to float rounding
        np.testing.assert_allclose(loaded.predict(o)[0], raw.predict(o, deterministic=True)[0], atol=1e-5)
    # the evaluator scores the loaded model like any controller; the last curve point is that policy
    rec = evaluate(loaded, env, 1, seed=0)[0]
    assert rec.rms_deg == pytest.approx(record["curve"][-1]["rms_deg"], rel=1e-4)
    env.close()


def test_residual_variant_adds_a_scaled_residual_to_pd() -> None:
    env = gym.make("BRHL/Track-v0")
    limits = env.unwrapped.params.bionic.torque_limits
    obs, _ = env.reset(seed=0)
    pd = PDController(limits).act(obs.astype(np.float64), 0)
    combined = ResidualPD(limits)(obs, np.array([0.5, -0.5, 0.0]))
    np.testing.assert_allclose(combined, np.clip(pd + RESIDUAL_SCALE * np.array([0.5, -0.5, 0.0]), -1, 1), atol=1e-6)
    env.close()


def test_residual_training_env_with_zero_residual_is_the_pd_controller() -> None:
    wrapped = make_training_env("residual")
    obs, _ = wrapped.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = wrapped.step(np.zeros(3, np.float32))
        if terminated or truncated:
            break
    env = gym.make("BRHL/Track-v0")
    pd = evaluate(PDController.for_env(env), env, 1, seed=0)[0]
    assert info["trial"]["rms_deg"] == pytest.approx(pd.rms_deg, rel=1e-6)
    wrapped.close()
    env.close()


def test_hyperparameter_table_has_every_algorithm_and_variant() -> None:
    for algo in ALGORITHMS:
        for variant in ("torque", "residual"):
            params = hyperparameters(algo, variant)
            assert params["gamma"] == pytest.approx(0.98)
            assert all(isinstance(v, (int, float, dict, list, str)) for v in params.values())


def test_bad_names_are_refused() -> None:
    with pytest.raises(ArgumentError, match="algo"):
        hyperparameters("dqn", "torque")
    with pytest.raises(ArgumentError, match="variant"):
        make_training_env("bang-bang")
    with pytest.raises(ArgumentError, match="episodes"):
        budget_steps(Settings(episodes=0), 160)
    assert budget_steps(Settings(episodes=3), 160) == 480
    assert budget_steps(Settings(steps=100), 160) == 100
    with pytest.raises(ArgumentError, match="env must be one of"):
        make_training_env("torque", env="stairs")
    # on Walk-v0 only the walking tuning conditions may choose a checkpoint
    with pytest.raises(ArgumentError, match="eval_conditions on walk.*'mismatch'"):
        main(Settings(env="walk", steps=160, eval_seeds=(100,), eval_conditions=("mismatch",), progress=False))


def test_walk_training_from_the_command_line_evaluates_and_chooses_on_walk_v0(tmp_path: Path) -> None:
    save = tmp_path / "ppo_walk.zip"
    result = subprocess.run(
        [sys.executable, "-m", "brhl_baselines.train_rl", "--env", "walk", "--preset", "dr", "--steps", "320",
         "--eval-every", "1", "--eval-seeds", "100", "--eval-conditions", "nominal,white_noise", "--keep-best",
         "--set", "n_steps=160", "--set", "batch_size=80", "--set", "n_epochs=1", "--save", str(save),
         "--out", str(tmp_path), "--no-progress", "--threads", "1"],
        capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    assert "BRHL-Walk-v0__ppo-torque__0" in result.stdout
    record = json.loads(save.with_suffix(".json").read_text())
    assert record["settings"]["env"] == "walk" and record["total_steps"] == 320
    episodes = [c["episode"] for c in record["curve"]]  # an untrained policy's strides may end early
    assert episodes[0] == 0 and episodes == sorted(episodes) and len(episodes) >= 3
    assert set(record["curve"][-1]["conditions"]) == {"nominal", "white_noise"}
    # the shipped checkpoint acts on Walk-v0's observations, as evaluated in training
    env = gym.make("BRHL/Walk-v0")
    controller = RLController.load(save, "torque", env)
    assert env.observation_space.shape == (37,)
    # the chosen checkpoint is a point of the curve (the final evaluation does not replace it)
    chosen, = (c for c in record["curve"] if (c["episode"], c["steps"]) == (record["chosen"]["episode"],
                                                                           record["chosen"]["steps"]))
    rms = evaluate(controller, gym.make("BRHL/Walk-v0"), 1, seed=100)[0].rms_deg
    assert rms == pytest.approx(chosen["conditions"]["nominal"], rel=1e-4)
    env.close()


@pytest.mark.parametrize("variant", ["memory", "residual_memory", "increment", "learned_gain"])
def test_memory_controller_on_the_plain_env_acts_as_the_model_on_the_training_env(variant: str) -> None:
    """One code path for the previous trial: the evaluator's controller keeps the record PreviousTrial keeps.

    An untrained PPO model with the memory variant's spaces drives (a) the training env (ExperimentCycle,
    PreviousTrial) and (b) the plain env through RLController; over three iterations the applied actions
    agree to float32 rounding.
    """
    from brhl_baselines.rl import MEMORY_ITERATIONS

    train = make_training_env(variant, disturbances=())
    model = algorithm_class("ppo")("MlpPolicy", train, seed=0, device="cpu", n_steps=160, batch_size=80)
    plain = gym.make("BRHL/Track-v0")
    controller = RLController(model, variant, plain.unwrapped.params.bionic.torque_limits,
                              n_steps=plain.unwrapped.n_steps)
    assert train.observation_space.shape == (32 + 13,) and MEMORY_ITERATIONS == 30
    records = evaluate(controller, plain, 3, seed=7)
    obs, _ = train.reset(seed=7)
    applied = []
    for k in range(3):
        if k:
            obs, _ = train.reset()
        while True:
            change, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = train.step(change)
            if terminated or truncated:
                break
        applied.append(info["trial"]["action"])
    for rec, actions in zip(records, applied, strict=True):
        np.testing.assert_allclose(rec.trial["action"], actions, atol=1e-6)
    # the law learns across trials: the second trial's actions are not the first's
    assert not np.allclose(applied[0], applied[1])
    train.close()
    plain.close()


def test_increment_variant_is_pd_plus_a_feedforward_the_agent_changes_from_trial_to_trial() -> None:
    """u_k[n] = clip(a_PD + v_k[n]), v_k[n] = v_{k-1}[n] + INCREMENT_SCALE r: read back from the env's trials.

    On the noiseless env: r = 0 in the first iteration is the PD controller; a constant r in the second
    adds INCREMENT_SCALE r to PD's action at every step; r = 0 in the third keeps that feedforward, so it
    repeats the second trial exactly; a new experiment forgets it.
    """
    from brhl_baselines.rl import INCREMENT_SCALE

    env = make_training_env("increment", disturbances=())
    pd = PDController(env.unwrapped.params.bionic.torque_limits)
    r = np.array([0.5, -1.0, 0.25], np.float32)

    def trial(agent_action: np.ndarray, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pd_actions = []
        while True:
            pd_actions.append(pd.act(obs.astype(np.float64), 0))
            obs, _, terminated, truncated, info = env.step(agent_action)
            if terminated or truncated:
                return info["trial"]["action"], np.array(pd_actions)

    zero = np.zeros(3, np.float32)
    first, pd_first = trial(zero, env.reset(seed=3)[0])
    second, pd_second = trial(r, env.reset()[0])
    third, _ = trial(zero, env.reset()[0])
    again, _ = trial(zero, env.reset(seed=3)[0])
    np.testing.assert_allclose(first, np.clip(pd_first, -1, 1), atol=1e-6)
    np.testing.assert_allclose(second, np.clip(pd_second + INCREMENT_SCALE * r, -1, 1), atol=1e-6)
    assert not np.allclose(first, second)
    np.testing.assert_array_equal(third, second)
    np.testing.assert_array_equal(again, first)
    env.close()


def test_learned_gain_variant_changes_the_feedforward_by_a_gain_times_the_last_error() -> None:
    """v_k[n] = v_{k-1}[n] + r G0 e_{k-1}[n + 3] / limits, read back from the env's trials and errors.

    r = 0 keeps the PD controller; r = 1 in the second trial adds G0 e_1[n + 3] (normalized) to PD.
    """
    from brhl_baselines.rl import GAIN_SCALE_NM_PER_RAD

    env = make_training_env("learned_gain", disturbances=())
    limits = np.asarray(env.unwrapped.params.bionic.torque_limits)[:3]
    pd = PDController(env.unwrapped.params.bionic.torque_limits)

    def trial(agent_action: np.ndarray, obs: np.ndarray):
        pd_actions, errors = [], []
        while True:
            pd_actions.append(pd.act(obs.astype(np.float64), 0))
            errors.append(obs[OBS_INDEX["reference_q"]] - obs[OBS_INDEX["bionic_q"]])
            obs, _, terminated, truncated, info = env.step(agent_action)
            if terminated or truncated:
                errors.append(obs[OBS_INDEX["reference_q"]] - obs[OBS_INDEX["bionic_q"]])
                return info["trial"]["action"], np.array(pd_actions), np.array(errors, dtype=float)

    first, pd_first, e_first = trial(np.zeros(3, np.float32), env.reset(seed=3)[0])
    second, pd_second, _ = trial(np.ones(3, np.float32), env.reset()[0])
    np.testing.assert_allclose(first, np.clip(pd_first, -1, 1), atol=1e-6)
    n = len(second)
    lead = e_first[np.minimum(np.arange(n) + 3, n)]
    v = np.clip(np.asarray(GAIN_SCALE_NM_PER_RAD) / limits * lead, -1, 1)
    np.testing.assert_allclose(second, np.clip(pd_second + v, -1, 1), atol=1e-5)
    assert np.abs(v).max() > 1e-3  # the check has something to see
    env.close()


def test_memory_training_env_starts_a_new_plant_every_experiment() -> None:
    from brhl_gym.wrappers import ExperimentCycle

    env = ExperimentCycle(gym.make("BRHL/Track-v0"), iterations=2)
    seen = []
    for _ in range(5):
        _, info = env.reset()
        seen.append(info["iteration"])
    assert seen == [1, 2, 1, 2, 1]
    _, info = env.reset(seed=3)
    assert info["iteration"] == 1
    with pytest.raises(ArgumentError, match="iterations"):
        ExperimentCycle(gym.make("BRHL/Track-v0"), iterations=0)


@pytest.mark.slow
def test_memory_training_checkpoints_and_resumes(tmp_path: Path) -> None:
    save = tmp_path / "ppo_memory.zip"
    common = dict(algo="ppo", variant="memory", eval_every=1, eval_seeds=(100,), eval_iterations=2, out=tmp_path,
                  save=save, progress=False, extra=TINY["ppo"])
    first = main(Settings(steps=160, command="first run", **common))
    assert first["complete"] and first["total_steps"] == 160
    point = first["curve"][-1]
    assert point["iterations"] == 2 and np.isfinite(point["rms_deg_first"])
    resumed = main(Settings(steps=320, resume=save, command="the resume", **common))
    assert resumed["total_steps"] == 320 and resumed["run"] == first["run"]
    assert resumed["command"] == "first run && the resume"  # the record names every command that trained it
    assert [c["episode"] for c in resumed["curve"]] == [0, 1, 2]


def test_the_hyperparameter_grid_varies_only_what_it_says() -> None:
    """tune_rl's grid: the YAML table with learning rate and width put in; the rest of the table kept."""
    LEARNING_RATES = load("rl/tune_rl").LEARNING_RATES
    WIDTHS = load("rl/tune_rl").WIDTHS
    grid = load("rl/tune_rl").grid

    configs = grid("ppo", "increment")
    assert len(configs) == len(LEARNING_RATES) * len(WIDTHS)
    assert {(c["learning_rate"], tuple(c["policy_kwargs"]["net_arch"])) for c in configs} == {
        (lr, (w, w)) for lr in LEARNING_RATES for w in WIDTHS}
    log_std = hyperparameters("ppo", "increment")["policy_kwargs"]["log_std_init"]
    assert all(c["policy_kwargs"]["log_std_init"] == log_std for c in configs)


def test_the_flattening_measure_compares_the_last_fifth_with_the_fifth_before() -> None:
    last_fifth_change = load("rl/rl_report").last_fifth_change

    curve = [{"steps": s, "rms_deg": v} for s, v in ((0, 9.0), (65, 2.0), (75, 2.0), (85, 1.0), (100, 1.0))]
    assert last_fifth_change(curve, 100) == pytest.approx(-0.5)  # still falling: not flat
    assert last_fifth_change(curve[:2], 100) is None  # nothing in the last fifth


def test_the_dr_search_preset_is_the_searchs_best_configuration_over_dr() -> None:
    """``presets.dr_search`` = the ``dr`` preset with the best trial of ``results/search_rl.json`` put in."""
    import json

    search = load("rl/search_rl")
    result = json.loads((Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "search_rl.json").read_text())
    best = min(result["trials"], key=lambda t: t["score_rms_deg"])
    assert best == result["best"] and best["params"] != search.preset_point()
    expected = hyperparameters("ppo", "torque", preset="dr") | search.overrides(best["params"])
    assert hyperparameters("ppo", "torque", preset="dr_search") == expected
