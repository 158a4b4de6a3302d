"""The recorded reference trajectories that ``test_trajectory.py`` holds bit-identical across optimisations.

Two runs cover the hot path's branches: the registered env with torque and sensor noise over two
iterations (the master drives the artificial leg), and ``actuated="all"`` with an initial-state error and
a parameter mismatch over one. Every observation and reward, every numeric ``info`` value and every
array of the trial record is kept.

Regenerate (only when a change of behaviour is intended, and say so in the commit):
``python tests/trajectory.py`` from the repository root.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401
from brhl_gym.noise import InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise

PATH = Path(__file__).with_name("data") / "trajectory_v1.npz"
STEP_KEYS = ("time", "tracking_error", "reference", "master_error", "torque", "knee_angle", "icr", "loop_error",
             "d_icr", "damper_force", "action_clipped", "reward_tracking", "reward_effort")
"""The per-step ``info`` entries recorded."""
RUNS = {
    "noise": ({"disturbances": (TorqueNoise(2.0), SensorNoise(0.002))}, 3, 2),
    "all": ({"actuated": "all", "disturbances": (InitialStateError(0.02), ParameterMismatch(0.1, 0.03))}, 5, 1),
}
"""Name: (``gym.make`` keyword arguments, seed, iterations)."""


def _run(kwargs: dict, seed: int, iterations: int) -> dict[str, list]:
    env = gym.make("BRHL/Track-v0", **kwargs)
    rng = np.random.default_rng(0)
    out: dict[str, list] = {"obs": [], "reward": [], **{k: [] for k in STEP_KEYS}}
    trials: list[dict] = []
    obs, _ = env.reset(seed=seed)
    out["obs"].append(obs)
    for k in range(iterations):
        if k:
            obs, _ = env.reset()
            out["obs"].append(obs)
        while True:
            action = (1.2 * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32)  # some clip
            obs, reward, terminated, truncated, info = env.step(action)
            out["obs"].append(obs)
            out["reward"].append(reward)
            for key in STEP_KEYS:
                out[key].append(info[key])
            if terminated or truncated:
                trials.append(info["trial"])
                break
    env.close()
    for key, value in trials[0].items():
        if isinstance(value, np.ndarray | float | int | bool):
            out[f"trial_{key}"] = [t[key] for t in trials]
    return out


def record() -> dict[str, np.ndarray]:
    """All runs, as arrays keyed ``run/what``."""
    return {f"{name}/{key}": np.asarray(values) for name, spec in RUNS.items()
            for key, values in _run(*spec).items()}


def versions() -> np.ndarray:
    """What the recording depends on: PyBullet's API version, the CPU architecture and the CPU model.

    The model because two x86-64 CPUs (an Intel Xeon and an AMD EPYC) gave trajectories that differ in the
    last bits.
    """
    import platform

    import pybullet

    from brhl_benchmarks.provenance import cpu_name

    return np.array([str(pybullet.getAPIVersion()), platform.machine(), cpu_name()])


if __name__ == "__main__":
    PATH.parent.mkdir(exist_ok=True)
    np.savez_compressed(PATH, versions=versions(), **record())
    print(f"wrote {PATH}")
