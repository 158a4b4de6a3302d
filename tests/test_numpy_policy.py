"""The shipped RL policies in numpy: equal to SB3's predict, and the leaderboard's RL entries without torch."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import brhl_gym  # noqa: F401
from brhl_baselines.numpy_policy import NumpyPolicy
from brhl_baselines.rl import MODELS
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.integration

SHIPPED = sorted(MODELS.glob("*.zip"))
GOLDEN = Path(__file__).parent / "data" / "shipped_policy_actions.npz"
"""Each shipped export's actions on 64 fixed observations, written by numpy_policy before exports could carry
observation statistics (commit b7ebfdf's code); those of exports trained with normalized observations (their
record's ``normalize``) were added by the code that shipped them."""


def trial_observations(n_steps: int = 160) -> np.ndarray:
    """Observations of a real trial (PD control with torque noise), where the policies are used."""
    from brhl_baselines.feedback import PDController
    from brhl_gym.noise import TorqueNoise

    env = gym.make("BRHL/Track-v0", disturbances=(TorqueNoise(5.0),))
    pd = PDController.for_env(env)
    obs, _ = env.reset(seed=3)
    out = []
    for n in range(n_steps):
        out.append(obs)
        obs, *_ = env.step(pd.act(obs.astype(np.float64), n).astype(np.float32))
    env.close()
    return np.array(out, dtype=np.float32)


def test_every_shipped_model_has_its_numpy_export() -> None:
    assert SHIPPED, "no shipped models"
    for zip_path in SHIPPED:
        assert zip_path.with_suffix(".npz").is_file(), zip_path


@pytest.mark.parametrize("zip_path", SHIPPED, ids=lambda p: p.stem)
def test_the_numpy_policy_acts_as_sb3_predict(zip_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from brhl_baselines.rl import NormalizedPolicy, algorithm_class, normalizer_path

    model = algorithm_class(zip_path.stem.split("_")[0]).load(zip_path, device="cpu")
    space = model.observation_space
    if normalizer_path(zip_path).is_file():  # trained on VecNormalize: SB3 acts on the normalized observation
        model = NormalizedPolicy.load(model, normalizer_path(zip_path))
    policy = NumpyPolicy(zip_path.with_suffix(".npz"))
    obs = trial_observations()
    rng = np.random.default_rng(0)
    obs = np.concatenate([obs, obs + rng.normal(0.0, 0.3, obs.shape).astype(np.float32)])
    extra = space.shape[0] - obs.shape[1]
    if extra:  # a memory agent: the previous trial's part, drawn within its bounds
        low, high = np.maximum(space.low[-extra:], -1.0), np.minimum(space.high[-extra:], 1.0)
        obs = np.concatenate([obs, rng.uniform(low, high, (len(obs), extra)).astype(np.float32)], axis=1)
    expected = np.array([model.predict(o, deterministic=True)[0] for o in obs])
    np.testing.assert_allclose(policy.predict(obs)[0], expected, atol=1e-5)
    one, state = policy.predict(obs[0])
    assert one.shape == (3,) and one.dtype == np.float32 and state is None


def test_every_shipped_export_acts_bit_for_bit_as_before_normalization_existed() -> None:
    golden = np.load(GOLDEN)
    exports = sorted(MODELS.rglob("*.npz"))
    assert {str(p.relative_to(MODELS).with_suffix("")) + "/action" for p in exports} == set(golden.files)
    for path in exports:
        policy = NumpyPolicy(path)
        record = json.loads(path.with_suffix(".json").read_text())  # train_law's top level, train_rl's table
        normalized = record.get("normalize", record.get("hyperparameters", {}).get("normalize"))
        assert (policy.normalization is not None) == bool(normalized), path  # statistics exactly where trained so
        obs = np.random.default_rng(2026).normal(0.0, 0.5, (64, policy.obs_dim)).astype(np.float32)
        expected = golden[str(path.relative_to(MODELS).with_suffix("")) + "/action"]
        np.testing.assert_array_equal(policy.predict(obs)[0], expected, err_msg=str(path))
        if not normalized:
            np.testing.assert_array_equal(policy.normalize(obs), obs)


def test_sac_with_gsde_clips_its_mean_in_numpy_as_in_torch(tmp_path: Path) -> None:
    """rl-zoo3's SAC (use_sde) ends its actor's mean with Hardtanh(-2, 2): exported, and applied."""
    pytest.importorskip("stable_baselines3")
    from brhl_baselines.numpy_policy import export
    from brhl_baselines.rl import hyperparameters, make_training_env
    from brhl_baselines.rl_options import make_model

    env = make_training_env("torque")
    params = hyperparameters("sac", "torque", preset="zoo") | {"policy_kwargs": {"net_arch": [16, 16],
                                                                                  "log_std_init": -3}}
    model = make_model("sac", params, env, 0)
    assert type(model.actor.mu).__name__ == "Sequential"  # Linear, Hardtanh
    policy = NumpyPolicy(export(model, tmp_path / "sac_torque.npz"))
    assert [k for k, *_ in policy.layers][-2:] == ["linear", "Hardtanh"]
    obs = trial_observations(40)
    obs = np.concatenate([obs, 30.0 * obs])  # large inputs: the mean reaches the clip
    latent = model.actor.latent_pi(model.policy.obs_to_tensor(obs)[0])
    mean = model.actor.mu[0](latent).detach().numpy()
    assert np.abs(mean).max() > 2.0  # the clip is in play
    expected = np.array([model.predict(o, deterministic=True)[0] for o in obs])
    np.testing.assert_allclose(policy.predict(obs)[0], expected, atol=1e-5)
    env.close()


def test_bad_inputs_are_refused(tmp_path: Path) -> None:
    policy = NumpyPolicy(MODELS / "ppo_torque.npz")
    with pytest.raises(ArgumentError, match="observation must have 32"):
        policy.predict(np.zeros(5))
    with pytest.raises(ArgumentError, match="deterministic must be True: this td3 export"):
        NumpyPolicy(MODELS / "td3_torque.npz").predict(np.zeros(32), deterministic=False)
    bad = tmp_path / "bad.npz"
    np.savez(bad, kinds=np.array(["linear", "Sigmoid"]), w0=np.zeros((1, 1)), b0=np.zeros(1), low=-np.ones(1),
             high=np.ones(1), squash=np.array("clip"), algo=np.array("ppo"), obs_dim=np.array(1))
    with pytest.raises(ArgumentError, match="not a policy exported"):
        NumpyPolicy(bad)
    with np.load(MODELS / "ppo_torque.npz") as data:
        partial = dict(data) | {"obs_mean": np.zeros(32)}  # statistics without their variance
    np.savez(bad, **partial)
    with pytest.raises(ArgumentError, match="obs_var"):
        NumpyPolicy(bad)


def test_the_leaderboard_runs_its_rl_entries_without_torch() -> None:
    """In a subprocess where torch and stable-baselines3 cannot be imported, the RL entries still score."""
    code = """
import importlib.abc
import sys


class Blocked(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("torch", "stable_baselines3"):
            raise ImportError(f"{name} is blocked in this test")


sys.meta_path.insert(0, Blocked())
from brhl_benchmarks.cli import run
entries = ("ppo", "sac_residual", "ppo_ilc_law", "ppo_sampled")
report = run(["--entries", ",".join(entries), "--scenarios", "nominal", "--seeds", "0", "--iterations", "2",
              "--out", sys.argv[1], "--no-progress"])
assert "torch" not in sys.modules and "stable_baselines3" not in sys.modules
rows = {(a["entry"], a["scenario"]): a for a in report["data"]["aggregates"]}
assert set(rows) == {(e, "nominal") for e in entries}, rows.keys()
assert all(a["failed_seeds"] == [] and a["terminated_trials"] == 0 for a in rows.values())
print("ok")
"""
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        proc = subprocess.run([sys.executable, "-c", code, out], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().endswith("ok")
