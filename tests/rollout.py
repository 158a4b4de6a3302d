"""Running an environment through a list of actions, across trial boundaries, for the equivalence tests."""

from __future__ import annotations

import numpy as np


def random_actions(n: int, seed: int, shape=(3,), scale: float = 0.6) -> list[np.ndarray]:
    """``n`` actions uniform in +-``scale``, from their own generator."""
    rng = np.random.default_rng(seed)
    return [rng.uniform(-scale, scale, shape).astype(np.float32) for _ in range(n)]


def run(env, actions) -> list:
    """Every step's 5-tuple, and the reset after every trial that ends, in order."""
    out = []
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            out.append(env.reset())
    return out
