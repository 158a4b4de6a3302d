"""What the runner's cells cost against the raw PyBullet physics they ask for: the overhead factor.

Two raw costs per physics kind (environment and actuator options):

- the cost of a trial of small random actions replayed raw (:func:`raw_step_seconds`: the torque commands
  and ``stepSimulation`` of every substep and one state read per control step, nothing else), measured
  at a run's start and end; and
- each cell's own physics: while the cell's last trial runs, every PyBullet call it makes on the
  simulation, the commands that change it (:data:`COMMANDS`) and the queries that read it
  (:data:`QUERIES`: the state read of each control step, the knee stop's and the damper's reads within
  it, the walking rig's contacts), is recorded with its arguments (:class:`LastTrialPhysics`, a wrapper
  of the cell's environment, beside the controller, not inside it); afterwards the state saved at the
  trial's start is restored and the calls are issued again in a tight loop (:func:`replay`): what
  PyBullet itself spent on the trial, without the Python around it. PyBullet is deterministic, so the
  replay ends in the trial's final state bit for bit, which is checked.

The overhead factor is wall time x workers / the physics of the cells run (:func:`physics_overhead`).
"""

from __future__ import annotations

import json
import math
import os
import time
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet as pb

from brhl_benchmarks.protocol import Cell, canonical_env_kwargs
from brhl_benchmarks.provenance import cpu_name
from brhl_benchmarks.results import atomic_write, read_cell, read_physics
from brhl_benchmarks.scenarios import SCENARIOS

COMMANDS = ("setJointMotorControlArray", "setJointMotorControl2", "stepSimulation", "resetJointState",
            "applyExternalForce")
"""The PyBullet calls that change the simulation, which a replay issues again."""
QUERIES = ("getJointState", "getJointStates", "getLinkState", "getLinkStates", "getContactPoints")
"""The PyBullet calls that read the simulation during a step, which a replay issues again too."""
RECORDED = COMMANDS + QUERIES


@contextmanager
def recording():
    """Record the :data:`COMMANDS` and :data:`QUERIES` that any module makes through ``pybullet`` in the block.

    Yields the list that fills with ``(function, args, kwargs)``; list arguments are copied, so that a
    caller that reuses its list cannot change the record. The module's functions are restored on exit.
    """
    calls: list[tuple] = []
    originals = {name: getattr(pb, name) for name in RECORDED}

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
    """Issue ``calls`` again on ``sim``'s client, in their order, queries included.

    Returns the seconds it took and the control steps it covered (``stepSimulation`` calls / substeps).
    """
    step = pb.stepSimulation
    physics_steps = sum(function is step for function, _, _ in calls)
    start = time.perf_counter()
    for function, args, kwargs in calls:
        function(*args, **kwargs)
    return time.perf_counter() - start, physics_steps // sim.substeps


def joint_states(sim) -> np.ndarray:
    """Every joint's angle and rate (n_joints, 2), to compare a replay's end with the trial's."""
    n = pb.getNumJoints(sim.body, physicsClientId=sim.client)
    states = pb.getJointStates(sim.body, range(n), physicsClientId=sim.client)
    return np.array([s[:2] for s in states], dtype=float)


class LastTrialPhysics(gym.Wrapper):
    """An environment as it is, whose trial ``iterations`` (counted by resets) is recorded for :meth:`replay`.

    At that trial's reset it saves the physics state and starts recording; at its last step it stops and
    keeps the final joint states. The controller sees the same observations and calls as without it.

    Args:
        env: the cell's environment; one without a ``BRHLSim`` (``env.unwrapped.sim``) records nothing.
        iterations: the trial to record (1-based).
    """

    def __init__(self, env: gym.Env, iterations: int) -> None:
        super().__init__(env)
        self.sim = getattr(env.unwrapped, "sim", None)
        self.iterations = iterations
        self._trial, self._saved, self._calls, self._end, self._recording = 0, None, None, None, None

    def reset(self, *, seed=None, options=None):
        """The environment's reset; before the recorded trial, the state saved and the recording begun."""
        self.stop()
        out = self.env.reset(seed=seed, options=options)
        self._trial += 1
        if self._trial == self.iterations and self.sim is not None:
            self._saved = self.sim.save()
            self._recording = recording()
            self._calls = self._recording.__enter__()
        return out

    def step(self, action):
        """The environment's step; after the recorded trial's last step, the recording ended."""
        out = self.env.step(action)
        if self._recording is not None and (out[2] or out[3]):
            self.stop()
            self._end = joint_states(self.sim)
        return out

    def stop(self) -> None:
        """End a recording still in progress (a trial that raised), restoring PyBullet's functions."""
        if self._recording is not None:
            self._recording.__exit__(None, None, None)
            self._recording = None

    def close(self) -> None:
        """Stop any recording, then close the environment."""
        self.stop()
        super().close()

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


def raw_trial(sim, torques: np.ndarray) -> float:
    """Seconds for one trial of raw PyBullet calls with the recorded torques (n_steps, 6)."""
    cid, body, joints, links = sim.client, sim.body, sim.actuated, sim.read_links
    reads = sim.read_joints
    substeps = sim.substeps
    commands = [list(map(float, row)) for row in torques]
    start = time.perf_counter()
    for forces in commands:
        for _ in range(substeps):
            pb.setJointMotorControlArray(body, joints, pb.TORQUE_CONTROL, forces=forces, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
        pb.getJointStates(body, reads, physicsClientId=cid)
        pb.getLinkStates(body, links, computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId=cid)
    return time.perf_counter() - start


def recorded_torques(env, actions: np.ndarray, seed: int = 0) -> np.ndarray:
    """The joint torques (n, 6) of one trial of ``actions`` from ``reset(seed)``, up to an early end."""
    raw = env.unwrapped
    raw.reset(seed=seed)
    torques = []
    for a in actions:
        _, _, terminated, truncated, info = raw.step(a)
        torques.append(info["torque"])
        if terminated or truncated:
            break
    return np.array(torques)


def raw_step_seconds(env, trials: int = 5, seed: int = 0) -> float:
    """The raw PyBullet cost of one control step of ``env`` (s): the median over ``trials`` replays.

    One trial of small random actions records the joint torques (:func:`recorded_torques`);
    :func:`raw_trial` replays them. A trial that ends early (a fall on the walking rig) is replayed up to
    there.
    """
    raw = env.unwrapped
    actions = np.random.default_rng(seed).uniform(-0.3, 0.3, (raw.n_steps, 3)).astype(np.float32)
    torques = recorded_torques(env, actions, seed)
    times = []
    for _ in range(trials):
        raw.reset()
        times.append(raw_trial(raw.sim, torques) / len(torques))
    return float(np.median(times))


def physics_kind(cell: Cell) -> str:
    """What sets a cell's physics cost: its environment, actuator options and the further env arguments."""
    scenario = SCENARIOS[cell.scenario]
    options = {**scenario.env_kwargs, **json.loads(cell.env_kwargs or "{}")}
    return scenario.env_id + (" " + canonical_env_kwargs(options) if options else "")


def raw_costs(cells: list[Cell]) -> dict[str, dict]:
    """Per physics kind of ``cells``: the raw control-step cost (s, :func:`raw_step_seconds`) and a trial's steps.

    Measured on one scenario of each kind.
    """
    out = {}
    for cell in cells:
        kind = physics_kind(cell)
        if kind not in out:
            env = SCENARIOS[cell.scenario].make(**json.loads(cell.env_kwargs or "{}"))
            try:
                out[kind] = {"step_s": raw_step_seconds(env), "steps_per_trial": env.unwrapped.n_steps}
            finally:
                env.close()
    return out


def machine_key() -> str:
    """This machine as far as a raw cost depends on it: CPU model and count, PyBullet's version and build."""
    return f"{cpu_name()} ({os.cpu_count()} cores); pybullet {pb.getAPIVersion()} {metadata.version('pybullet')}"


def cached_costs(path: Path, cells: list[Cell]) -> dict[str, dict] | None:
    """The raw costs of ``cells``' kinds measured by an earlier run on this machine (:func:`save_costs`), or None.

    None where the file is missing or unreadable, was written on another machine, or lacks one of the kinds.
    """
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("machine") != machine_key():
        return None
    kinds = data.get("kinds", {})
    wanted = {physics_kind(c) for c in cells}
    return {k: kinds[k] for k in wanted} if wanted <= set(kinds) else None


def save_costs(path: Path, costs: dict[str, dict]) -> None:
    """Keep ``costs`` (:func:`raw_costs`) for this machine's next runs, beside the kinds kept before."""
    kept = {}
    try:
        old = json.loads(path.read_text())
        if old.get("machine") == machine_key():
            kept = old.get("kinds", {})
    except (OSError, ValueError, AttributeError):
        pass
    kinds = kept | {k: {"step_s": v["step_s"], "steps_per_trial": v["steps_per_trial"]} for k, v in costs.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, json.dumps({"machine": machine_key(), "kinds": kinds}, indent=1).encode())


def lower_of(start: dict[str, dict], end: dict[str, dict]) -> dict[str, dict]:
    """Per kind, the lower of two :func:`raw_costs` measurements, both kept (``step_s_start``, ``step_s_end``).

    A burst of other work on the machine at one of them (seen: a raw step measured at twice its cost)
    must not make the overhead factor look small.
    """
    return {kind: {**c, "step_s": min(c["step_s"], end[kind]["step_s"]), "step_s_start": c["step_s"],
                   "step_s_end": end[kind]["step_s"]} for kind, c in start.items()}


def longest_first(cells: list[Cell], costs: dict[str, dict]) -> list[Cell]:
    """``cells`` ordered by their physics cost, dearest first, so that no long cell starts last."""
    def cost(c: Cell) -> float:
        k = costs[physics_kind(c)]
        return c.iterations * k["steps_per_trial"] * k["step_s"]
    return sorted(cells, key=cost, reverse=True)


def physics_overhead(cells_run: list[Cell], costs: dict[str, dict], wall_s: float, workers: int, out) -> dict:
    """The run's overhead factor: wall time x workers / (control steps simulated x their raw cost), two ways.

    The steps are every trial's full length (a trial that blew up counts whole: the factor errs high);
    the wall time is from the start (the raw-cost measurement included) to the last cell.

    - ``overhead_factor``: the raw cost per kind measured on a trial of random actions, the lower of the
      measurements at the run's start and end (``raw_step_us_start``, ``_end``).
    - ``overhead_factor_replayed``: each cell's own physics, its last trial's PyBullet commands replayed
      raw and standing for all its trials; a cell without a replay (failed) counts at the random-action
      cost. ``raw_step_us_replayed``: per kind, the mean of the cells' replays; ``replays_identical``: how
      many replays ended in their trial's state bit for bit.
    - where the rest went: ``trials_s``, the trials' own wall time (the rows' ``wall_s``: steps, resets and
      the controllers' updates between trials), and ``cells_s``, the cells' whole time (their environments
      and controllers made, their replays); wall time x workers beyond ``cells_s`` is the runner's
      (starting workers, scheduling, writing, idle workers at the end).
    """
    physics = replayed = cells_s = 0.0
    per_kind: dict[str, list[float]] = {}
    identical = replays = 0
    for c in cells_run:
        kind = physics_kind(c)
        cost = costs[kind]
        steps = c.iterations * cost["steps_per_trial"]
        physics += steps * cost["step_s"]
        replay_ = read_physics(out, c)
        cells_s += replay_.get("cell_s", 0.0)
        if "physics_step_s" in replay_:
            per_kind.setdefault(kind, []).append(replay_["physics_step_s"])
            replays += 1
            identical += bool(replay_.get("physics_identical"))
            replayed += steps * replay_["physics_step_s"]
        else:
            replayed += steps * cost["step_s"]
    trials_s = sum(r["wall_s"] for c in cells_run for r in (read_cell(out, c) or ())
                   if isinstance(r.get("wall_s"), float) and math.isfinite(r["wall_s"]))
    measured = {f"raw_step_us_{when}": {k: round(v[f"step_s_{when}"] * 1e6, 1) for k, v in costs.items()}
                for when in ("start", "end")}
    return {"raw_step_us": {k: round(v["step_s"] * 1e6, 1) for k, v in costs.items()}, **measured,
            "raw_step_us_replayed": {k: round(float(np.mean(v)) * 1e6, 1) for k, v in per_kind.items()},
            "workers": workers, "cells_run": len(cells_run), "replays": replays, "replays_identical": identical,
            "trials_s": round(trials_s, 3), "cells_s": round(cells_s, 3), "physics_s": round(physics, 3),
            "physics_replayed_s": round(replayed, 3), "cells_wall_s": round(wall_s, 3),
            "overhead_factor": round(wall_s * workers / physics, 2) if physics > 0 else None,
            "overhead_factor_replayed": round(wall_s * workers / replayed, 2) if replayed > 0 else None}
