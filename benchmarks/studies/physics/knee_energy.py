"""How much of the knee's work a damper could do: the drive work of the computed-torque trial, by sign.

A semi-active damper can absorb work but never supply it. This script runs one trial of the
computed-torque controller with the ideal knee and splits the work the knee's drive torque T2 does
on the four-bar's drive joint into its positive and negative parts. The drive torque is constant
over each control step, so a step's work is T2 times the drive joint's angle change, read back from
PyBullet.

    python benchmarks/studies/physics/knee_energy.py [--out benchmarks/results/knee_energy.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pybullet as pb

from brhl_baselines.feedback import ComputedTorqueController
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py


def drive_work(env, controller) -> np.ndarray:
    """The drive torque's work (J) in each control step of one trial."""
    raw = env.unwrapped
    sim = raw.sim
    drive = sim.actuated[4]
    obs, _ = env.reset(seed=0)
    controller.begin_trial()
    work = []
    while True:
        before = pb.getJointState(sim.body, drive, physicsClientId=sim.client)[0]
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        after = pb.getJointState(sim.body, drive, physicsClientId=sim.client)[0]
        work.append(info["torque"][4] * (after - before))
        if terminated or truncated:
            return np.array(work)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the knee drive's work by sign (computed torque, ideal knee)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/knee_energy.json"))
    args = parser.parse_args(argv)
    env = make_env("nominal")
    work = drive_work(env, ComputedTorqueController.for_env(env))
    env.close()
    result = {"positive_j": float(work[work > 0].sum()), "negative_j": float(work[work < 0].sum()),
              "steps": len(work), "steps_needing_power": int((work > 0).sum())}
    print(f"knee drive work over one computed-torque trial: +{result['positive_j']:.1f} J supplied, "
          f"{result['negative_j']:.1f} J absorbed; {result['steps_needing_power']} of {result['steps']} steps "
          "need power")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
