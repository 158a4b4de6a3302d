"""brhl-gym: a Gymnasium benchmark for the biped robot with heterogeneous legs (BRHL) in PyBullet.

Importing the package registers ``BRHL/Track-v0`` (the fixed rig), ``BRHL/Walk-v0`` (on the ground) and
``BRHL/Experiment-v0`` (one episode is an experiment of K Track-v0 trials, for meta-RL)::

    import gymnasium as gym
    import brhl_gym  # noqa: F401

    env = gym.make("BRHL/Track-v0")
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from gymnasium.envs.registration import register, registry

try:
    __version__ = version("brhl-gym")
except PackageNotFoundError:  # a source checkout that is not installed
    __version__ = "0.0.0+unknown"

STEPS_PER_TRIAL = 160
"""Steps of one trial with the default period (0.8 s) and control period (5 ms)."""

if "BRHL/Track-v0" not in registry:
    register(
        id="BRHL/Track-v0",
        entry_point="brhl_gym.envs.track:BRHLTrackEnv",
        max_episode_steps=STEPS_PER_TRIAL,
    )
if "BRHL/Walk-v0" not in registry:
    register(
        id="BRHL/Walk-v0",
        entry_point="brhl_gym.envs.walk:BRHLWalkEnv",
        max_episode_steps=STEPS_PER_TRIAL,
    )

if "BRHL/Experiment-v0" not in registry:
    register(  # one episode is one experiment of K trials; it ends by termination, no TimeLimit
        id="BRHL/Experiment-v0",
        entry_point="brhl_gym.envs.experiment:BRHLExperimentEnv",
    )

__all__ = ["__version__", "STEPS_PER_TRIAL"]
