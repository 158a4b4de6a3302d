"""The recorded reference trajectory that ``test_trajectory.py`` holds bit-identical across optimisations.

Regenerate (only when a change of behaviour is intended, and say so in the commit):
``python tests/trajectory.py`` from the repository root.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_gym.noise import SensorNoise, TorqueNoise

PATH = Path(__file__).with_name("data") / "trajectory_v0.npz"


def record() -> dict[str, np.ndarray]:
    """Two iterations of random actions with torque and sensor noise, seed 3."""
    env = gym.make("BRHL/Track-v0", disturbances=(TorqueNoise(2.0), SensorNoise(0.002)))
    rng = np.random.default_rng(0)
    out: dict[str, list] = {"obs": [], "reward": [], "torque": [], "icr": [], "loop_error": [], "trial_q": []}
    obs, _ = env.reset(seed=3)
    out["obs"].append(obs)
    for k in range(2):
        if k:
            obs, _ = env.reset()
            out["obs"].append(obs)
        while True:
            obs, reward, terminated, truncated, info = env.step((0.5 * rng.uniform(-1, 1, 3)).astype(np.float32))
            out["obs"].append(obs)
            out["reward"].append(reward)
            out["torque"].append(info["torque"])
            out["icr"].append(info["icr"])
            out["loop_error"].append(info["loop_error"])
            if terminated or truncated:
                out["trial_q"].append(info["trial"]["q"])
                break
    env.close()
    return {k: np.asarray(v) for k, v in out.items()}


def versions() -> np.ndarray:
    """What the recording depends on: PyBullet's API version and the CPU architecture."""
    import platform

    import pybullet

    return np.array([str(pybullet.getAPIVersion()), platform.machine()])


if __name__ == "__main__":
    PATH.parent.mkdir(exist_ok=True)
    np.savez_compressed(PATH, versions=versions(), **record())
    print(f"wrote {PATH}")
