"""Gymnasium environments of brhl-gym."""

from brhl_gym.envs.track import BRHLTrackEnv

__all__ = ["BRHLTrackEnv"]
