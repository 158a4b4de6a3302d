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


TIERS = ("unit", "integration", "regression", "e2e")
"""The test tiers (pyproject.toml's markers): every test carries exactly one, usually a module's ``pytestmark``."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Refuse a test that is in no tier or in two, so that ``pytest -m unit`` cannot miss or double a test."""
    wrong = []
    for item in items:
        tiers = {m.name for m in item.iter_markers() if m.name in TIERS}
        if len(tiers) != 1:
            wrong.append(f"{item.nodeid}: tiers {sorted(tiers) or 'none'}")
    if wrong:
        raise pytest.UsageError(f"every test needs exactly one tier marker of {TIERS}:\n  " + "\n  ".join(wrong))
