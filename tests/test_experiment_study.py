"""``benchmarks/studies/rl/experiment_baselines.py``, run as a user runs it, on a tiny budget."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "studies" / "rl" / "experiment_baselines.py"


def test_the_study_drives_each_controller_through_the_experiment_env(tmp_path: Path) -> None:
    out = tmp_path / "experiment_baselines.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--experiments", "1", "--trials", "3", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(out.read_text())
    assert data["trials"] == 3 and len(data["experiments"]) == 1
    row = data["experiments"][0]
    assert row["seed"] == 3000 and row["task"]["plant"] and row["task"]["gait"]
    ilc, pd = row["ilc_open_closed_tuned"], row["pd"]
    assert len(ilc["rms_deg"]) == len(pd["rms_deg"]) == 3
    assert ilc["rms_deg"][-1] < ilc["rms_deg"][0]  # the ILC learns across the experiment's trials
    assert ilc["return"] > pd["return"] > row["zero"]["return"]
