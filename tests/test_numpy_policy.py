"""The shipped RL policies in numpy: equal to SB3's predict, and the leaderboard's RL entries without torch."""

from __future__ import annotations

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
    from brhl_baselines.rl import algorithm_class

    model = algorithm_class(zip_path.stem.split("_")[0]).load(zip_path, device="cpu")
    policy = NumpyPolicy(zip_path.with_suffix(".npz"))
    obs = trial_observations()
    rng = np.random.default_rng(0)
    obs = np.concatenate([obs, obs + rng.normal(0.0, 0.3, obs.shape).astype(np.float32)])
    extra = model.observation_space.shape[0] - obs.shape[1]
    if extra:  # a memory agent: the previous trial's part, drawn within its bounds
        space = model.observation_space
        low, high = np.maximum(space.low[-extra:], -1.0), np.minimum(space.high[-extra:], 1.0)
        obs = np.concatenate([obs, rng.uniform(low, high, (len(obs), extra)).astype(np.float32)], axis=1)
    expected = np.array([model.predict(o, deterministic=True)[0] for o in obs])
    np.testing.assert_allclose(policy.predict(obs)[0], expected, atol=1e-5)
    one, state = policy.predict(obs[0])
    assert one.shape == (3,) and one.dtype == np.float32 and state is None


def test_bad_inputs_are_refused(tmp_path: Path) -> None:
    policy = NumpyPolicy(MODELS / "ppo_torque.npz")
    with pytest.raises(ArgumentError, match="observation must have 32"):
        policy.predict(np.zeros(5))
    with pytest.raises(ArgumentError, match="deterministic"):
        policy.predict(np.zeros(32), deterministic=False)
    bad = tmp_path / "bad.npz"
    np.savez(bad, kinds=np.array(["linear", "Sigmoid"]), w0=np.zeros((1, 1)), b0=np.zeros(1), low=-np.ones(1),
             high=np.ones(1), squash=np.array("clip"), algo=np.array("ppo"), obs_dim=np.array(1))
    with pytest.raises(ArgumentError, match="not a policy exported"):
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
report = run(["--entries", "ppo,sac_residual", "--scenarios", "nominal", "--seeds", "0", "--iterations", "2",
              "--out", sys.argv[1], "--no-progress"])
assert "torch" not in sys.modules and "stable_baselines3" not in sys.modules
rows = {(a["entry"], a["scenario"]): a for a in report["data"]["aggregates"]}
assert set(rows) == {("ppo", "nominal"), ("sac_residual", "nominal")}, rows.keys()
assert all(a["failed_seeds"] == [] and a["terminated_trials"] == 0 for a in rows.values())
print("ok")
"""
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        proc = subprocess.run([sys.executable, "-c", code, out], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip().endswith("ok")
