"""Bouc-Wen's two integrations on the knee's own inputs: accuracy, sub-steps and cost per damper step.

The damper inputs (step, piston position and velocity, current command) are recorded along
``damper_brake``'s two workloads with the Bouc-Wen knee. They are then replayed into a lone
:class:`brhl_gym.mr_damper.MRDamper`:

* ``closed_form``: Spencer's parameters (n = 2, beta = gamma), z in closed form along w = x - y;
* ``y_z``: the same model with beta a relative 1e-12 below gamma, which takes the general (y, z) RK4;
* the reference: ``y_z`` with a 25 times smaller ``substep_factor``.

Per integration: the largest force difference from the reference (N), RK4 sub-steps per physics step,
and us per damper step (the median over ``--repeats`` replays). Also the share of physics steps whose
piston velocity has the other sign than the step before's, and the share in which the closed form fell
back to the (y, z) equations because w turned within a sub-step.

    python benchmarks/studies/physics/bouc_wen_accuracy.py [--repeats 5] [--out
    benchmarks/results/bouc_wen_accuracy.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np

from brhl_benchmarks.provenance import cpu_name, save_json
from brhl_gym import mr_damper
from brhl_gym.mr_damper import BoucWenParams, MRDamper

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import WORKLOADS, make_knee_env as make  # noqa: E402, I001

REFERENCE_REFINEMENT = 25
"""How many times smaller the reference integration's ``substep_factor`` is."""


def recorded_inputs(workload: str) -> list[tuple[float, float, float, float]]:
    """The damper's (dt, x, xdot, i_cmd) at every physics step of one ``damper_brake`` workload, Bouc-Wen knee."""
    calls = []
    step = MRDamper.step

    def recording_step(self, dt, x, xdot, i_cmd):
        calls.append((dt, x, xdot, i_cmd))
        return step(self, dt, x, xdot, i_cmd)

    env = make("bouc_wen")
    with mock.patch.object(MRDamper, "step", recording_step):
        for _ in WORKLOADS[workload](env):
            pass
    env.close()
    return calls


def replay(params: BoucWenParams, inputs) -> tuple[np.ndarray, int, float]:
    """Forces (N), sub-steps taken, and seconds of one replay of ``inputs`` into a fresh damper."""
    damper = MRDamper(params)
    start = time.perf_counter()
    forces = [damper.step(*c) for c in inputs]
    return np.array(forces), damper.substeps, time.perf_counter() - start


def turning_share(params: BoucWenParams, inputs) -> float:
    """The share of physics steps in which the closed form fell back to :func:`~brhl_gym.mr_damper.rk4_y_z`."""
    calls = [0]
    rk4 = mr_damper.rk4_y_z

    def counted(*args):
        calls[0] += 1
        return rk4(*args)

    damper, turned = MRDamper(params), 0
    with mock.patch.object(mr_damper, "rk4_y_z", counted):
        for c in inputs:
            before = calls[0]
            damper.step(*c)
            turned += calls[0] > before
    return turned / len(inputs)


def compare(inputs, repeats: int) -> dict:
    """The two integrations against the reference on one set of inputs (see the module docstring)."""
    closed = BoucWenParams()
    general = replace(closed, beta=closed.gamma * (1.0 - 1e-12))
    reference, _, _ = replay(replace(general, substep_factor=general.substep_factor / REFERENCE_REFINEMENT), inputs)
    velocity = np.array([c[2] for c in inputs])
    out = {"physics_steps": len(inputs), "largest_force_n": float(np.abs(reference).max()),
           "velocity_reversal_share": float(np.mean(np.sign(velocity[1:]) != np.sign(velocity[:-1]))),
           "closed_form_turning_share": turning_share(closed, inputs)}
    for name, params in (("closed_form", closed), ("y_z", general)):
        runs = [replay(params, inputs) for _ in range(repeats)]
        forces, substeps, _ = runs[0]
        out[name] = {"max_force_error_n": float(np.abs(forces - reference).max()),
                     "substeps_per_physics_step": substeps / len(inputs),
                     "us_per_damper_step": float(np.median([t for *_, t in runs]) / len(inputs) * 1e6)}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="Bouc-Wen's integrations on the knee's recorded inputs")
    parser.add_argument("--repeats", type=int, default=5, help="timed replays per integration (default 5)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/bouc_wen_accuracy.json"))
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats must be a positive integer; got {args.repeats}")
    result = {"machine": {"cpu": cpu_name()}, "reference_refinement": REFERENCE_REFINEMENT}
    for workload in ("tracking", "random"):
        result[workload] = row = compare(recorded_inputs(workload), args.repeats)
        for name in ("closed_form", "y_z"):
            r = row[name]
            print(f"{workload}: {name:11s} error {r['max_force_error_n']:.1e} N (forces up to "
                  f"{row['largest_force_n']:.0f} N), {r['substeps_per_physics_step']:.2f} sub-steps and "
                  f"{r['us_per_damper_step']:.1f} us per physics step")
        print(f"{workload}: the piston's velocity reverses in {row['velocity_reversal_share']:.0%} of the physics "
              f"steps; the closed form falls back in {row['closed_form_turning_share']:.2%}")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
