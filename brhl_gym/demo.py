"""A short demo: a few ILC iterations (trials) of ``BRHL/Track-v0`` with a plain PD controller.

Run ``brhl-demo`` (or ``python -m brhl_gym.demo``). The bionic leg is driven by a fixed PD law on its
reference (no learning), so every iteration prints about the same E_RMS: the baseline that the
learning controllers of ``baselines/`` improve on. Prints, per iteration, the bionic knee's E_RMS (the
paper's RMS error in degrees on the 0.02 s grid), the master leg's own error and the four-bar's largest
loop-closure error.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import brhl_gym  # noqa: F401  (registers BRHL/Track-v0)
from brhl_gym.noise import TorqueNoise

KP = np.array([600.0, 300.0, 60.0])
"""PD position gains of the bionic hip, knee (on T2) and ankle (N m/rad)."""
KD = np.array([30.0, 10.0, 3.0])
"""PD velocity gains (N m s/rad)."""


def pd_action(obs: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Normalized bionic torques of a PD law on the reference in the observation (indices 0-11)."""
    q, qd, ref, ref_d = obs[0:3], obs[3:6], obs[6:9], obs[9:12]
    return np.clip((KP * (ref - q) + KD * (ref_d - qd)) / limits, -1.0, 1.0).astype(np.float32)


def main(argv: list[str] | None = None) -> None:
    """Run the demo; ``--help`` lists the options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5, help="trials to run (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")
    parser.add_argument("--torque-noise", type=float, default=0.0, help="white torque noise std, N m (default 0)")
    args = parser.parse_args(argv)
    if args.iterations < 1:
        parser.error(f"--iterations must be a positive integer; got {args.iterations}")
    disturbances = (TorqueNoise(std_nm=args.torque_noise),) if args.torque_noise > 0 else ()
    env = gym.make("BRHL/Track-v0", disturbances=disturbances)
    limits = np.asarray(env.unwrapped.params.bionic.torque_limits)
    print(f"BRHL/Track-v0, brhl-gym {brhl_gym.__version__}: PD control of the bionic leg, seed {args.seed}")
    print(f"{'iteration':>9} {'E_RMS knee (deg)':>17} {'hip':>6} {'ankle':>6} {'master (deg)':>12} "
          f"{'loop (mm)':>9} {'wall (s)':>8}")
    obs, info = env.reset(seed=args.seed)
    for _ in range(args.iterations):
        start = time.perf_counter()
        while True:
            obs, reward, terminated, truncated, info = env.step(pd_action(obs, limits))
            if terminated or truncated:
                break
        trial = info["trial"]
        joints = trial["rms_deg_joints"]
        master = max(trial["master_rms_deg_joints"].values())
        print(f"{trial['iteration']:>9} {trial['rms_deg']:>17.3f} {joints['hip']:>6.2f} {joints['ankle']:>6.2f} "
              f"{master:>12.3f} {trial['max_loop_error'] * 1e3:>9.3f} {time.perf_counter() - start:>8.3f}")
        obs, info = env.reset()
    env.close()


if __name__ == "__main__":
    main()
