"""rl-zoo3 trains on BRHL/Track-v0 from the shipped YAML files, which match the hyperparameter table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("yaml")

from brhl_baselines.rl import ALGORITHMS  # noqa: E402
from brhl_baselines.zoo import ZOO_DIR, ZOO_VARIANTS, render  # noqa: E402

pytestmark = pytest.mark.e2e


def test_the_shipped_files_are_written_from_the_table() -> None:
    for algo in ALGORITHMS:
        for variant in ZOO_VARIANTS:
            path = ZOO_DIR / f"{algo}_{variant}.yml"
            assert path.read_text() == render(algo, variant), f"{path} is stale: run `python -m brhl_baselines.zoo`"


@pytest.mark.slow
@pytest.mark.parametrize("algo, variant", [("ppo", "residual"), ("td3", "torque")])
def test_rl_zoo3_trains_with_a_tiny_budget(tmp_path: Path, algo: str, variant: str) -> None:
    pytest.importorskip("rl_zoo3")
    import stable_baselines3 as sb3

    conf = ZOO_DIR / f"{algo}_{variant}.yml"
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
