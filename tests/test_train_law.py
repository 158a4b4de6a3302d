"""``python -m brhl_baselines.train_law`` as a user runs it: a tiny budget, its checkpoint, a resume, a bad flag."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.e2e


def test_train_law_trains_checkpoints_and_resumes_as_a_user_runs_it(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    save = tmp_path / "law.zip"
    base = [sys.executable, "-m", "brhl_baselines.train_law", "--seed", "3", "--eval-every", "256",
            "--tuning-seeds", "1000", "--save", str(save)]
    first = subprocess.run([*base, "--steps", "256"], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "steps 256: tuning return" in first.stdout
    record = json.loads(save.with_suffix(".json").read_text())
    assert record["complete"] and [c["steps"] for c in record["curve"]] == [256]
    assert save.with_suffix(".npz").is_file() and (tmp_path / "last" / "law.pkl").is_file()
    resumed = subprocess.run([*base, "--steps", "512", "--resume"], capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    record = json.loads(save.with_suffix(".json").read_text())
    assert [c["steps"] for c in record["curve"]] == [256, 512] and record["budget_steps"] == 512
    bad = subprocess.run([*base[:-2], "--save", str(tmp_path / "law.pt")], capture_output=True, text=True)
    assert bad.returncode == 2 and "--save must name a .zip" in bad.stderr
