"""The raw PyBullet cost of a trial's own physics: its PyBullet commands recorded, then replayed in a tight loop.

The raw cost that the runner measures at its start (:func:`brhl_benchmarks.step_cost.raw_step_seconds`)
replays a trial of small random actions. The cost of a physics step depends on the state, though: a leg
that tracks the gait asks more of PyBullet's solver than one that hangs under random torques, and a
knee on its stop adds the stop's motor rows. This module measures the physics of a trial that actually
ran. While it runs, every PyBullet call that changes the simulation (the torque and motor commands and
``stepSimulation``) is recorded with its arguments; afterwards the state saved at the trial's start is
restored and the calls are issued again, with nothing between them but the one state read per control
step that the raw cost always includes (:func:`brhl_benchmarks.step_cost.raw_trial`). PyBullet is
deterministic, so the replay ends in the trial's final state bit for bit; :meth:`LastTrialPhysics.replay`
checks that, so the replayed physics is shown to be the trial's.

    probe = LastTrialPhysics(controller, env.unwrapped.sim, iterations)
    records = evaluate(probe, env, iterations)   # the last trial is recorded
    probe.replay()                               # {"physics_step_s": ..., "physics_identical": True}
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np
import pybullet as pb

COMMANDS = ("setJointMotorControlArray", "setJointMotorControl2", "stepSimulation", "resetJointState",
            "applyExternalForce")
"""The PyBullet calls that change the simulation, which a replay issues again."""


@contextmanager
def recording():
    """Record the :data:`COMMANDS` that any module makes through ``pybullet`` while the block runs.

    Yields the list that fills with ``(function, args, kwargs)``; list arguments are copied, so that a
    caller that reuses its list cannot change the record. The module's functions are restored on exit.
    """
    calls: list[tuple] = []
    originals = {name: getattr(pb, name) for name in COMMANDS}

    def logged(function):
        def call(*args, **kwargs):
            calls.append((function, [list(a) if type(a) is list else a for a in args],
                          {k: list(v) if type(v) is list else v for k, v in kwargs.items()}))
            return function(*args, **kwargs)
        return call

    for name, function in originals.items():
        setattr(pb, name, logged(function))
    try:
        yield calls
    finally:
        for name, function in originals.items():
            setattr(pb, name, function)


def replay(sim, calls: list[tuple]) -> tuple[float, int]:
    """Issue ``calls`` again on ``sim``'s client, with the raw state read after each control step.

    Returns the seconds it took and the control steps it covered (``stepSimulation`` calls / substeps).
    """
    cid, body, reads, links, substeps = sim.client, sim.body, sim._read_joints, sim._links, sim.substeps
    step, joint_states, link_states = pb.stepSimulation, pb.getJointStates, pb.getLinkStates
    physics_steps = 0
    start = time.perf_counter()
    for function, args, kwargs in calls:
        function(*args, **kwargs)
        if function is step:
            physics_steps += 1
            if physics_steps % substeps == 0:
                joint_states(body, reads, physicsClientId=cid)
                link_states(body, links, computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId=cid)
    return time.perf_counter() - start, physics_steps // substeps


def joint_states(sim) -> np.ndarray:
    """Every joint's angle and rate (n_joints, 2), to compare a replay's end with the trial's."""
    n = pb.getNumJoints(sim.body, physicsClientId=sim.client)
    states = pb.getJointStates(sim.body, range(n), physicsClientId=sim.client)
    return np.array([s[:2] for s in states], dtype=float)


class LastTrialPhysics:
    """A controller as it is, whose last trial of an evaluation is recorded for :meth:`replay`.

    It passes ``predict``, ``forget``, ``begin_trial`` and ``end_trial`` through to ``controller``
    (:func:`brhl_baselines.contract.evaluate` calls them). At the start of trial ``iterations`` it saves
    the physics state and starts recording; at its end it stops and keeps the final joint states.

    Args:
        controller: any controller of the evaluation contract.
        sim: the environment's :class:`brhl_gym.sim.BRHLSim` (``env.unwrapped.sim``); None records nothing.
        iterations: the evaluation's trial count; that trial is the one recorded.
    """

    def __init__(self, controller, sim, iterations: int) -> None:
        self.controller, self.sim, self.iterations = controller, sim, iterations
        self.predict = controller.predict
        self._trial, self._saved, self._calls, self._end, self._recording = 0, None, None, None, None

    def forget(self) -> None:
        """The controller's ``forget``, where it has one; the trial count starts again."""
        self._trial = 0
        forget = getattr(self.controller, "forget", None)
        if forget is not None:
            forget()

    def begin_trial(self) -> None:
        """The controller's ``begin_trial``; before the last trial, the state saved and the recording begun."""
        self._trial += 1
        begin = getattr(self.controller, "begin_trial", None)
        if begin is not None:
            begin()
        if self._trial == self.iterations and self.sim is not None:
            self._saved = self.sim.save()
            self._recording = recording()
            self._calls = self._recording.__enter__()

    def end_trial(self, trial: dict) -> None:
        """The recording ended and the final state kept (after the last trial); the controller's ``end_trial``."""
        if self._recording is not None:
            self.close()
            self._end = joint_states(self.sim)
        end = getattr(self.controller, "end_trial", None)
        if end is not None:
            end(trial)

    def close(self) -> None:
        """End a recording still in progress (an evaluation that raised), restoring PyBullet's functions."""
        if self._recording is not None:
            self._recording.__exit__(None, None, None)
            self._recording = None

    def replay(self) -> dict:
        """The recorded trial replayed raw: ``physics_step_s`` (s per control step) and ``physics_identical``.

        ``physics_identical``: the replay ended in the trial's final joint states bit for bit (NaN equal
        to NaN, for a trial that blew up). Empty if no trial was recorded.
        """
        if self._calls is None or self._end is None:
            return {}
        self.sim.restore(self._saved)
        seconds, steps = replay(self.sim, self._calls)
        identical = bool(np.array_equal(joint_states(self.sim), self._end, equal_nan=True))
        self.sim.remove(self._saved)
        self._saved = self._calls = None
        return {"physics_step_s": seconds / steps, "physics_identical": identical} if steps else {}
