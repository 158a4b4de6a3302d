"""The executor: a protocol's cells run serially, in a process pool or on Ray, each written as it finishes.

A cell that raises is recorded with ``status = "failed: ..."`` and the others go on; a worker process
that dies is recorded the same way after its cell was tried again alone. Cells of a scenario without
randomness are run for the protocol's proof seeds first; where those agree bit for bit, the other seeds'
cells are proved copies (:func:`copy_proved`), not runs.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from brhl_baselines.contract import evaluate
from brhl_baselines.lifted_cache import lifted_model
from brhl_benchmarks.entries import ENTRIES, resolve
from brhl_benchmarks.gait import gait_values
from brhl_benchmarks.overhead import LastTrialPhysics, physics_kind
from brhl_benchmarks.protocol import Cell, Protocol
from brhl_benchmarks.results import failed_row, finished_ok, same_cell, write_cell, write_copy
from brhl_benchmarks.scenarios import SCENARIOS
from brhl_gym.errors import ArgumentError
from brhl_gym.sim import reusing_clients

Finished = Callable[[Cell, tuple], None]
"""Called with each cell and its result (rows, arrays, physics) as soon as it finishes."""


def run_cell(cell: Cell) -> tuple[list[dict], dict, dict]:
    """Run one cell; its rows, the arrays of its first and last trial (for the figures), and its physics.

    The physics: the last trial's PyBullet commands replayed raw (``physics_step_s``, s per control
    step, and ``physics_identical``; :class:`brhl_benchmarks.overhead.LastTrialPhysics`), for the run's
    overhead factor.

    The physics also has ``cell_s``: the whole cell's wall time (s), its environment and controller made
    and its replay included, against which the rows' ``wall_s`` (the trials) show what a cell adds.

    Never raises: an error becomes one row with ``status = "failed: <type>: <message>"``.
    """
    start = time.perf_counter()
    try:
        # Gymnasium's passive checker looks at the first reset and step only, and is one wrapper more on every step
        env = SCENARIOS[cell.scenario].make(**{"disable_env_checker": True, **json.loads(cell.env_kwargs or "{}")})
        try:
            controller = resolve(cell.entry)(env)
            probe = LastTrialPhysics(env, cell.iterations)
            try:
                records = evaluate(controller, probe, cell.iterations, seed=cell.seed)
            finally:
                probe.stop()
            physics = probe.replay()
        finally:
            env.close()
    except Exception as exc:  # recorded, so that the other cells go on
        return [failed_row(cell, f"{type(exc).__name__}: {exc}")], {}, {}
    base = {"entry": cell.entry, "scenario": cell.scenario, "seed": cell.seed}
    rows = [{**base, "iteration": r.iteration, "rms_deg": r.rms_deg, "rms_all_deg": r.rms_all_deg,
             "peak_err_deg": r.peak_err_deg, "effort_rms_nm": r.effort_rms_nm, "wall_s": r.wall_s,
             "status": r.status} for r in records]
    arrays = {}
    for which, r in (("first", records[0]), ("last", records[-1])):
        arrays[f"{which}_time"] = (np.arange(r.trial["steps"]) + 1) * env.unwrapped.control_dt
        arrays[f"{which}_knee"] = r.trial["q"][:, 4]
        arrays[f"{which}_reference"] = r.trial["reference"][:, 1]
    gait = gait_values(records[-1].trial)  # a walking cell's last stride, for the board's gait table
    if gait is not None:
        arrays |= {f"gait_{k}": np.float64(v) for k, v in gait.items()}
    return rows, arrays, {**physics, "cell_s": time.perf_counter() - start}


_KEPT = None
"""This worker process's :func:`brhl_gym.sim.reusing_clients` block, entered once and left at its exit."""


def keep_clients() -> None:
    """Make this worker process reuse its closed simulators' PyBullet clients from now on (a pool initializer).

    A cell connects a client of its own otherwise, which costs more than resetting a kept one.
    """
    global _KEPT
    if _KEPT is None:
        _KEPT = reusing_clients()
        _KEPT.__enter__()


def run_cell_kept(cell: Cell) -> tuple[list[dict], dict, dict]:
    """:func:`run_cell` in a worker that keeps its clients (:func:`keep_clients`): a Ray task."""
    keep_clients()
    return run_cell(cell)


def progress_bar(total: int, initial: int):
    """A tqdm bar of trials on stderr, or a plain counter where tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is optional: a plain counter instead
        class Plain:
            n = initial

            def update(self, k: int) -> None:
                self.n += k
                print(f"brhl-bench: {self.n}/{total} trials", file=sys.stderr)

            def close(self) -> None:
                pass

        return Plain()
    return tqdm(total=total, initial=initial, unit="trial", desc="brhl-bench", smoothing=0.05)


def identifies_model(cell: Cell) -> bool:
    """Whether ``cell``'s controller identifies a lifted model when it is made (:attr:`Entry.identifies_model`)."""
    entry = ENTRIES.get(cell.entry)
    return entry is not None and entry.identifies_model


def cache_kinds(cells: list[Cell]) -> list[tuple[str, str]]:
    """(scenario, env_kwargs) of one cell per physics kind whose controller needs a lifted model."""
    kinds: dict[str, tuple[str, str]] = {}
    for cell in cells:
        if identifies_model(cell):
            kinds.setdefault(physics_kind(cell), (cell.scenario, cell.env_kwargs))
    return list(kinds.values())


def warm_cache(scenario: str, env_kwargs: str) -> None:
    """Identify norm-optimal ILC's lifted model of one physics kind into the cache (a pool job)."""
    try:
        env = SCENARIOS[scenario].make(**json.loads(env_kwargs or "{}"))
        try:
            lifted_model(env)
        finally:
            env.close()
    except Exception:  # noqa: BLE001  the cell itself will fail and record why
        return


def design(cells: list[Cell], workers: int) -> float:
    """Identify the lifted models that ``cells``' controllers need (:func:`cache_kinds`) before any cell runs.

    A controller's design (a tuned preset, a trained policy, an identified model) is made before the
    board; a model missing from the cache is identified here, ``workers`` kinds at a time, so that no cell
    waits for it and no cell's time includes it. Returns the seconds it took (0 where all were cached).
    """
    kinds = cache_kinds(cells)
    start = time.perf_counter()
    if workers <= 1 or len(kinds) <= 1:
        for kind in kinds:
            warm_cache(*kind)
    else:
        with ProcessPoolExecutor(min(workers, len(kinds))) as pool:
            list(pool.map(warm_cache, *zip(*kinds, strict=True)))
    return time.perf_counter() - start


def run_cells(cells: list[Cell], out, workers: int, executor: str = "process", ray_address: str | None = None,
              resume: bool = False, progress: bool = True) -> dict:
    """Run every cell not already done (with ``resume``), writing each as soon as it finishes.

    Returns ``skipped`` and ``run`` (the counts resumed and run) and ``cells_run`` (the cells run).
    """
    done = {c for c in cells if resume and finished_ok(out, c)}
    todo = [c for c in cells if c not in done]
    bar = progress_bar(sum(c.iterations for c in cells), sum(c.iterations for c in done)) if progress else None

    def finished(cell: Cell, result: tuple) -> None:
        write_cell(out, cell, *result)
        if bar is not None:
            bar.update(cell.iterations)

    try:
        if executor == "ray":
            run_ray(todo, finished, ray_address)
        elif workers <= 1:
            with reusing_clients():
                for cell in todo:
                    finished(cell, run_cell(cell))
        else:
            run_pool(todo, finished, workers)
    finally:
        if bar is not None:
            bar.close()
    return {"skipped": len(done), "run": len(todo), "cells_run": todo}


def copy_proved(out, protocol: Protocol, deferred: list[Cell], resume: bool) -> tuple[list[Cell], list[Cell]]:
    """Write each deferred cell as a copy where its scenario's proof seeds agree; (copied, still to run).

    A copy has the first proof seed's rows with its own seed and no wall time (NaN), the same arrays, and
    a ``<cell>.copy.json`` beside it naming the cells that proved it.
    """
    copied, rest = [], []
    proofs: dict[tuple[str, str], tuple[Cell, Cell, bool]] = {}  # one proof per entry and scenario
    for cell in deferred:
        if resume and finished_ok(out, cell):
            continue  # done before (a copy or a run)
        key = (cell.entry, cell.scenario)
        if key not in proofs:
            a, b = (cell.with_seed(s) for s in protocol.proof_seeds())
            proofs[key] = (a, b, same_cell(out, a, b))
        a, b, same = proofs[key]
        if same:
            write_copy(out, cell, (a, b))
            copied.append(cell)
        else:
            rest.append(cell)
    return copied, rest


def run_pool(cells: list[Cell], finished: Finished, workers: int) -> None:
    """Run cells in a process pool; a worker that dies is recorded as a failed cell and the others go on.

    When a worker dies the pool breaks and every cell in flight fails with it; each of those is run
    again alone, in a pool of its own, and recorded as failed only if its worker dies again.
    """
    broken = []
    with ProcessPoolExecutor(workers, initializer=keep_clients) as pool:
        pending = {pool.submit(run_cell, c): c for c in cells}
        try:
            while pending:
                complete, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in complete:
                    cell = pending.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken.append(cell)
                        continue
                    finished(cell, result)
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    for cell in broken:
        with ProcessPoolExecutor(1) as alone:
            try:
                result = alone.submit(run_cell, cell).result()
            except BrokenProcessPool:
                result = ([failed_row(cell, "the worker process died")], {}, {})
        finished(cell, result)


def run_ray(cells: list[Cell], finished: Finished, address: str | None) -> None:
    """Run cells as Ray tasks (a local Ray, or the cluster at ``address``); a task is retried on a lost node."""
    try:
        import ray
    except ImportError as exc:
        raise ArgumentError("--executor ray needs Ray: pip install 'brhl-gym[ray]'") from exc
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    remote = ray.remote(max_retries=3)(run_cell_kept)
    pending = {remote.remote(c): c for c in cells}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            finished(pending.pop(ref), ray.get(ref))

