"""Training as the field trains: normalization, schedules, trial ends and blow-ups, presets, flatness, checkpoints."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from brhl_baselines.contract import evaluate  # noqa: E402
from brhl_baselines.feedback import PDController  # noqa: E402
from brhl_baselines.numpy_policy import NumpyPolicy  # noqa: E402
from brhl_baselines.rl import (  # noqa: E402
    ALGORITHMS,
    TUNING_CONDITIONS,
    EarlyEndPenalty,
    NormalizedPolicy,
    RLController,
    algorithm_class,
    hyperparameters,
    make_training_env,
    normalizer_path,
)
from brhl_baselines.rl_options import (  # noqa: E402
    LinearSchedule,
    Normalization,
    flatness,
    last_fifth_change,
    make_model,
    schedule,
    split_options,
)
from brhl_baselines.train_rl import Settings, last_path, main, parse  # noqa: E402
from brhl_gym.errors import ArgumentError  # noqa: E402

pytestmark = pytest.mark.integration

TINY = {"ppo": {"n_steps": 160, "batch_size": 80, "n_epochs": 1}, "sac": {"learning_starts": 80},
        "td3": {"learning_starts": 80}}


class ForcedBlowUp(gym.Wrapper):
    """Ends trial ``episode`` (0-based; every trial if None) as terminated after ``at`` steps: a blow-up on demand."""

    def __init__(self, env: gym.Env, at: int, episode: int | None = None) -> None:
        super().__init__(env)
        self.at, self.episode, self._episode, self._n = at, episode, -1, 0

    def reset(self, **kwargs):
        self._episode, self._n = self._episode + 1, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._n += 1
        if self._n == self.at and self.episode in (None, self._episode):
            terminated, truncated = True, False
        return obs, reward, terminated, truncated, info


class Recorder(gym.Wrapper):
    """Keeps every reward and every observation an episode ended on, as SB3 receives them."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.rewards: list[float] = []
        self.last_obs: list[np.ndarray] = []

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.rewards.append(float(reward))
        if terminated or truncated:
            self.last_obs.append(obs)
        return obs, reward, terminated, truncated, info


# -- schedules and initialization ----------------------------------------------------------------------------------
def test_a_lin_string_is_a_linear_schedule_to_zero() -> None:
    lin = schedule("lin_3e-4")
    assert lin == LinearSchedule(3e-4)
    assert lin(1.0) == pytest.approx(3e-4) and lin(0.5) == pytest.approx(1.5e-4) and lin(0.0) == 0.0
    assert schedule(0.001) == 0.001
    for bad in ("lin_", "cos_3e-4", "3e-4x", "lin_nan"):
        with pytest.raises(ArgumentError, match="schedule"):
            schedule(bad)
    kwargs, options = split_options({"learning_rate": "lin_1e-3", "clip_range": "lin_0.2", "normalize": True,
                                     "gamma": 0.98})
    assert kwargs == {"learning_rate": LinearSchedule(1e-3), "clip_range": LinearSchedule(0.2), "gamma": 0.98}
    assert options == {"normalize": True}


def test_the_optimizer_learning_rate_falls_across_training() -> None:
    """lin_1e-3 over 480 steps in rollouts of 160: the optimizer's rate is 1e-3, 2/3 e-3, 1/3 e-3, then 0."""
    from stable_baselines3.common.callbacks import BaseCallback

    rates: list[float] = []

    class Rates(BaseCallback):
        def _on_rollout_start(self) -> None:
            rates.append(self.model.policy.optimizer.param_groups[0]["lr"])

        def _on_step(self) -> bool:
            return True

    env = make_training_env("torque")
    model = make_model("ppo", {"learning_rate": "lin_1e-3", **TINY["ppo"], "policy_kwargs": {"net_arch": [8]}}, env, 0)
    model.learn(480, callback=Rates())
    rates.append(model.policy.optimizer.param_groups[0]["lr"])
    np.testing.assert_allclose(rates, [1e-3, 2e-3 / 3, 1e-3 / 3, 0.0], atol=1e-12)
    env.close()


def test_the_initial_log_std_is_the_table_setting() -> None:
    env = make_training_env("torque")
    model = make_model("ppo", {"policy_kwargs": {"net_arch": [8], "log_std_init": -1.5}}, env, 0)
    np.testing.assert_array_equal(model.policy.log_std.detach().numpy(), np.full(3, -1.5, np.float32))
    assert hyperparameters("ppo", "increment")["policy_kwargs"]["log_std_init"] == -1.0
    env.close()


# -- observation normalization -------------------------------------------------------------------------------------
def test_normalize_reads_true_or_a_mapping() -> None:
    assert Normalization.from_value(True) == Normalization()
    assert Normalization.from_value(None) is None and Normalization.from_value(False) is None
    assert Normalization.from_value({"norm_reward": True}).norm_reward
    with pytest.raises(ArgumentError, match="normalize"):
        Normalization.from_value({"norm_obs": True, "gamma": 0.9})


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGORITHMS)
def test_a_normalized_model_acts_in_numpy_as_sb3_on_normalized_observations(tmp_path: Path, algo: str) -> None:
    """The statistics are saved beside the model and in its export; NumpyPolicy normalizes as VecNormalize does."""
    save = tmp_path / f"{algo}_torque.zip"
    record = main(Settings(algo=algo, variant="torque", steps=160, eval_every=1, eval_seeds=(0,), out=tmp_path,
                           save=save, progress=False, extra=TINY[algo] | {"normalize": {"norm_reward": True}}))
    assert normalizer_path(save).is_file()
    assert record["hyperparameters"]["normalize"] == {"norm_reward": True}
    model = algorithm_class(algo).load(save, device="cpu")
    normalizer = NormalizedPolicy.load(model, normalizer_path(save)).normalizer
    assert normalizer.obs_rms.count > 100 and not np.allclose(normalizer.obs_rms.var, 1.0)
    policy = NumpyPolicy(save.with_suffix(".npz"))
    mean, var, epsilon, clip_obs = policy.normalization
    np.testing.assert_array_equal(mean, normalizer.obs_rms.mean)
    np.testing.assert_array_equal(var, normalizer.obs_rms.var)
    assert (epsilon, clip_obs) == (normalizer.epsilon, normalizer.clip_obs)

    env = gym.make("BRHL/Track-v0")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    batch = (obs + rng.normal(0.0, 0.3, (16, obs.size))).astype(np.float32)
    np.testing.assert_array_equal(policy.normalize(batch), normalizer.normalize_obs(batch))
    expected = np.array([model.predict(normalizer.normalize_obs(o), deterministic=True)[0] for o in batch])
    np.testing.assert_allclose(policy.predict(batch)[0], expected, atol=1e-5)
    raw = np.array([model.predict(o, deterministic=True)[0] for o in batch])
    assert np.abs(raw - expected).max() > 1e-3  # the statistics matter: the check has something to see
    # the benchmark's controller (the export) scores what the training evaluated last
    rec = evaluate(RLController.load(save, "torque", env), env, 1, seed=0)[0]
    assert rec.rms_deg == pytest.approx(record["curve"][-1]["rms_deg"], rel=1e-4)
    # without the export, the zip and the statistics beside it give the same actions
    save.with_suffix(".npz").unlink()
    loaded = RLController.load(save, "torque", env)
    np.testing.assert_allclose(np.array([loaded.predict(o)[0] for o in batch]), expected, atol=1e-6)
    env.close()


@pytest.mark.slow
def test_a_normalized_run_resumes_with_its_statistics(tmp_path: Path) -> None:
    save = tmp_path / "ppo_torque.zip"
    common = dict(algo="ppo", eval_every=1, eval_seeds=(0,), out=tmp_path, save=save, progress=False,
                  extra=TINY["ppo"] | {"normalize": True})
    main(Settings(steps=160, **common))
    first = np.load(save.with_suffix(".npz"))["obs_mean"]
    resumed = main(Settings(steps=320, resume=save, **common))
    assert resumed["total_steps"] == 320 and NumpyPolicy(save.with_suffix(".npz")).normalization is not None
    assert not np.array_equal(np.load(save.with_suffix(".npz"))["obs_mean"], first)  # the statistics went on


# -- trial ends and blow-ups ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["torque", "memory"])
def test_sb3_bootstraps_the_trial_end_and_not_a_blow_up_on_policy(variant: str) -> None:
    """PPO's rollout: the trial's last reward gets + gamma V(terminal observation); a termination gets nothing.

    Trial 1 runs its 160 steps (the env's own truncation, which TimeLimit agrees with, passed through the
    memory variant's wrappers); trial 2 is ended as terminated after 50 steps.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    recorder = Recorder(ForcedBlowUp(make_training_env(variant), at=50, episode=1))
    seen = {}

    class Look(BaseCallback):
        def _on_step(self) -> bool:
            info = self.locals["infos"][0]
            if self.locals["dones"][0]:
                seen[self.num_timesteps] = (info.get("TimeLimit.truncated"), "terminal_observation" in info)
            return True

        def _on_rollout_end(self) -> None:
            buffer = self.model.rollout_buffer
            seen["rewards"] = buffer.rewards[:, 0].copy()
            obs = self.model.policy.obs_to_tensor(recorder.last_obs[0])[0]
            seen["value"] = float(self.model.policy.predict_values(obs)[0].detach())

    model = algorithm_class("ppo")("MlpPolicy", recorder, n_steps=210, batch_size=70, n_epochs=1, gamma=0.98,
                                   seed=0, device="cpu", policy_kwargs={"net_arch": [8]})
    model.learn(210, callback=Look())
    assert seen[160] == (True, True) and seen[210] == (False, True)
    rewards, raw = seen["rewards"], np.array(recorder.rewards[:210], np.float32)
    assert rewards[159] == pytest.approx(raw[159] + 0.98 * seen["value"], rel=1e-5)
    assert abs(seen["value"]) > 1e-4
    np.testing.assert_array_equal(np.delete(rewards, 159), np.delete(raw, 159))  # the blow-up's step 210 too
    recorder.close()


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_sb3_bootstraps_the_trial_end_and_not_a_blow_up_off_policy(algo: str) -> None:
    """The replay buffer: the trial's end is a time-out (no 'done' in the target), a blow-up is a done."""
    env = ForcedBlowUp(make_training_env("torque"), at=50, episode=1)
    model = algorithm_class(algo)("MlpPolicy", env, learning_starts=1000, seed=0, device="cpu",
                                  policy_kwargs={"net_arch": [8]})
    model.learn(210)
    buffer = model.replay_buffer
    done_in_target = (buffer.dones * (1 - buffer.timeouts))[:210, 0]  # what ReplayBuffer.sample gives
    assert buffer.dones[159, 0] == 1 and buffer.timeouts[159, 0] == 1
    assert np.flatnonzero(done_in_target).tolist() == [209]
    env.close()


def pd_return(env: gym.Env, seed: int | None) -> tuple[float, dict]:
    """The return of one PD trial on ``env``, and the last step's info."""
    pd = PDController(env.unwrapped.params.bionic.torque_limits)
    obs, _ = env.reset(seed=seed)
    total, n = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(pd.act(obs.astype(np.float64), n).astype(np.float32))
        total, n = total + reward, n + 1
        if terminated or truncated:
            return total, info | {"steps": n, "terminated": terminated}


@pytest.mark.slow
def test_a_blow_up_pays_the_worst_reward_for_each_step_left() -> None:
    """With the penalty, a PD trial forced to blow up at step k returns less than the trial it cut short.

    The penalty read back is r_worst (160 - k): a given bound, or the lowest reward the wrapper has seen.
    Without the penalty, the same cut trial returns more than the completed one (what the option is for).
    """
    plain = gym.make("BRHL/Track-v0")
    completed, _ = pd_return(plain, 0)
    for k in (1, 40, 159):
        cut, info = pd_return(ForcedBlowUp(gym.make("BRHL/Track-v0"), at=k), 0)
        assert info["terminated"] and info["steps"] == k and cut > completed  # early termination pays
        bounded = EarlyEndPenalty(ForcedBlowUp(gym.make("BRHL/Track-v0"), at=k), worst_reward=-2.0)
        ret, info = pd_return(bounded, 0)
        assert info["reward_early_end"] == pytest.approx(-2.0 * (160 - k))
        assert ret == pytest.approx(cut - 2.0 * (160 - k)) and ret < completed
    observed = EarlyEndPenalty(ForcedBlowUp(gym.make("BRHL/Track-v0"), at=100, episode=1))
    first, info = pd_return(observed, 0)  # completed: no penalty, but its rewards are seen
    assert not info["terminated"] and "reward_early_end" not in info and first == pytest.approx(completed)
    lowest = observed.lowest_seen
    assert lowest < 0
    ret, info = pd_return(observed, 0)
    assert observed.lowest_seen == lowest  # the cut trial is the first one's first 100 steps
    assert info["reward_early_end"] == pytest.approx(lowest * 60)
    assert ret < completed
    plain.close()


def test_the_training_env_adds_the_penalty_only_when_asked() -> None:
    assert not isinstance(make_training_env("residual"), EarlyEndPenalty)
    assert make_training_env("residual", early_end_penalty="observed").worst_reward is None
    assert make_training_env("memory", early_end_penalty=-3).worst_reward == -3
    with pytest.raises(ArgumentError, match="early_end_penalty"):
        make_training_env("torque", early_end_penalty="worst")
    with pytest.raises(ArgumentError, match="worst_reward"):
        EarlyEndPenalty(gym.make("BRHL/Track-v0"), worst_reward=math.nan)


def test_domain_randomization_trains_under_a_tuning_condition_with_a_new_plant_every_experiment() -> None:
    from brhl_gym.wrappers import ExperimentCycle

    env = make_training_env("torque", domain_randomization="combined")
    assert isinstance(env, ExperimentCycle) and env.unwrapped.disturbances == TUNING_CONDITIONS["combined"]
    env.reset(seed=10_000)
    plants = [env.unwrapped._plant]
    for _ in range(2 * 30 - 1):  # two experiments of 30 trials: the mismatched plant is drawn per experiment
        env.reset()
        plants.append(env.unwrapped._plant)
    assert len(set(plants[:30])) == 1 and len(set(plants[30:])) == 1 and plants[0] != plants[30]
    assert make_training_env("torque").unwrapped.disturbances == ()
    with pytest.raises(ArgumentError, match="domain_randomization"):
        make_training_env("torque", domain_randomization="walk_nominal")
    dr = hyperparameters("ppo", "torque", preset="dr")
    assert (dr["domain_randomization"], dr["normalize"], dr["early_end_penalty"]) == ("combined", True, "observed")
    assert dr["policy_kwargs"]["log_std_init"] < 0 and dr["learning_rate"].startswith("lin_")
    assert "domain_randomization" not in split_options(dr)[0]  # a training option, not an SB3 argument


# -- presets and flatness ------------------------------------------------------------------------------------------
def test_the_zoo_preset_is_rl_zoo3s_pybullet_settings() -> None:
    sac, td3 = hyperparameters("sac", "torque", preset="zoo"), hyperparameters("td3", "memory", preset="zoo")
    assert sac["policy_kwargs"]["net_arch"] == [400, 300] == td3["policy_kwargs"]["net_arch"]
    assert (sac["buffer_size"], sac["learning_starts"], sac["train_freq"], sac["gradient_steps"]) == (
        300_000, 10_000, 8, 8)
    assert (sac["gamma"], sac["tau"], sac["use_sde"], sac["learning_rate"]) == (0.98, 0.02, True, "lin_7.3e-4")
    assert (td3["buffer_size"], td3["learning_starts"], td3["learning_rate"], td3["action_noise_std"]) == (
        200_000, 10_000, 7e-4, 0.1)
    assert hyperparameters("sac", "torque")["policy_kwargs"]["net_arch"] == [64, 64]  # the shipped entry stays
    with pytest.raises(ArgumentError, match="preset"):
        hyperparameters("sac", "torque", preset="best")
    with pytest.raises(ArgumentError, match="algo"):
        hyperparameters("ppo", "torque", preset="zoo")
    env = make_training_env("torque")
    for algo in ("sac", "td3"):
        model = make_model(algo, hyperparameters(algo, "torque", preset="zoo"), env, 0)
        sizes = [m.out_features for m in model.actor.modules() if type(m).__name__ == "Linear"]
        assert sizes[:2] == [400, 300]
    env.close()


def test_flatness_is_under_5_percent_of_improvement_over_the_last_fifth() -> None:
    def curve(values):
        return [{"steps": 100 * i, "rms_deg": v} for i, v in enumerate(values)]

    # steps 0..1000: the last fifth is 900, 1000; the fifth before 700, 800
    falling = curve([9, 8, 7, 6, 5, 4, 3, 2.0, 2.0, 1.0, 1.0])
    assert last_fifth_change(falling) == pytest.approx(-0.5)
    assert flatness(falling) == {"last_fifth_change": pytest.approx(-0.5), "flat": False, "tolerance": 0.05}
    assert flatness(curve([9, 5, 3, 2, 1.5, 1.2, 1.1, 1.0, 1.0, 0.97, 0.97]))["flat"]  # -3 %
    assert flatness(curve([9, 5, 3, 2, 1.5, 1.2, 1.1, 1.0, 1.0, 1.3, 1.4]))["flat"]  # rising: nothing to gain
    assert flatness(curve([9, 1]))["flat"] is None  # no point in the fifth before


def test_the_command_line_turns_the_options_on() -> None:
    settings = parse(["--algo", "sac", "--preset", "zoo", "--set", "normalize={norm_reward: true}", "--set",
                      "learning_rate=lin_3e-4", "--keep-best", "--eval-seeds", "1000,1001", "--eval-conditions",
                      "nominal,mismatch", "--threads", "1"])
    assert settings.extra == {"normalize": {"norm_reward": True}, "learning_rate": "lin_3e-4"}
    assert (settings.preset, settings.keep_best, settings.threads) == ("zoo", True, 1)
    assert settings.eval_seeds == (1000, 1001) and settings.eval_conditions == ("nominal", "mismatch")
    defaults = parse([])
    assert (defaults.extra, defaults.preset, defaults.keep_best, defaults.eval_conditions, defaults.threads) == (
        {}, None, False, (), None)
    with pytest.raises(SystemExit):
        parse(["--set", "normalize"])


# -- the checkpoint chosen on tuning seeds -------------------------------------------------------------------------
def test_keep_best_refuses_the_leaderboards_seeds_and_unknown_conditions(tmp_path: Path) -> None:
    with pytest.raises(ArgumentError, match="leaderboard"):
        main(Settings(keep_best=True, eval_seeds=(1000, 3), out=tmp_path, progress=False))
    with pytest.raises(ArgumentError, match="eval_conditions"):
        main(Settings(eval_conditions=("nominal", "somewhere_else"), out=tmp_path, progress=False))


@pytest.mark.slow
def test_keep_best_ships_the_best_evaluated_checkpoint(tmp_path: Path, monkeypatch) -> None:
    """Scores forced to 5, 1, 3, 4: the episode-1 checkpoint is shipped, the last iterate kept in last/ to resume."""
    import brhl_baselines.train_rl as train_rl

    scores = iter([5.0, 1.0, 3.0, 4.0, 4.5, 6.0, 7.0])

    def point(model, settings, eval_envs, episodes, steps):
        return {"episode": episodes, "steps": steps, "rms_deg": next(scores), "rms_deg_seeds": []}

    monkeypatch.setattr(train_rl, "evaluation_point", point)
    save = tmp_path / "ppo_torque.zip"
    common = dict(algo="ppo", eval_every=1, eval_seeds=(1000,), keep_best=True, out=tmp_path, save=save,
                  progress=False, extra=TINY["ppo"])
    record = main(Settings(steps=480, **common))
    # the final point (4.5, the last update's policy) comes beside the episode-3 point it was taken with,
    # which keep_best could have shipped
    assert [c["rms_deg"] for c in record["curve"]] == [5.0, 1.0, 3.0, 4.0, 4.5]
    assert [c["episode"] for c in record["curve"]] == [0, 1, 2, 3, 3]
    assert record["chosen"] == {"episode": 1, "steps": 160, "rms_deg": 1.0}
    assert json.loads(save.with_suffix(".json").read_text())["chosen"] == record["chosen"]
    shipped, last = (algorithm_class("ppo").load(p, device="cpu") for p in (save, last_path(save)))
    assert (shipped.num_timesteps, last.num_timesteps) == (160, 480)
    assert NumpyPolicy(save.with_suffix(".npz")).predict(np.zeros(32))[0] == pytest.approx(
        shipped.predict(np.zeros(32, np.float32), deterministic=True)[0], abs=1e-5)
    resumed = main(Settings(steps=640, resume=save, **common))  # from the last iterate, not the chosen one
    assert [c["episode"] for c in resumed["curve"]] == [0, 1, 2, 3, 3, 4, 4] and resumed["total_steps"] == 640
    assert resumed["chosen"]["episode"] == 1


@pytest.mark.slow
def test_keep_best_scores_what_it_ships_on_tuning_conditions(tmp_path: Path) -> None:
    """With every option on (as the field recipe trains), the shipped export scores what was chosen."""
    save = tmp_path / "ppo_torque.zip"
    options = {"normalize": True, "learning_rate": "lin_3e-4", "early_end_penalty": "observed"}
    record = main(Settings(algo="ppo", steps=320, eval_every=1, eval_seeds=(1000,), keep_best=True,
                           eval_conditions=("nominal", "white_noise"), out=tmp_path, save=save, progress=False,
                           extra=TINY["ppo"] | options))
    assert NumpyPolicy(save.with_suffix(".npz")).normalization is not None
    assert normalizer_path(last_path(save)).is_file()
    assert set(record["curve"][-1]["conditions"]) == {"nominal", "white_noise"}
    chosen = record["chosen"]
    assert chosen["rms_deg"] <= min(c["rms_deg"] for c in record["curve"])
    scores = []
    for name in ("nominal", "white_noise"):
        env = gym.make("BRHL/Track-v0", disturbances=TUNING_CONDITIONS[name])
        scores.append(evaluate(RLController.load(save, "torque", env), env, 1, seed=1000)[0].rms_deg)
        env.close()
    assert np.mean(scores) == pytest.approx(chosen["rms_deg"], rel=1e-4)


def test_the_field_recipe_builds_its_models_and_chooses_on_tuning_seeds_only() -> None:
    """ship_models --recipe field: valid settings, tuning seeds and conditions, and models the table can build."""
    from brhl_baselines.rl import LEADERBOARD_SEEDS
    from brhl_baselines.rl_options import LinearSchedule
    from brhl_baselines.ship_models import FIELD
    from brhl_baselines.train_rl import check_evaluation

    assert set(FIELD) == {(a, v) for a in ALGORITHMS for v in ("torque", "residual")}
    for (algo, variant), fields in FIELD.items():
        settings = Settings(algo=algo, variant=variant, **fields)
        check_evaluation(settings)
        assert settings.keep_best and not set(settings.eval_seeds) & set(LEADERBOARD_SEEDS)
        assert set(settings.eval_conditions) <= set(TUNING_CONDITIONS)
        params = hyperparameters(algo, variant, preset=settings.preset) | settings.extra
        assert params["early_end_penalty"] == "observed"
        env = make_training_env(variant, early_end_penalty=params["early_end_penalty"])
        model = make_model(algo, params, env, 0)
        if algo == "ppo":  # the table's dr preset, as the shipped ppo_dr trained
            assert params["domain_randomization"] == "combined" and settings.preset == "dr"
            assert model.get_vec_normalize_env() is not None and model.learning_rate == LinearSchedule(3e-4)
            np.testing.assert_array_equal(model.policy.log_std.detach().numpy(), -np.ones(3, np.float32))
        env.close()
