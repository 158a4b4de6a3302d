"""Master-slave coordination: the bionic leg's reference is the artificial leg half a cycle earlier.

The paper's task (Section 2): theta_b(t + dT) -> theta_a(t) -> theta*(t). In ``"master"`` mode the
bionic reference at step n is the artificial leg's *measured* angles and velocities at step n - D
(D = dT / control period); before dT has passed in a trial it is the planned gait shifted by dT. In
``"planned"`` mode it is the planned gait shifted by dT throughout.
"""

from __future__ import annotations

import numpy as np

from brhl_gym.errors import expect
from brhl_gym.gait import GaitReference

REFERENCE_MODES = ("master", "planned")
"""Allowed values of the environment's ``reference`` argument."""


class SlaveReference:
    """The bionic leg's reference over one trial, with a preview of ``preview`` steps.

    Args:
        planned: the planned gait theta*(t).
        control_dt: control period (s).
        n_steps: steps per trial.
        delay_steps: D, the master-slave delay in control steps.
        mode: ``"master"`` or ``"planned"``.
        preview: how many steps ahead the reference is read; at most ``delay_steps`` in master mode.
    """

    def __init__(self, planned: GaitReference, control_dt: float, n_steps: int, delay_steps: int, mode: str,
                 preview: int) -> None:
        expect(mode in REFERENCE_MODES, "reference", mode, f"one of {REFERENCE_MODES}")
        expect(mode == "planned" or preview <= delay_steps, "delay", delay_steps * control_dt,
               f"at least the preview horizon ({preview * control_dt:.3f} s) when reference='master'")
        self.mode = mode
        self.delay_steps = delay_steps
        t = np.arange(n_steps + preview + 1) * control_dt - delay_steps * control_dt
        self._planned_q = planned.angles(t).tolist()
        self._planned_qd = planned.velocities(t).tolist()
        self.begin_trial()

    def begin_trial(self) -> None:
        """Forget the previous trial's master measurements."""
        self.q: list[list[float]] = list(self._planned_q)
        """Reference angles (rad) by step: ``q[n]`` is the list of bionic hip, knee, ankle at step n."""
        self.qd: list[list[float]] = list(self._planned_qd)
        """Reference velocities (rad/s) by step, like :attr:`q`."""

    def record_master(self, n: int, q: list[float], qd: list[float]) -> None:
        """Store the artificial leg's measured state at step ``n`` (lists of 3) as the reference of step n + D."""
        m = n + self.delay_steps
        if self.mode == "master" and m < len(self.q):
            self.q[m] = q
            self.qd[m] = qd
