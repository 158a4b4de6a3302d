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

With a ``bionic`` gait (the walking rig's fitted gait, :mod:`brhl_gym.gait_fit`), the bionic leg's own
angles along the same foot path differ from the artificial leg's by a known offset: the planned
reference is then bionic(t - dT), and the measured master's angles and rates get the offset
bionic(t - dT) - planned(t - dT) (and its rate) added.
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
        bionic: the bionic leg's planned gait at the artificial leg's phase, or None: the same as ``planned``.
    """

    def __init__(self, planned: GaitReference, control_dt: float, n_steps: int, delay_steps: int, mode: str,
                 preview: int, bionic: GaitReference | None = None) -> None:
        expect(mode in REFERENCE_MODES, "reference", mode, f"one of {REFERENCE_MODES}")
        expect(mode == "planned" or preview <= delay_steps, "delay", delay_steps * control_dt,
               f"at least the preview horizon ({preview * control_dt:.3f} s) when reference='{mode}'")
        self.mode = mode
        self.delay_steps = delay_steps
        self.n_steps = n_steps
        t = np.arange(n_steps + preview + 1) * control_dt - delay_steps * control_dt
        own = planned if bionic is None else bionic
        self.planned_q: list[list[float]] = own.angles(t).tolist()
        """theta*(t - dT) by step (rad): the reference of ``"planned"`` mode, and where every trial starts."""
        self.planned_qd: list[list[float]] = own.velocities(t).tolist()
        """d theta*(t - dT) / dt by step (rad/s)."""
        self.offset: tuple[list, list] | None = None
        """With a ``bionic`` gait: what is added to the master's measured angles and rates, by step."""
        if bionic is not None:
            self.offset = ((bionic.angles(t) - planned.angles(t)).tolist(),
                           (bionic.velocities(t) - planned.velocities(t)).tolist())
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
                    self.q[n], self.qd[n] = self._shifted(n, *previous[n + shift])

    def record_master(self, n: int, q: list[float], qd: list[float]) -> None:
        """Store the artificial leg's measured state at step ``n`` (lists of 3) as the reference of step n + D."""
        if self.mode == "planned":
            return
        m = n + self.delay_steps
        if m < len(self.q):
            self.q[m], self.qd[m] = (q, qd) if self.offset is None else self._shifted(m, q, qd)
        if self._measured is not None:
            self._measured[n] = (q, qd)

    def _shifted(self, m: int, q: list[float], qd: list[float]) -> tuple[list[float], list[float]]:
        """The master's measured angles and rates as the bionic reference of step ``m`` (the offset added)."""
        if self.offset is None:
            return q, qd
        dq, dqd = self.offset[0][m], self.offset[1][m]
        return [a + b for a, b in zip(q, dq, strict=True)], [a + b for a, b in zip(qd, dqd, strict=True)]
