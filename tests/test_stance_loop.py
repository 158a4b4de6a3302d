"""The stance-model loop check (``benchmarks/studies/walk/stance_loop.py``): its linearization and its run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from studies import load, script

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.presets import tuned_config
from brhl_benchmarks.scenarios import make_env

sl = load("walk/stance_loop")


@pytest.mark.integration
def test_each_column_of_the_linearized_step_predicts_a_perturbation_three_times_its_own() -> None:
    """In stance steps that the study counts as smooth, a knee angle, rate or torque moved one way by 3
    half-steps moves the step's outcome by 3 half-steps times that column of (A, B), to 5 % (the study reports
    what share of the stance steps is smooth)."""
    env = make_env("walk_nominal")
    try:
        recorder = sl.Recorder(env, OpenClosedILC.for_env(env, tuned_config("open_closed", ground=True)))
        trial = evaluate(recorder, env, 1, seed=1000)[0].trial
        sim = env.unwrapped.sim
        loaded = trial["grf_vertical"][:, 1] > 0.0
        steps = [n for n in range(10, trial["steps"] - 10) if loaded[n - 5:n + 6].all()][::6]
        checked = 0
        for n in steps:
            torque = np.asarray(trial["torque"][n], dtype=float)
            a, b, stopped = sl.linearized(sim, recorder.saved[0][n], torque)
            a3, b3, stopped3 = sl.linearized(sim, recorder.saved[0][n], torque, scale=3.0)
            if stopped or stopped3 or not sl.smooth((a, b), (a3, b3)):
                continue
            checked += 1
            sim.restore(recorder.saved[0][n])
            base = np.concatenate([sl._state(sim), torque])
            ends = []
            perturbed = ((None, 0.0), (4, sl.HALF_STEPS[0]), (10, sl.HALF_STEPS[1]), (16 + 4, sl.HALF_STEPS[4]))
            for index, half in perturbed:  # none, the bionic knee's angle, its rate, its torque
                v = base.copy()
                if index is not None:
                    v[index] += 3.0 * half
                sim.restore(recorder.saved[0][n])
                sim.reset_state(v[:6], v[6:12], v[12:16])
                sim.step(v[16:].tolist())
                ends.append(sl._state(sim))
            for k, (column, half) in enumerate(((a[:, 4], sl.HALF_STEPS[0]), (a[:, 10], sl.HALF_STEPS[1]),
                                                (b[:, 4], sl.HALF_STEPS[4]))):
                moved = ends[k + 1] - ends[0]
                np.testing.assert_allclose(moved, 3.0 * half * column, rtol=0.05, atol=0.05 * np.abs(moved).max(),
                                           err_msg=f"step {n}, column {k}")
        assert checked >= 3
    finally:
        env.close()


@pytest.mark.e2e
def test_the_study_closes_both_presets_on_the_same_maps(tmp_path: Path) -> None:
    out = tmp_path / "stance_loop.json"
    proc = subprocess.run([sys.executable, str(script("walk/stance_loop")), "--strides", "1", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(out.read_text())
    assert set(data["trajectories"]) == {"walking", "rig"}
    for walked in data["trajectories"].values():
        assert set(walked["closed_by"]) == {"walking", "rig"} and len(walked["saturated_sign_flips"]) == 1
        # the rig preset's knee derivative gain is twice the walking preset's (N m s/rad); the master's the same
        assert walked["gains"]["rig"][4][10] == pytest.approx(2.0 * walked["gains"]["walking"][4][10])
        assert walked["gains"]["rig"][:3] == walked["gains"]["walking"][:3]
        for closed in walked["closed_by"].values():
            assert 0 <= closed["stance_steps_with_eigenvalue_below_minus_1"] <= closed["stance_steps"] > 0
            assert len(closed["growth_per_step"]) == 1 and closed["growth_per_step"][0] > 0.0
    assert "smooth stance steps" in proc.stdout and "with an eigenvalue below -1" in proc.stdout
    refused = subprocess.run([sys.executable, str(script("walk/stance_loop")), "--strides", "0"],
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "--strides" in refused.stderr
