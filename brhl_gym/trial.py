"""One trial's record: the arrays of every step and the paper's RMS error E_RMS.

E_RMS (the paper's Section 4) is the RMS of the bionic knee's tracking error, in degrees, on the
paper's 0.02 s sampling grid: the states after steps 4, 8, ..., 160 (t = 0.02, ..., 0.8 s) for the
default 5 ms control period. Per-joint values and the artificial leg's own error are given too.
"""

from __future__ import annotations

import numpy as np

from brhl_gym.robot.params import JOINTS


def rms_deg(error_rad: np.ndarray) -> np.ndarray:
    """RMS over the first axis of an error in rad, in degrees."""
    return np.degrees(np.sqrt(np.mean(np.square(error_rad), axis=0)))


class TrialRecorder:
    """Preallocated arrays for one trial of ``n_steps`` steps; index n - 1 holds the state after step n.

    Args:
        n_steps: steps per trial.
        grid_every: control steps per 0.02 s grid interval.
        n_actions: size of the action.
    """

    def __init__(self, n_steps: int, grid_every: int, n_actions: int) -> None:
        self.n_steps, self.grid_every, self.n_actions = n_steps, grid_every, n_actions

    def begin(self, iteration: int) -> None:
        """Fresh arrays for a new trial (the previous trial's dict keeps its own)."""
        n = self.n_steps
        self.iteration = iteration
        self.q = np.zeros((n, 6))
        self.q_measured = np.zeros((n, 6))
        self.qd = np.zeros((n, 6))
        self.reference = np.zeros((n, 3))
        self.planned = np.zeros((n, 3))
        self.torque = np.zeros((n, 6))
        self.action = np.zeros((n, self.n_actions))
        self.icr = np.zeros((n, 2))
        self.loop_error = np.zeros(n)
        self.damper_force = np.zeros(n)
        self.clipped = 0

    def record(self, n, state, q_measured, reference, planned, torque, action, info) -> None:
        """Store the state after step ``n`` (1-based) and what produced it."""
        i = n - 1
        self.q[i] = state.q
        self.q_measured[i] = q_measured
        self.qd[i] = state.qd
        self.reference[i] = reference
        self.planned[i] = planned
        self.torque[i] = torque
        self.action[i] = action
        self.icr[i] = state.icr
        self.loop_error[i] = state.loop_error
        self.damper_force[i] = info["damper_force"]
        self.clipped += info["action_clipped"]

    def finish(self, n: int, reason: str | None) -> dict:
        """The trial's dict after ``n`` recorded steps; ``reason`` is why it ended early, if it did.

        Keys: ``iteration``, ``steps``, ``completed``, ``termination_reason``, the arrays ``q``,
        ``q_measured``, ``qd`` (n, 6: artificial then bionic), ``reference``, ``planned``, ``error``
        (bionic reference - true angle) (n, 3), ``master_error`` (planned - artificial) (n, 3), ``torque``
        (n, 6), ``action`` (n, A), ``icr`` (n, 2), ``loop_error``, ``damper_force`` (n,), ``grid`` (the
        step indices of the 0.02 s grid), and the scalars ``rms_deg`` (E_RMS, bionic knee),
        ``rms_deg_joints`` and ``master_rms_deg_joints`` (dicts by joint), ``max_loop_error`` (m),
        ``actions_clipped``.
        """
        sl = slice(0, n)
        error = self.reference[sl] - self.q[sl, 3:]
        master_error = self.planned[sl] - self.q[sl, :3]
        grid = np.arange(self.grid_every - 1, n, self.grid_every)
        bionic = rms_deg(error[grid]) if grid.size else np.full(3, np.nan)
        master = rms_deg(master_error[grid]) if grid.size else np.full(3, np.nan)
        return {
            "iteration": self.iteration,
            "steps": n,
            "completed": reason is None and n == self.n_steps,
            "termination_reason": reason,
            "q": self.q[sl], "q_measured": self.q_measured[sl], "qd": self.qd[sl],
            "reference": self.reference[sl], "planned": self.planned[sl],
            "error": error, "master_error": master_error,
            "torque": self.torque[sl], "action": self.action[sl],
            "icr": self.icr[sl], "loop_error": self.loop_error[sl], "damper_force": self.damper_force[sl],
            "grid": grid,
            "rms_deg": float(bionic[1]),
            "rms_deg_joints": dict(zip(JOINTS, map(float, bionic), strict=True)),
            "master_rms_deg_joints": dict(zip(JOINTS, map(float, master), strict=True)),
            "max_loop_error": float(np.max(self.loop_error[sl])) if n else 0.0,
            "actions_clipped": self.clipped,
        }
