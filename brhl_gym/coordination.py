"""Master-slave coordination: the bionic leg's reference is the artificial leg half a cycle earlier.

The paper's task (Section 2): theta_b(t + dT) -> theta_a(t) -> theta*(t). The bionic reference at step n
is the artificial leg's *measured* angles and velocities at step n - D (D = dT / control period). Each
trial starts from the same state, so for its first D steps (t < dT) the artificial leg of this trial has
not been measured yet; the three modes differ there:

- ``"master"``: the planned gait theta*(t - dT) for t < dT, then the artificial leg measured at t - dT;
- ``"master_previous"``: for t < dT, the artificial leg measured in the previous trial at t - dT + T
  (theta*(t - dT) in an experiment's first trial, or where that trial ended early); then as ``"master"``;
- ``"planned"``: theta*(t - dT) throughout.

``"master_previous"`` is what theta_b(t + dT) -> theta_a(t) asks across trials in repetitive walking,
where the stride before ends where this one begins.
"""

from __future__ import annotations

import numpy as np

from brhl_gym.errors import expect
from brhl_gym.gait import GaitReference

REFERENCE_MODES = ("master", "master_previous", "planned")
"""Allowed values of the environment's ``reference`` argument."""


class SlaveReference:
    """The bionic leg's reference over one trial, with a preview of ``preview`` steps.

    Args:
        planned: the planned gait theta*(t).
        control_dt: control period (s).
        n_steps: steps per trial.
        delay_steps: D, the master-slave delay in control steps.
        mode: ``"master"``, ``"master_previous"`` or ``"planned"`` (see the module docstring).
        preview: how many steps ahead the reference is read; at most ``delay_steps`` in the master modes.
    """

    def __init__(self, planned: GaitReference, control_dt: float, n_steps: int, delay_steps: int, mode: str,
                 preview: int) -> None:
        expect(mode in REFERENCE_MODES, "reference", mode, f"one of {REFERENCE_MODES}")
        expect(mode == "planned" or preview <= delay_steps, "delay", delay_steps * control_dt,
               f"at least the preview horizon ({preview * control_dt:.3f} s) when reference='{mode}'")
        self.mode = mode
        self.delay_steps = delay_steps
        self.n_steps = n_steps
        t = np.arange(n_steps + preview + 1) * control_dt - delay_steps * control_dt
        self.planned_q: list[list[float]] = planned.angles(t).tolist()
        """theta*(t - dT) by step (rad): the reference of ``"planned"`` mode, and where every trial starts."""
        self.planned_qd: list[list[float]] = planned.velocities(t).tolist()
        """d theta*(t - dT) / dt by step (rad/s)."""
        self._measured: list | None = None  # this trial's master measurements by step, in master_previous mode
        self.forget()

    def forget(self) -> None:
        """Start a new experiment: no previous trial to take the first half-period from."""
        self._measured = None
        self.begin_trial()

    def begin_trial(self) -> None:
        """Start a trial: the reference before any of its master measurements (see the module docstring)."""
        self.q: list[list[float]] = list(self.planned_q)
        """Reference angles (rad) by step: ``q[n]`` is the list of bionic hip, knee, ankle at step n."""
        self.qd: list[list[float]] = list(self.planned_qd)
        """Reference velocities (rad/s) by step, like :attr:`q`."""
        if self.mode != "master_previous":
            return
        previous, self._measured = self._measured, [None] * (self.n_steps + 1)
        if previous is not None:
            shift = self.n_steps - self.delay_steps
            for n in range(self.delay_steps):
                if previous[n + shift] is not None:  # a trial that ended early leaves the plan in place
                    self.q[n], self.qd[n] = previous[n + shift]

    def record_master(self, n: int, q: list[float], qd: list[float]) -> None:
        """Store the artificial leg's measured state at step ``n`` (lists of 3) as the reference of step n + D."""
        if self.mode == "planned":
            return
        m = n + self.delay_steps
        if m < len(self.q):
            self.q[m] = q
            self.qd[m] = qd
        if self._measured is not None:
            self._measured[n] = (q, qd)
