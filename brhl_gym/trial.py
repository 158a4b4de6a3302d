"""One trial's record: the arrays of every step and the paper's RMS error E_RMS.

E_RMS (the paper's Section 4) is the RMS of the bionic knee's tracking error, in degrees, on the
paper's 0.02 s sampling grid: the states after steps 4, 8, ..., 160 (t = 0.02, ..., 0.8 s) for the
default 5 ms control period. Per-joint values and the artificial leg's own error are given too.
"""

from __future__ import annotations

from itertools import chain

import numpy as np

from brhl_gym.robot.params import JOINTS


def rms_deg(error_rad: np.ndarray) -> np.ndarray:
    """RMS over the first axis of an error in rad, in degrees."""
    return np.degrees(np.sqrt(np.mean(np.square(error_rad), axis=0)))


def _stack(column: tuple, n: int) -> np.ndarray:
    """The ``n`` recorded values of one field as a float array: (n,) for numbers, (n, k) for sequences of k.

    ``np.fromiter`` over the flattened values: the same array as ``np.array(column)``, in half the time.
    """
    first = column[0]
    if not isinstance(first, list | tuple | np.ndarray):
        return np.fromiter(column, float, n)
    k = len(first)
    return np.fromiter(chain.from_iterable(column), float, n * k).reshape(n, k)


class TrialRecorder:
    """One trial's rows, appended step by step and stacked into arrays when the trial ends.

    Row n - 1 holds the state after step n (1-based). Appending references is cheap; the arrays are
    built once per trial, off the per-step path.

    Args:
        n_steps: steps per trial.
        grid_every: control steps per 0.02 s grid interval.
    """

    FIELDS = ("q", "q_measured", "qd", "reference", "planned", "torque", "action", "icr", "loop_error",
              "damper_force")
    """The per-step arrays, in :meth:`record`'s argument order."""

    def __init__(self, n_steps: int, grid_every: int) -> None:
        self.n_steps, self.grid_every = n_steps, grid_every
        self.begin(0)

    def begin(self, iteration: int) -> None:
        """Start an empty record of a new trial."""
        self.iteration = iteration
        self.rows: list[tuple] = []
        self.clipped = 0

    def record(self, q, q_measured, qd, reference, planned, torque, action, icr, loop_error, damper_force,
               n_clipped: int) -> None:
        """Append the state after the next step and what produced it (the arrays are not copied)."""
        self.rows.append((q, q_measured, qd, reference, planned, torque, action, icr, loop_error, damper_force))
        self.clipped += n_clipped

    def finish(self, reason: str | None) -> dict:
        """The trial's dict; ``reason`` is why it ended early, if it did.

        Keys: ``iteration``, ``steps``, ``completed``, ``termination_reason``, the arrays ``q``,
        ``q_measured``, ``qd`` (n, 6: artificial then bionic), ``reference`` (and, added by the
        environment, ``reference_velocity``), ``planned``, ``error``
        (bionic reference - true angle) (n, 3), ``master_error`` (planned - artificial) (n, 3), ``torque``
        (n, 6), ``action`` (n, A), ``icr`` (n, 2), ``loop_error``, ``damper_force`` (n,), ``grid`` (the
        row indices of the 0.02 s grid), and the scalars ``rms_deg`` (E_RMS, bionic knee),
        ``rms_deg_joints`` and ``master_rms_deg_joints`` (dicts by joint), ``max_loop_error`` (m),
        ``actions_clipped``.
        """
        n = len(self.rows)
        if n == 0:
            raise RuntimeError("finish() needs at least one recorded step")
        arrays = {name: _stack(column, n) for name, column in zip(self.FIELDS, zip(*self.rows, strict=True),
                                                                   strict=True)}
        error = arrays["reference"] - arrays["q"][:, 3:]
        master_error = arrays["planned"] - arrays["q"][:, :3]
        grid = np.arange(self.grid_every - 1, n, self.grid_every)
        bionic = rms_deg(error[grid]) if grid.size else np.full(3, np.nan)
        master = rms_deg(master_error[grid]) if grid.size else np.full(3, np.nan)
        return {
            "iteration": self.iteration,
            "steps": n,
            "completed": reason is None and n == self.n_steps,
            "termination_reason": reason,
            **arrays,
            "error": error,
            "master_error": master_error,
            "grid": grid,
            "rms_deg": float(bionic[1]),
            "rms_deg_joints": dict(zip(JOINTS, map(float, bionic), strict=True)),
            "master_rms_deg_joints": dict(zip(JOINTS, map(float, master), strict=True)),
            "max_loop_error": float(np.max(arrays["loop_error"])),
            "actions_clipped": self.clipped,
        }
