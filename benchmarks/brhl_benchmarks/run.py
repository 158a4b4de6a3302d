"""``brhl-bench``: the leaderboard runner. Entries x scenarios x seeds x iterations, resumable and parallel.

Each cell (entry, scenario, seed) is one experiment of K iterations through the common evaluator. A
finished cell is written at once and atomically to ``OUT/cells/`` (a temporary file renamed into
place), so an interrupt or a killed process loses at most the cells in flight and ``--resume`` skips
what is done; a cell file that is truncated or corrupted is detected and the cell recomputed. A cell
that raises is recorded with ``status = "failed: ..."`` and the others go on. At the end the cells are
merged into ``OUT/results.csv`` and the report is written (:mod:`brhl_benchmarks.report`).

    brhl-bench                       # the default protocol (every entry and scenario, 5 seeds, K = 30)
    brhl-bench --entries pd,open_closed_ilc --scenarios nominal --seeds 0,1 --iterations 5 --out runs/x
    brhl-bench --full                # 10 seeds, K = 50
    brhl-bench --entries mypkg.mymodule:make_controller,pd --env-kwargs '{"period": 1.0}'

An entry is a built-in name, a name registered by an installed distribution, or ``module:callable``
(:mod:`brhl_benchmarks.entries`). The report goes to stdout, progress and failures to stderr; the exit
status is 0 when every cell succeeded, 1 when some cell failed, 2 for a usage error. :func:`run` is
the same for Python callers: it returns the report's data instead of an exit status.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import numpy as np

from brhl_gym.errors import ArgumentError

COLUMNS = ("entry", "scenario", "seed", "iteration", "rms_deg", "rms_all_deg", "peak_err_deg", "effort_rms_nm",
           "wall_s", "status")
"""Columns of ``results.csv`` and of every cell file."""
DEFAULT_SEEDS = (0, 1, 2, 3, 4)
FULL_SEEDS = tuple(range(10))
DEFAULT_ITERATIONS = 30
FULL_ITERATIONS = 50


@dataclass(frozen=True)
class Cell:
    """One experiment: an entry in a scenario with a seed, for ``iterations`` trials."""

    entry: str
    scenario: str
    seed: int
    iterations: int
    env_kwargs: str = ""
    """Further ``gym.make`` arguments for every scenario, as canonical JSON ("" for none)."""

    @property
    def name(self) -> str:
        """The cell's file stem; other env arguments give other files, so a resume never mixes them."""
        stem = f"{quote(self.entry, safe='')}__{self.scenario}__{self.seed}"
        if self.env_kwargs:
            stem += "__env-" + hashlib.sha256(self.env_kwargs.encode()).hexdigest()[:12]
        return stem


@dataclass(frozen=True)
class Protocol:
    """Entries x scenarios x seeds x iterations."""

    entries: tuple[str, ...]
    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    iterations: int
    env_kwargs: str = ""
    """Further ``gym.make`` arguments for every scenario, as canonical JSON (:func:`canonical_env_kwargs`)."""

    def cells(self) -> list[Cell]:
        """Every cell, in report order.

        An entry runs only in the scenarios it applies to (:func:`brhl_benchmarks.entries.applies`).
        """
        from brhl_benchmarks.entries import applies

        return [Cell(e, s, seed, self.iterations, self.env_kwargs)
                for e in self.entries for s in self.scenarios if applies(e, s) for seed in self.seeds]


def canonical_env_kwargs(kwargs: dict) -> str:
    """``kwargs`` as the canonical JSON that :class:`Cell` carries ("" for none)."""
    return json.dumps(kwargs, sort_keys=True, separators=(",", ":")) if kwargs else ""


def run_cell(cell: Cell) -> tuple[list[dict], dict, dict]:
    """Run one cell; its rows, the arrays of its first and last trial (for the figures), and its physics.

    The physics: the last trial's PyBullet commands replayed raw (``physics_step_s``, s per control
    step, and ``physics_identical``, whether the replay ended in the trial's state bit for bit;
    :mod:`brhl_benchmarks.physics_replay`), for the run's overhead factor.

    Never raises: an error becomes one row with ``status = "failed: <type>: <message>"``.
    """
    import brhl_gym  # noqa: F401
    from brhl_baselines.contract import evaluate
    from brhl_benchmarks.entries import resolve
    from brhl_benchmarks.physics_replay import LastTrialPhysics
    from brhl_benchmarks.scenarios import make_env

    base = {"entry": cell.entry, "scenario": cell.scenario, "seed": cell.seed}
    try:
        env = make_env(cell.scenario, **json.loads(cell.env_kwargs or "{}"))
        try:
            probe = LastTrialPhysics(resolve(cell.entry)(env), getattr(env.unwrapped, "sim", None), cell.iterations)
            try:
                records = evaluate(probe, env, cell.iterations, seed=cell.seed)
            finally:
                probe.close()
            physics = probe.replay()
        finally:
            env.close()
    except Exception as exc:  # recorded, so that the other cells go on
        row = {**base, "iteration": 0, **{c: math.nan for c in COLUMNS[4:9]},
               "status": f"failed: {type(exc).__name__}: {exc}".replace("\n", " ")}
        return [row], {}, {}
    rows = [{**base, "iteration": r.iteration, "rms_deg": r.rms_deg, "rms_all_deg": r.rms_all_deg,
             "peak_err_deg": r.peak_err_deg, "effort_rms_nm": r.effort_rms_nm, "wall_s": r.wall_s,
             "status": r.status} for r in records]
    arrays = {}
    for which, r in (("first", records[0]), ("last", records[-1])):
        arrays[f"{which}_time"] = (np.arange(r.trial["steps"]) + 1) * env.unwrapped.control_dt
        arrays[f"{which}_knee"] = r.trial["q"][:, 4]
        arrays[f"{which}_reference"] = r.trial["reference"][:, 1]
    return rows, arrays, physics


def _csv_text(rows: Iterable[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_cell(out: Path, cell: Cell, rows: list[dict], arrays: dict, physics: dict | None = None,
               copy_of: dict | None = None) -> None:
    """Write a finished cell atomically: the arrays and physics first, then the rows (whose file marks it done).

    ``physics``: the cell's replayed physics (:func:`run_cell`), written as ``<cell>.physics.json``.
    ``copy_of``: for a proved copy (:func:`copy_proved`), the record written as ``<cell>.copy.json``
    before the rows; a cell that ran loses any such record left from before, a copy any physics record.
    """
    cells = out / "cells"
    cells.mkdir(parents=True, exist_ok=True)
    marker = cells / f"{cell.name}.copy.json"
    if copy_of is not None:
        _atomic_write(marker, json.dumps(copy_of).encode())
    else:
        marker.unlink(missing_ok=True)
    physics_file = cells / f"{cell.name}.physics.json"
    if physics:
        _atomic_write(physics_file, json.dumps(physics).encode())
    else:
        physics_file.unlink(missing_ok=True)
    if arrays:
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        _atomic_write(cells / f"{cell.name}.npz", buf.getvalue())
    _atomic_write(cells / f"{cell.name}.csv", _csv_text(rows).encode())


def parse_rows(text: str) -> list[dict]:
    """Rows of a results CSV, typed."""
    rows = []
    for raw in csv.DictReader(io.StringIO(text)):
        row = {"entry": raw["entry"], "scenario": raw["scenario"], "seed": int(raw["seed"]),
               "iteration": int(raw["iteration"]), "status": raw["status"]}
        for c in COLUMNS[4:9]:
            row[c] = float(raw[c])
        rows.append(row)
    return rows


def read_cell(out: Path, cell: Cell) -> list[dict] | None:
    """A finished cell's rows, or None if it is missing, truncated or corrupted (then it is recomputed)."""
    path = out / "cells" / f"{cell.name}.csv"
    try:
        text = path.read_text()
        if not text.startswith(",".join(COLUMNS) + "\n") or not text.endswith("\n"):
            return None
        rows = parse_rows(text)
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        return None
    ident = {(r["entry"], r["scenario"], r["seed"]) for r in rows}
    if ident != {(cell.entry, cell.scenario, cell.seed)}:
        return None
    failed = len(rows) == 1 and rows[0]["status"].startswith("failed")
    if not failed and [r["iteration"] for r in rows] != list(range(1, cell.iterations + 1)):
        return None
    return rows


def _progress(total: int, initial: int):
    try:
        from tqdm import tqdm

        return tqdm(total=total, initial=initial, unit="trial", desc="brhl-bench", smoothing=0.05)
    except ImportError:  # tqdm is optional: a plain counter instead
        class Plain:
            n = initial

            def update(self, k: int) -> None:
                self.n += k
                print(f"brhl-bench: {self.n}/{total} trials", file=sys.stderr)

            def close(self) -> None:
                pass

        return Plain()


def physics_kind(cell: Cell) -> str:
    """What sets a cell's physics cost: its environment, actuator options and the further env arguments."""
    from brhl_benchmarks.scenarios import ENV_OPTIONS, env_id

    options = {**ENV_OPTIONS.get(cell.scenario, {}), **json.loads(cell.env_kwargs or "{}")}
    return env_id(cell.scenario) + (" " + canonical_env_kwargs(options) if options else "")


def raw_costs(cells: list[Cell]) -> dict[str, dict]:
    """Per physics kind of ``cells``: the raw PyBullet control-step cost (s) and the steps of a trial.

    Measured here, at the run's start (:func:`brhl_benchmarks.step_cost.raw_step_seconds`), on one
    scenario of each kind.
    """
    from brhl_benchmarks.scenarios import make_env
    from brhl_benchmarks.step_cost import raw_step_seconds

    out = {}
    for cell in cells:
        kind = physics_kind(cell)
        if kind not in out:
            env = make_env(cell.scenario, **json.loads(cell.env_kwargs or "{}"))
            try:
                out[kind] = {"step_s": raw_step_seconds(env), "steps_per_trial": env.unwrapped.n_steps}
            finally:
                env.close()
    return out


def longest_first(cells: list[Cell], costs: dict[str, dict]) -> list[Cell]:
    """``cells`` ordered by their physics cost, dearest first, so that no long cell starts last."""
    def cost(c: Cell) -> float:
        k = costs[physics_kind(c)]
        return c.iterations * k["steps_per_trial"] * k["step_s"]
    return sorted(cells, key=cost, reverse=True)


def cache_kinds(cells: list[Cell]) -> list[tuple[str, str]]:
    """(scenario, env_kwargs) of one cell per physics kind whose norm-optimal ILC needs a lifted model."""
    kinds: dict[str, tuple[str, str]] = {}
    for cell in cells:
        if cell.entry == "norm_optimal_ilc":
            kinds.setdefault(physics_kind(cell), (cell.scenario, cell.env_kwargs))
    return list(kinds.values())


def warm_cache(scenario: str, env_kwargs: str) -> None:
    """Identify norm-optimal ILC's lifted model of one physics kind into the cache (a pool job)."""
    from brhl_baselines.lifted_cache import lifted_model
    from brhl_benchmarks.scenarios import make_env

    try:
        env = make_env(scenario, **json.loads(env_kwargs or "{}"))
        try:
            lifted_model(env)
        finally:
            env.close()
    except Exception:  # noqa: BLE001  the cell itself will fail and record why
        return


def finished_ok(out: Path, cell: Cell) -> bool:
    """Whether ``cell`` is finished in ``out`` and did not fail (a failed cell is tried again)."""
    rows = read_cell(out, cell)
    return rows is not None and not rows[0]["status"].startswith("failed")


def run_cells(cells: list[Cell], out: Path, workers: int, executor: str = "process",
              ray_address: str | None = None, resume: bool = False, progress: bool = True) -> dict[str, int]:
    """Run every cell not already done (with ``resume``), writing each as soon as it finishes."""
    done = {c for c in cells if resume and finished_ok(out, c)}
    todo = [c for c in cells if c not in done]
    bar = _progress(sum(c.iterations for c in cells), sum(c.iterations for c in done)) if progress else None

    def finished(cell: Cell, result: tuple[list[dict], dict]) -> None:
        write_cell(out, cell, *result)
        if bar is not None:
            bar.update(cell.iterations)

    try:
        if executor == "ray":
            _run_ray(todo, finished, ray_address)
        elif workers <= 1:
            for cell in todo:
                finished(cell, run_cell(cell))
        else:
            _run_pool(todo, finished, workers)
    finally:
        if bar is not None:
            bar.close()
    return {"skipped": len(done), "run": len(todo), "cells_run": todo}


def proof_seeds(protocol: Protocol) -> tuple[int, ...]:
    """The seeds whose cells must agree bit for bit before a scenario without randomness is run once."""
    return protocol.seeds[:2] if len(protocol.seeds) > 2 else ()


def deferred_cells(protocol: Protocol, cells: list[Cell]) -> list[Cell]:
    """The cells that may be copies: other seeds of scenarios without disturbances (nothing drawn from a seed)."""
    from brhl_benchmarks.scenarios import SCENARIOS

    proof = proof_seeds(protocol)
    return [c for c in cells if proof and SCENARIOS[c.scenario] == () and c.seed not in proof]


def _same_cell(out: Path, a: Cell, b: Cell) -> bool:
    """Whether two finished cells have bit-identical rows (seed and wall time aside) and arrays."""
    ra, rb = read_cell(out, a), read_cell(out, b)
    if ra is None or rb is None or any(r["status"] != "ok" and not r["status"].startswith("terminated")
                                       for r in ra + rb):
        return False
    strip = [{k: v for k, v in r.items() if k not in ("seed", "wall_s")} for r in ra], \
        [{k: v for k, v in r.items() if k not in ("seed", "wall_s")} for r in rb]
    if repr(strip[0]) != repr(strip[1]):  # repr: bit for bit, NaN equal to NaN
        return False
    pa, pb = out / "cells" / f"{a.name}.npz", out / "cells" / f"{b.name}.npz"
    with np.load(pa) as xa, np.load(pb) as xb:
        return set(xa) == set(xb) and all(np.array_equal(xa[k], xb[k]) for k in xa)


def copy_proved(out: Path, protocol: Protocol, deferred: list[Cell], resume: bool) -> tuple[list[Cell], list[Cell]]:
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
            a, b = (Cell(cell.entry, cell.scenario, s, cell.iterations, cell.env_kwargs) for s in proof_seeds(protocol))
            proofs[key] = (a, b, _same_cell(out, a, b))
        a, b, same = proofs[key]
        if not same:
            rest.append(cell)
            continue
        rows = [{**r, "seed": cell.seed, "wall_s": math.nan} for r in read_cell(out, a)]
        with np.load(out / "cells" / f"{a.name}.npz") as arrays:
            write_cell(out, cell, rows, dict(arrays), copy_of={"copy_of": a.name, "proved_by": [a.name, b.name]})
        copied.append(cell)
    return copied, rest


def _run_pool(cells: list[Cell], finished, workers: int) -> None:
    """Run cells in a process pool; a worker that dies is recorded as a failed cell and the others go on.

    When a worker dies the pool breaks and every cell in flight fails with it; each of those is run
    again alone, in a pool of its own, and recorded as failed only if its worker dies again.
    """
    broken = []
    with ProcessPoolExecutor(workers) as pool:
        # the lifted models first, each identified once by one worker while the others run cells; the
        # norm-optimal cells that need them last, so that they find them cached
        for scenario, env_kwargs in cache_kinds(cells):
            pool.submit(warm_cache, scenario, env_kwargs)
        queue = sorted(cells, key=lambda c: c.entry == "norm_optimal_ilc")  # stable: dearest first otherwise
        pending = {pool.submit(run_cell, c): c for c in queue}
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
                row = {"entry": cell.entry, "scenario": cell.scenario, "seed": cell.seed, "iteration": 0,
                       **{c: math.nan for c in COLUMNS[4:9]}, "status": "failed: the worker process died"}
                result = ([row], {}, {})
        finished(cell, result)


def _run_ray(cells: list[Cell], finished, address: str | None) -> None:
    try:
        import ray
    except ImportError as exc:
        raise ArgumentError("--executor ray needs Ray: pip install 'brhl-gym[ray]'") from exc
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    remote = ray.remote(run_cell)
    pending = {remote.remote(c): c for c in cells}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            finished(pending.pop(ref), ray.get(ref))


def merge(out: Path, cells: list[Cell]) -> list[dict]:
    """All rows of the protocol's cells, in report order, written to ``OUT/results.csv``."""
    rows = []
    for cell in cells:
        cell_rows = read_cell(out, cell)
        if cell_rows is None:
            raise RuntimeError(f"cell {cell.name} is missing from {out / 'cells'}")
        rows.extend(cell_rows)
    _atomic_write(out / "results.csv", _csv_text(rows).encode())
    return rows


def _names(kind: str, allowed: Iterable[str]):
    allowed = list(allowed)

    def parse(text: str) -> tuple[str, ...]:
        names = tuple(n.strip() for n in text.split(",") if n.strip())
        unknown = [n for n in names if n not in allowed]
        if unknown or not names:
            raise argparse.ArgumentTypeError(f"unknown {kind} {unknown or text!r}; valid {kind}: {', '.join(allowed)}")
        return names
    return parse


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(s) for s in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"seeds must be comma-separated integers; got {text!r}") from exc
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"seeds must be distinct non-negative integers; got {text!r}")
    return seeds


def _entries(text: str) -> tuple[str, ...]:
    from brhl_benchmarks.entries import resolve

    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError(f"no entry named in {text!r}")
    for name in names:
        try:
            resolve(name)  # imported here too, so that a typo is a usage error, not a column of failed cells
        except ArgumentError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from exc
    return names


def _env_kwargs(text: str) -> dict:
    try:
        kwargs = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"--env-kwargs must be a JSON object; got {text!r} ({exc})") from exc
    if not isinstance(kwargs, dict):
        raise argparse.ArgumentTypeError(f"--env-kwargs must be a JSON object such as '{{\"period\": 1.0}}'; "
                                         f"got {text!r}")
    return kwargs


EXIT_STATUS = """exit status:
  0  every cell succeeded
  1  some cell failed (they are listed on stderr; the others are in the report)
  2  usage error (a bad argument, an --out that is a file, env arguments the environment refuses)

The report goes to stdout; progress and failures go to stderr."""


def parser() -> argparse.ArgumentParser:
    """The command line of ``brhl-bench``."""
    from brhl_benchmarks.entries import ENTRY_POINT_GROUP, entry_names
    from brhl_benchmarks.scenarios import SCENARIOS

    p = argparse.ArgumentParser(
        prog="brhl-bench", description="Run the BRHL leaderboard: entries x scenarios x seeds x iterations.",
        epilog=f"entries: {', '.join(entry_names())}\n  (or module:callable, a make(env) -> controller "
               f"function; installed packages add named entries in the entry-point group {ENTRY_POINT_GROUP!r})"
               f"\nscenarios: {', '.join(SCENARIOS)}\n\n{EXIT_STATUS}",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--entries", type=_entries, default=None,
                   help="comma-separated entries: names or module:callable (default: every built-in entry)")
    p.add_argument("--scenarios", type=_names("scenarios", SCENARIOS), default=tuple(SCENARIOS),
                   help="comma-separated scenario names (default: all)")
    p.add_argument("--seeds", type=_seeds, default=None, help=f"comma-separated seeds (default {DEFAULT_SEEDS})")
    p.add_argument("--iterations", type=int, default=None, help=f"iterations K per cell (default {DEFAULT_ITERATIONS})")
    p.add_argument("--env-kwargs", type=_env_kwargs, default={}, metavar="JSON",
                   help='further gym.make arguments for every scenario, e.g. \'{"gait": "my_gait.csv", '
                        '"period": 1.0}\' (they override a scenario\'s own); recorded in the report')
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: the cores)")
    p.add_argument("--executor", choices=("process", "ray"), default="process")
    p.add_argument("--ray-address", default=None, help="Ray cluster address (default: a local Ray)")
    p.add_argument("--out", type=Path, default=Path("runs/leaderboard"), help="output folder")
    p.add_argument("--resume", action="store_true", help="skip the cells already finished in OUT")
    p.add_argument("--full", action="store_true",
                   help=f"the full protocol: seeds {FULL_SEEDS[0]}-{FULL_SEEDS[-1]}, K = {FULL_ITERATIONS}")
    p.add_argument("--no-progress", dest="progress", action="store_false")
    return p


def _check_env_kwargs(kwargs: dict, scenarios: tuple[str, ...]) -> None:
    """Build (and close) each scenario's env with ``kwargs``, so that the env's own checks speak first."""
    from brhl_benchmarks.scenarios import make_env

    for scenario in scenarios:
        try:
            env = make_env(scenario, **kwargs)
        except TypeError as exc:  # an argument the environment does not have (Walk-v0 has more)
            raise ArgumentError(f"--env-kwargs (scenario {scenario}): {exc}") from exc
        except (ValueError, OSError) as exc:  # the env's checks of its arguments; a gait file that is not there
            raise ArgumentError(f"--env-kwargs (scenario {scenario}): {exc}") from exc
        env.close()


def copied_cells(out: Path, cells: list[Cell]) -> int:
    """How many of ``cells`` are proved copies (:func:`copy_proved`), this run's or a resumed run's."""
    return sum((out / "cells" / f"{c.name}.copy.json").is_file() for c in cells)


def read_physics(out: Path, cell: Cell) -> dict:
    """A cell's replayed physics (:func:`run_cell`), or {} where it has none (failed, copied, or older)."""
    try:
        return json.loads((out / "cells" / f"{cell.name}.physics.json").read_text())
    except (OSError, ValueError):
        return {}


def physics_overhead(cells_run: list[Cell], costs: dict[str, dict], wall_s: float, args, out: Path) -> dict:
    """The run's overhead factor: wall time x workers / (control steps simulated x their raw cost), two ways.

    The steps are every trial's full length (a trial that blew up counts whole: the factor errs high);
    the wall time is from the start (the raw-cost measurement included) to the last cell.

    - ``overhead_factor``: the raw cost per kind measured on a trial of random actions, the lower of the
      measurements at the run's start and end (``raw_step_us_start``, ``_end``).
    - ``overhead_factor_replayed``: each cell's own physics, its last trial's PyBullet commands replayed
      raw (:mod:`brhl_benchmarks.physics_replay`) and standing for all its trials; a cell without a
      replay (failed) counts at the random-action cost. ``raw_step_us_replayed``: per kind, the mean of
      the cells' replays; ``replays_identical``: how many replays ended in their trial's state bit for bit.
    """
    workers = 1 if args.executor != "ray" and args.workers <= 1 else args.workers
    physics = replayed = 0.0
    per_kind: dict[str, list[float]] = {}
    identical = replays = 0
    for c in cells_run:
        kind = physics_kind(c)
        cost = costs[kind]
        steps = c.iterations * cost["steps_per_trial"]
        physics += steps * cost["step_s"]
        replay = read_physics(out, c)
        if "physics_step_s" in replay:
            per_kind.setdefault(kind, []).append(replay["physics_step_s"])
            replays += 1
            identical += bool(replay.get("physics_identical"))
            replayed += steps * replay["physics_step_s"]
        else:
            replayed += steps * cost["step_s"]
    measured = {f"raw_step_us_{when}": {k: round(v[f"step_s_{when}"] * 1e6, 1) for k, v in costs.items()}
                for when in ("start", "end")}
    return {"raw_step_us": {k: round(v["step_s"] * 1e6, 1) for k, v in costs.items()}, **measured,
            "raw_step_us_replayed": {k: round(float(np.mean(v)) * 1e6, 1) for k, v in per_kind.items()},
            "workers": workers, "cells_run": len(cells_run), "replays": replays, "replays_identical": identical,
            "physics_s": round(physics, 3), "physics_replayed_s": round(replayed, 3), "cells_wall_s": round(wall_s, 3),
            "overhead_factor": round(wall_s * workers / physics, 2) if physics > 0 else None,
            "overhead_factor_replayed": round(wall_s * workers / replayed, 2) if replayed > 0 else None}


def run(argv: list[str] | None = None) -> dict:
    """Run the protocol, write the results and the report, and return the report's data.

    The same as the ``brhl-bench`` command, for Python callers. A usage error exits through argparse
    (``SystemExit(2)``); an invalid ``--env-kwargs`` raises :class:`~brhl_gym.errors.ArgumentError`.
    """
    from brhl_benchmarks.entries import ENTRIES
    from brhl_benchmarks.report import write_report

    argv = sys.argv[1:] if argv is None else argv
    p = parser()
    args = p.parse_args(argv)
    entries = args.entries or tuple(ENTRIES)
    seeds = args.seeds or (FULL_SEEDS if args.full else DEFAULT_SEEDS)
    iterations = args.iterations
    if iterations is None:
        iterations = FULL_ITERATIONS if args.full else DEFAULT_ITERATIONS
    if iterations < 1:
        p.error(f"--iterations must be a positive integer; got {iterations}")
    if args.workers < 1:
        p.error(f"--workers must be a positive integer; got {args.workers}")
    if args.out.exists() and not args.out.is_dir():
        p.error(f"--out must be a folder (new or existing); {str(args.out)!r} is a file")
    _check_env_kwargs(args.env_kwargs, args.scenarios)
    protocol = Protocol(entries, args.scenarios, seeds, iterations, canonical_env_kwargs(args.env_kwargs))
    cells = protocol.cells()
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    costs = raw_costs(cells)
    deferred = deferred_cells(protocol, cells)
    later = set(deferred)
    first = [c for c in cells if c not in later]
    counts = run_cells(longest_first(first, costs), args.out, args.workers, args.executor, args.ray_address,
                       args.resume, args.progress)
    copied, rest = copy_proved(args.out, protocol, deferred, args.resume)
    more = run_cells(longest_first(rest, costs), args.out, args.workers, args.executor, args.ray_address,
                     args.resume, args.progress)
    counts = {"skipped": counts["skipped"] + more["skipped"] + len(deferred) - len(copied) - len(rest),
              "run": counts["run"] + more["run"], "cells_run": counts["cells_run"] + more["cells_run"],
              "copied": len(copied)}
    cells_wall = time.perf_counter() - start
    # measured again after the cells, the lower of the two per kind: a burst of other work on the machine
    # at the start (seen: a raw step measured at twice its cost) must not make the overhead factor look small
    costs_end = raw_costs(cells)
    costs = {kind: {**c, "step_s": min(c["step_s"], costs_end[kind]["step_s"]), "step_s_start": c["step_s"],
                    "step_s_end": costs_end[kind]["step_s"]} for kind, c in costs.items()}
    rows = merge(args.out, cells)
    command = "brhl-bench " + " ".join(shlex.quote(a) for a in argv)
    report = write_report(rows, protocol, args.out, command.strip(), time.perf_counter() - start,
                          physics_overhead(counts["cells_run"], costs, cells_wall, args, args.out)
                          | {"cells_copied": copied_cells(args.out, cells)})
    report["failed_cells"] = sorted({f"{r['entry']}__{r['scenario']}__{r['seed']}: {r['status']}"
                                     for r in rows if r["status"].startswith("failed")})
    print(f"brhl-bench: {len(cells)} cells ({counts['skipped']} resumed, {counts['run']} run, "
          f"{counts['copied']} copied after a proof of determinism) in "
          f"{time.perf_counter() - start:.0f} s; results in {args.out}", file=sys.stderr)
    return report


def main(argv: list[str] | None = None) -> int:
    """The ``brhl-bench`` console command: the report on stdout, and the exit status of :data:`EXIT_STATUS`."""
    try:
        report = run(argv)
    except ArgumentError as exc:
        print(f"brhl-bench: error: {exc}", file=sys.stderr)
        return 2
    print(report["markdown"])
    failed = report["failed_cells"]
    if failed:
        print(f"brhl-bench: {len(failed)} cell(s) failed:", *failed, sep="\n  ", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
