"""rl-zoo3 trains on BRHL/Track-v0 from the shipped YAML files, which match the hyperparameter table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("yaml")

from brhl_baselines.zoo import ZOO_DIR, file_name, files, render, zoo_hyperparameters  # noqa: E402

pytestmark = pytest.mark.e2e


def test_the_shipped_files_are_written_from_the_table() -> None:
    assert len(files()) == 10
    for algo, variant, preset in files():
        path = ZOO_DIR / file_name(algo, variant, preset)
        assert path.read_text() == render(algo, variant, preset), f"{path} is stale: run `python -m brhl_baselines.zoo`"
    assert sorted(p.name for p in ZOO_DIR.glob("*.yml")) == sorted(file_name(*f) for f in files())


def test_the_training_options_translate_to_rl_zoo3(monkeypatch) -> None:
    import brhl_baselines.zoo as zoo

    table = zoo.hyperparameters("sac", "residual", preset="zoo")
    monkeypatch.setattr(zoo, "hyperparameters", lambda *a, **k: table | {"normalize": {"norm_reward": True},
                                                                          "early_end_penalty": "observed"})
    out = zoo_hyperparameters("sac", "residual", "zoo")["BRHL/Track-v0"]
    assert out["normalize"] == {"norm_reward": True} and out["learning_rate"] == "lin_7.3e-4"
    assert out["env_wrapper"] == ["brhl_baselines.rl.ResidualActionWrapper",
                                  {"brhl_baselines.rl.EarlyEndPenalty": {"worst_reward": None}}]
    assert out["n_timesteps"] == 1_000_000
    assert out["policy_kwargs"] == "dict(log_std_init=-3, net_arch=[400, 300], use_expln=True)"


@pytest.mark.slow
@pytest.mark.parametrize("algo, variant, preset", [("ppo", "residual", None), ("td3", "torque", None),
                                                   ("sac", "residual", "zoo")])
def test_rl_zoo3_trains_with_a_tiny_budget(tmp_path: Path, algo: str, variant: str, preset: str | None) -> None:
    pytest.importorskip("rl_zoo3")
    import stable_baselines3 as sb3

    conf = ZOO_DIR / file_name(algo, variant, preset)
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "BRHL/Track-v0", "--gym-packages",
           "brhl_gym", "-conf", str(conf), "-n", "320", "--log-folder", str(tmp_path), "--eval-freq", "-1",
           "--seed", "0"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (model_path,) = tmp_path.glob(f"{algo}/BRHL-Track-v0_*/BRHL-Track-v0.zip")
    model = getattr(sb3, algo.upper()).load(model_path, device="cpu")
    assert model.num_timesteps >= 320  # PPO completes its first rollout (n_steps)
    assert model.observation_space.shape == (32,) and model.action_space.shape == (3,)
    if variant == "residual":
        assert "ResidualActionWrapper" in (model_path.parent / "BRHL-Track-v0" / "config.yml").read_text()
