"""Shared fixtures: a PyBullet simulator of the nominal robot and environments that are closed afterwards."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import gymnasium as gym
import pytest

import brhl_gym  # noqa: F401  (registers BRHL/Track-v0)
from brhl_gym.robot.params import BRHLParams
from brhl_gym.sim import BRHLSim


@pytest.fixture(scope="module")
def params() -> BRHLParams:
    return BRHLParams()


@pytest.fixture
def sim(params: BRHLParams) -> Iterator[BRHLSim]:
    """A headless simulator of the nominal robot, closed after the test."""
    s = BRHLSim(params)
    yield s
    s.close()


@pytest.fixture
def make_env() -> Iterator[Callable[..., gym.Env]]:
    """``make_env(**kwargs)``: ``gym.make("BRHL/Track-v0", **kwargs)`` (or ``env_id``), closed after the test."""
    envs: list[gym.Env] = []

    def make(env_id: str = "BRHL/Track-v0", **kwargs) -> gym.Env:
        env = gym.make(env_id, **kwargs)
        envs.append(env)
        return env

    yield make
    for env in envs:
        env.close()
