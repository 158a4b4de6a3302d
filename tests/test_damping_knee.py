"""The finite-state damping knee: its states, its adaptation, and that on the damper knee it only brakes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from studies import script

import brhl_gym  # noqa: F401
from brhl_baselines.contract import evaluate
from brhl_baselines.damping_knee import STATES, DampingKnee, DampingSchedule
from brhl_baselines.presets import make_ilc
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.envs.walk import WALK_OBS_INDEX
from brhl_gym.errors import ArgumentError

LIMIT = 200.0
KNEE_Q, KNEE_QD, KNEE_REF = (OBS_INDEX[k].start + 1 for k in ("bionic_q", "bionic_qd", "reference_q"))
BIONIC_STANCE = WALK_OBS_INDEX["stance"].start + 1


class Constant:
    """A base controller that asks for the same action every step, and counts its trials."""

    def __init__(self) -> None:
        self.trials = self.ended = 0

    def begin_trial(self) -> None:
        self.trials += 1

    def end_trial(self, trial: dict) -> None:
        self.ended += 1

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.array([0.25, 0.5, -0.75], dtype=np.float32), None


def observation(q_deg: float, rate: float, loaded: bool, reference_deg: float = 0.0) -> np.ndarray:
    obs = np.zeros(37, dtype=np.float32)
    obs[KNEE_Q], obs[KNEE_QD], obs[KNEE_REF] = math.radians(q_deg), rate, math.radians(reference_deg)
    obs[BIONIC_STANCE] = float(loaded)
    return obs


@pytest.mark.unit
def test_the_states_follow_the_foot_and_the_knee_rate_and_set_the_damping() -> None:
    schedule = DampingSchedule(stance_flexion=40.0, stance_extension=10.0, pre_swing=30.0, swing_flexion=8.0,
                               swing_extension=1.0, terminal_extension=20.0, terminal_angle_deg=20.0)
    knee = DampingKnee(Constant(), LIMIT, schedule)
    knee.begin_trial()
    # (knee deg, rate rad/s, foot loaded) -> the state after it and the damping it brakes with
    path = [((10.0, 0.5, True), "pre_swing", 30.0),  # a stride starts with the loaded leg flexing: pre-swing
            ((30.0, 2.0, False), "swing_flexion", 8.0),  # toe-off
            ((55.0, -0.2, False), "swing_flexion", 8.0),  # inside the dead band
            ((50.0, -3.0, False), "swing_extension", 1.0),
            ((15.0, -3.0, False), "swing_extension", 20.0),  # below the terminal angle
            ((8.0, 1.0, True), "stance_flexion", 40.0),  # heel strike
            ((16.0, -0.5, True), "stance_extension", 10.0),
            ((5.0, 0.5, True), "pre_swing", 30.0)]
    for (q, rate, loaded), state, b in path:
        action = knee.predict(observation(q, rate, loaded))[0]
        assert STATES[knee.state] == state
        # the hip and ankle are the base's, the knee brakes: T2 = -b phi_dot, normalized by the limit
        assert action[0] == 0.25 and action[2] == -0.75
        assert action[1] == pytest.approx(-b * rate / LIMIT, rel=1e-6)
        assert action[1] * rate <= 0.0


@pytest.mark.unit
def test_swing_damping_rises_when_the_knee_swings_past_its_target_and_falls_when_short() -> None:
    base = Constant()
    knee = DampingKnee(base, LIMIT, DampingSchedule(swing_flexion=8.0, gain=0.5))
    for peak, target in ((66.0, 60.0), (54.0, 60.0)):
        before = knee.swing_damping
        knee.begin_trial()
        for q, rate, loaded, ref in ((10.0, 1.0, True, 10.0), (40.0, 3.0, False, target), (peak, 0.1, False, 30.0)):
            knee.predict(observation(q, rate, loaded, ref))
        knee.end_trial({})
        expected = before * math.exp(0.5 * (math.radians(peak) - math.radians(target)) / math.radians(target))
        assert knee.swing_damping == pytest.approx(expected, rel=1e-12)
        assert knee.strides[-1] == pytest.approx((peak, target, before))
    assert base.trials == base.ended == 2
    # a stride without swing leaves it alone
    knee.begin_trial()
    knee.predict(observation(10.0, 1.0, True))
    knee.end_trial({})
    assert knee.swing_damping == pytest.approx(expected) and len(knee.strides) == 2


@pytest.mark.unit
def test_bad_settings_and_an_environment_without_stance_flags_are_refused() -> None:
    with pytest.raises(ArgumentError, match="pre_swing.*>= 0"):
        DampingSchedule(pre_swing=-1.0)
    with pytest.raises(ArgumentError, match="swing_flexion_range"):
        DampingSchedule(swing_flexion_range=(5.0, 1.0))
    with pytest.raises(ArgumentError, match="knee_limit"):
        DampingKnee(Constant(), 0.0)
    env = gym.make("BRHL/Track-v0")
    try:
        with pytest.raises(ArgumentError, match="env.*stance flag"):
            DampingKnee.for_env(env, Constant())
    finally:
        env.close()


@pytest.mark.integration
def test_on_the_damper_knee_it_only_brakes_and_the_damper_never_delivers_work() -> None:
    env = gym.make("BRHL/Walk-v0", knee_actuator="mr_damper")
    try:
        knee = DampingKnee.for_env(env, make_ilc(env, "open_closed", "tuned"))
        commands = []
        original = knee.act

        def recorded(obs, step):
            action = original(obs, step)
            commands.append((float(action[1]), float(obs[KNEE_QD])))
            return action

        knee.act = recorded
        records = evaluate(knee, env, 3, seed=0)
    finally:
        env.close()
    assert [r.status for r in records] == ["ok"] * 3
    assert len(commands) == 3 * env.unwrapped.n_steps
    assert all(a * rate <= 0.0 for a, rate in commands)  # every command opposes the knee's motion
    assert any(a != 0.0 for a, _ in commands)
    for r in records:  # read back: the damper's work over the physics steps, positive only by integration error
        absorbed = -r.trial["knee_work_negative"]
        assert absorbed > 1.0 and r.trial["knee_work_positive"] <= 1e-3 * absorbed
    # each stride's peak swing flexion is the record's, its target the reference's largest flexion
    assert len(knee.strides) == 3
    for (peak, target, _), r in zip(knee.strides, records, strict=True):
        assert peak == pytest.approx(r.trial["knee_function_deg"][1][0], abs=0.01)
        assert target == pytest.approx(np.degrees(r.trial["reference"][:, 1].max()), abs=0.01)


@pytest.mark.unit
def test_the_defaults_are_the_committed_preset() -> None:
    from brhl_baselines.presets import damping_knee_schedule

    assert damping_knee_schedule() == DampingSchedule()


@pytest.mark.e2e
def test_the_study_chooses_the_best_scored_schedule_and_writes_a_preset_the_board_reads(tmp_path: Path) -> None:
    out, preset = tmp_path / "damping_knee.json", tmp_path / "preset.json"
    done = subprocess.run([sys.executable, str(script("walk/damping_knee")), "--strides", "2", "--out", str(out),
                           "--preset", str(preset)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    scored = {**result["grid"], **result["terminal"]}
    assert len(scored) == 19 and all(len(r["seeds"]) == 3 for r in scored.values())
    for r in scored.values():  # each score is the mean over seeds and strides of the runs it saved
        runs = list(r["seeds"].values())
        assert r["mean_rms_deg"] == pytest.approx(np.mean([run["rms_deg"] for run in runs]), rel=1e-12)
    best = min(result["terminal"].values(), key=lambda r: r["mean_rms_deg"])["setting"]
    written = json.loads(preset.read_text())
    assert {k: written["best"][k] for k in best} == best and written["searched"] == 19
    assert "chosen" in done.stdout and "tracking_ilc: E averaged over strides" in done.stdout
