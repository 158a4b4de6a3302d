"""Registration and construction from outside: module-qualified ids, user gait files, the demo."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import brhl_gym
from brhl_gym.demo import main as demo_main
from brhl_gym.gait import winter_gait_path

pytestmark = pytest.mark.e2e


def test_module_qualified_id_in_a_fresh_process():
    code = ("import gymnasium as gym, sys\n"
            "assert 'brhl_gym' not in sys.modules\n"
            "env = gym.make('brhl_gym:BRHL/Track-v0')\n"
            "obs, info = env.reset(seed=0)\n"
            "print(obs.shape[0], env.spec.max_episode_steps)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["32", "160"]


def test_registered_time_limit_is_one_trial():
    assert gym.spec("BRHL/Track-v0").max_episode_steps == brhl_gym.STEPS_PER_TRIAL == 160


def test_user_gait_csv(tmp_path):
    # the bundled gait with a constant 5 deg added to the knee, written as a user file
    lines = [line for line in winter_gait_path().read_text().splitlines() if not line.startswith("#")]
    header, rows = lines[0].split(","), [list(map(float, line.split(","))) for line in lines[1:]]
    knee = header.index("knee_flex_deg")
    for row in rows:
        row[knee] += 5.0
    path = tmp_path / "gait.csv"
    path.write_text("\n".join([",".join(header)] + [",".join(map(str, r)) for r in rows]) + "\n")
    default = gym.make("BRHL/Track-v0").unwrapped
    custom = gym.make("BRHL/Track-v0", gait=str(path)).unwrapped
    t = np.linspace(0.0, 0.8, 17)
    assert np.allclose(custom.gait.angles(t)[:, 1] - default.gait.angles(t)[:, 1], np.radians(5.0))
    assert np.allclose(custom.gait.angles(t)[:, 0], default.gait.angles(t)[:, 0])
    default.close()
    custom.close()


def test_demo_prints_one_line_per_iteration(capsys):
    demo_main(["--iterations", "2"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 4 and lines[2].split()[0] == "1" and lines[3].split()[0] == "2"
    assert 0.0 < float(lines[2].split()[1]) < 30.0  # E_RMS of the PD demo, degrees
