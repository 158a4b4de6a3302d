"""Gymnasium environments of brhl-gym."""

from brhl_gym.envs.track import BRHLTrackEnv
from brhl_gym.envs.walk import BRHLWalkEnv

__all__ = ["BRHLTrackEnv", "BRHLWalkEnv"]
