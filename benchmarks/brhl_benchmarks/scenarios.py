"""Named disturbance scenarios of the benchmark: the level of each disturbance and whether it repeats.

The paper (Fig. 4) adds white noise to the bionic leg's state equation without giving its level; we
use a torque noise of 5 N m standard deviation per joint, held over each 5 ms control step (about 15 %
of the bionic knee's RMS drive torque along the gait), new in every iteration.

| scenario | disturbances | repetitive |
|---|---|---|
| ``nominal`` | none | - |
| ``white_noise`` | torque noise 5 N m per bionic joint | no |
| ``white_noise_high`` | torque noise 15 N m per bionic joint | no |
| ``sensor_noise`` | angle noise 0.5 deg on every measured joint angle | no |
| ``initial_error`` | initial angles off by 2 deg (std) on every joint, new each iteration | no |
| ``mismatch`` | plant masses +-10 %, lengths +-3 % (std) against the nominal model | yes (per experiment) |
| ``combined`` | white_noise + sensor_noise + initial_error + mismatch | as above |
| ``mr_damper`` | none; the bionic knee driven by a semi-active MR damper (Bingham model) | - |
| ``walk_nominal`` | none, on ``BRHL/Walk-v0`` (the robot walking on the ground) | - |
| ``walk_white_noise`` | as ``white_noise``, on ``BRHL/Walk-v0`` | no |
| ``walk_mr_damper`` | as ``mr_damper``, on ``BRHL/Walk-v0`` | - |
| ``heldout_period`` | as ``mismatch``, with a gait period of 1.0 s instead of 0.8 s (200 steps a trial) | yes |
| ``heldout_initial`` | initial angles off by 5 deg (std) on every joint, new each iteration | no |

The two ``heldout_`` scenarios are held out: no tuning of an ILC preset or a learning gain and no RL
training touches their conditions (the presets were selected on ``nominal`` and ``white_noise``, the RL
agents trained at the 0.8 s period, with initial errors of at most 2 deg std), so every entry's row
there is out-of-sample.

``mr_damper`` changes the actuator, not the disturbances: the controllers' knee action is realized by
the damper (``knee_actuator="mr_damper"``, :mod:`brhl_gym.knee_actuator`), which can only dissipate.
A damper step costs about 1.9 times an ideal-knee step with the Bingham model, and 2.4 times with the
Bouc-Wen model (``damper_model="bouc_wen"``; ``benchmarks/brhl_benchmarks/perf.py``).
"""

from __future__ import annotations

import math

from brhl_gym.noise import Disturbance, InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise

WHITE_NOISE_STD_NM = 5.0
"""The paper's Fig. 4 disturbance, as we set it (N m per joint)."""
WHITE_NOISE_HIGH_STD_NM = 15.0
"""The harsher white-noise level (N m per joint)."""
SENSOR_NOISE_STD_RAD = math.radians(0.5)
INITIAL_ERROR_STD_RAD = math.radians(2.0)
HELDOUT_INITIAL_ERROR_STD_RAD = math.radians(5.0)
HELDOUT_PERIOD_S = 1.0
MASS_MISMATCH_STD = 0.10
LENGTH_MISMATCH_STD = 0.03

SCENARIOS: dict[str, tuple[Disturbance, ...]] = {
    "nominal": (),
    "white_noise": (TorqueNoise(WHITE_NOISE_STD_NM),),
    "white_noise_high": (TorqueNoise(WHITE_NOISE_HIGH_STD_NM),),
    "sensor_noise": (SensorNoise(SENSOR_NOISE_STD_RAD),),
    "initial_error": (InitialStateError(INITIAL_ERROR_STD_RAD),),
    "mismatch": (ParameterMismatch(MASS_MISMATCH_STD, LENGTH_MISMATCH_STD),),
    "combined": (TorqueNoise(WHITE_NOISE_STD_NM), SensorNoise(SENSOR_NOISE_STD_RAD),
                 InitialStateError(INITIAL_ERROR_STD_RAD), ParameterMismatch(MASS_MISMATCH_STD, LENGTH_MISMATCH_STD)),
    "mr_damper": (),
    "walk_nominal": (),
    "walk_white_noise": (TorqueNoise(WHITE_NOISE_STD_NM),),
    "walk_mr_damper": (),
    "heldout_period": (ParameterMismatch(MASS_MISMATCH_STD, LENGTH_MISMATCH_STD),),
    "heldout_initial": (InitialStateError(HELDOUT_INITIAL_ERROR_STD_RAD),),
}
"""Scenario name -> the disturbances of the environment (see the table above)."""
ENV_OPTIONS: dict[str, dict] = {"mr_damper": {"knee_actuator": "mr_damper", "damper_model": "bingham"},
                                "walk_mr_damper": {"knee_actuator": "mr_damper", "damper_model": "bingham"},
                                "heldout_period": {"period": HELDOUT_PERIOD_S}}
"""Scenario name -> further ``gym.make`` arguments, where a scenario has them."""
ENV_IDS: dict[str, str] = {name: "BRHL/Walk-v0" for name in SCENARIOS if name.startswith("walk_")}
"""Scenario name -> the registered environment, where it is not ``BRHL/Track-v0``."""
HELD_OUT = tuple(name for name in SCENARIOS if name.startswith("heldout_"))
"""The held-out scenarios: conditions no tuning or training used."""


def env_id(scenario: str) -> str:
    """The registered environment of ``scenario``."""
    return ENV_IDS.get(scenario, "BRHL/Track-v0")


def make_env(scenario: str, **kwargs):
    """``gym.make`` of the scenario's environment (:func:`env_id`); ``kwargs`` add to (or override) its arguments.

    With another ``period`` or ``control_dt``, the ``TimeLimit`` is set to the trial's length.
    """
    import gymnasium as gym

    import brhl_gym  # noqa: F401
    from brhl_gym.errors import expect

    expect(scenario in SCENARIOS, "scenario", scenario, f"one of {list(SCENARIOS)}")
    kwargs = {"disturbances": SCENARIOS[scenario], **ENV_OPTIONS.get(scenario, {}), **kwargs}
    if ("period" in kwargs or "control_dt" in kwargs) and "max_episode_steps" not in kwargs:
        # another trial length: Gymnasium's TimeLimit must not cut the trial short (the registered 160 steps)
        from brhl_gym.envs.track import DEFAULT_CONTROL_DT, DEFAULT_PERIOD

        period, control_dt = kwargs.get("period", DEFAULT_PERIOD), kwargs.get("control_dt", DEFAULT_CONTROL_DT)
        if isinstance(period, int | float) and isinstance(control_dt, int | float) and control_dt > 0:
            kwargs["max_episode_steps"] = max(1, round(period / control_dt))
    return gym.make(env_id(scenario), **kwargs)
