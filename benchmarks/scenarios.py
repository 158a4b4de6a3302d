"""Named disturbance scenarios of the benchmark (more follow with the leaderboard).

The paper (Fig. 4) adds white noise to the bionic leg's state equation without giving its level; we
use a torque noise of 5 N m standard deviation per joint, held over each 5 ms control step (about 15 %
of the bionic knee's RMS drive torque along the gait), non-repetitive.
"""

from __future__ import annotations

from brhl_gym.noise import Disturbance, TorqueNoise

WHITE_NOISE_STD_NM = 5.0
"""The paper's Fig. 4 disturbance, as we set it (N m per joint)."""

SCENARIOS: dict[str, tuple[Disturbance, ...]] = {
    "nominal": (),
    "white_noise": (TorqueNoise(WHITE_NOISE_STD_NM),),
}
"""Scenario name -> the disturbances of the environment."""
