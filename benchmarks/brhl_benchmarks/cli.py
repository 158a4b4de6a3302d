"""``brhl-bench``: the leaderboard runner. Entries x scenarios x seeds x iterations, resumable and parallel.

Each cell (entry, scenario, seed) is one experiment of K iterations through the common evaluator. A
finished cell is written at once and atomically to ``OUT/cells/`` (a temporary file renamed into
place), so an interrupt or a killed process loses at most the cells in flight and ``--resume`` skips
what is done; a cell file that is truncated or corrupted is detected and the cell recomputed. A cell
that raises is recorded with ``status = "failed: ..."`` and the others go on. At the end the cells are
merged into ``OUT/results.csv`` and the report is written (:mod:`brhl_benchmarks.report`). The command line
only: the protocol, the store, the executor, the overhead and the report live in modules of their own,
and nothing imports this one.

    brhl-bench                       # the default protocol (every entry and scenario, 5 seeds, K = 30)
    brhl-bench --entries pd,open_closed_ilc --scenarios nominal --seeds 0,1 --iterations 5 --out runs/x
    brhl-bench --quick               # a quick profile: a few leading entries and scenarios, 3 seeds, K = 10
    brhl-bench --full                # 10 seeds, K = 50
    brhl-bench compare BASE OTHER    # how far a change moved a board (two --out folders)
    brhl-bench --entries mypkg.mymodule:make_controller,pd --env-kwargs '{"period": 1.0}'

An entry is a built-in name, a name registered by an installed distribution, or ``module:callable``
(:mod:`brhl_benchmarks.entries`). The report goes to stdout, progress and failures to stderr; the exit
status is 0 when every cell succeeded, 1 when some cell failed, 2 for a usage error. :func:`run` is
the same for Python callers: it returns the report's data instead of an exit status.
"""


from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from brhl_baselines.lifted_cache import cache_dir
from brhl_benchmarks.compare import compare, read_board, summary_lines
from brhl_benchmarks.entries import ENTRY_POINT_GROUP, by_name_only, default_entries, entry_names, resolve
from brhl_benchmarks.execute import copy_proved, design, run_cells
from brhl_benchmarks.gait import merge_gait
from brhl_benchmarks.overhead import cached_costs, longest_first, lower_of, physics_overhead, raw_costs, save_costs
from brhl_benchmarks.protocol import (
    DEFAULT_ITERATIONS,
    DEFAULT_SEEDS,
    FULL_ITERATIONS,
    FULL_SEEDS,
    QUICK,
    Protocol,
    canonical_env_kwargs,
)
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.report import write_report
from brhl_benchmarks.results import copied_cells, merge
from brhl_benchmarks.scenarios import SCENARIOS
from brhl_gym.errors import ArgumentError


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


def raw_costs_file() -> Path:
    """Where this machine's raw costs are kept between runs: ``raw_costs.json`` in the model cache's folder."""
    return cache_dir() / "raw_costs.json"


EXIT_STATUS = """exit status:
  0  every cell succeeded
  1  some cell failed (they are listed on stderr; the others are in the report)
  2  usage error (a bad argument, an --out that is a file, env arguments the environment refuses)

The report goes to stdout; progress and failures go to stderr."""


def parser() -> argparse.ArgumentParser:
    """The command line of ``brhl-bench``."""
    p = argparse.ArgumentParser(
        prog="brhl-bench", description="Run the BRHL leaderboard: entries x scenarios x seeds x iterations.",
        epilog=f"subcommand: brhl-bench compare BASE OTHER (brhl-bench compare --help)\n"
               f"entries: {', '.join(entry_names())}\n  (or module:callable, a make(env) -> controller "
               f"function; installed packages add named entries in the entry-point group {ENTRY_POINT_GROUP!r})"
               f"\nscenarios: {', '.join(SCENARIOS)}\n\n{EXIT_STATUS}",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--entries", type=_entries, default=None,
                   help="comma-separated entries: names or module:callable (default: every built-in entry but "
                        f"{', '.join(by_name_only()) or 'none'}, which run by name)")
    p.add_argument("--scenarios", type=_names("scenarios", SCENARIOS), default=None,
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
    p.add_argument("--quick", action="store_true",
                   help=f"a quick profile: entries {', '.join(QUICK.entries)} on {', '.join(QUICK.scenarios)}, "
                        f"seeds {','.join(map(str, QUICK.seeds))}, K = {QUICK.iterations} (labelled in the header)")
    p.add_argument("--no-progress", dest="progress", action="store_false")
    return p


def _check_env_kwargs(kwargs: dict, scenarios: tuple[str, ...]) -> None:
    """Build (and close) each scenario's env with ``kwargs``, so that the env's own checks speak first."""
    for scenario in scenarios:
        try:
            env = SCENARIOS[scenario].make(**kwargs)
        except TypeError as exc:  # an argument the environment does not have (Walk-v0 has more)
            raise ArgumentError(f"--env-kwargs (scenario {scenario}): {exc}") from exc
        except (ValueError, OSError) as exc:  # the env's checks of its arguments; a gait file that is not there
            raise ArgumentError(f"--env-kwargs (scenario {scenario}): {exc}") from exc
        env.close()


def protocol_of(args: argparse.Namespace, p: argparse.ArgumentParser) -> tuple[Protocol, str | None]:
    """The protocol the arguments ask for, and the profile's label where it is the quick one."""
    if args.quick and args.full:
        p.error("--quick and --full exclude each other")
    base = QUICK if args.quick else None
    entries = args.entries or (base.entries if base else default_entries())
    scenarios = args.scenarios or (base.scenarios if base else tuple(SCENARIOS))
    seeds = args.seeds or (base.seeds if base else FULL_SEEDS if args.full else DEFAULT_SEEDS)
    iterations = args.iterations
    if iterations is None:
        iterations = base.iterations if base else FULL_ITERATIONS if args.full else DEFAULT_ITERATIONS
    if iterations < 1:
        p.error(f"--iterations must be a positive integer; got {iterations}")
    profile = None
    if args.quick:
        profile = (f"quick (brhl-bench --quick): {len(entries)} leading entries, {len(scenarios)} scenarios, "
                   f"{len(seeds)} seeds, K = {iterations}; not the default board (brhl-bench)")
    return Protocol(tuple(entries), tuple(scenarios), tuple(seeds), iterations,
                    canonical_env_kwargs(args.env_kwargs)), profile


def run(argv: list[str] | None = None) -> dict:
    """Run the protocol, write the results and the report, and return the report's data.

    The same as the ``brhl-bench`` command, for Python callers. A usage error exits through argparse
    (``SystemExit(2)``); an invalid ``--env-kwargs`` raises :class:`~brhl_gym.errors.ArgumentError`.
    """
    argv = sys.argv[1:] if argv is None else argv
    p = parser()
    args = p.parse_args(argv)
    protocol, profile = protocol_of(args, p)
    if args.workers < 1:
        p.error(f"--workers must be a positive integer; got {args.workers}")
    if args.out.exists() and not args.out.is_dir():
        p.error(f"--out must be a folder (new or existing); {str(args.out)!r} is a file")
    if args.env_kwargs:  # the scenarios' own arguments are the records'; only further ones need checking
        _check_env_kwargs(args.env_kwargs, protocol.scenarios)
    cells = protocol.cells()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    begun = time.perf_counter()
    # the controllers' design first (lifted models not yet cached), off the cells' clock; on Ray each
    # node's cells identify what its cache lacks
    design_s = design(cells, args.workers) if args.executor != "ray" else 0.0
    start = time.perf_counter()
    # the raw cost at the start: an earlier run's on this machine where there is one (off the critical path),
    # else measured now; measured again after the cells in every run, and kept for the next
    known = cached_costs(raw_costs_file(), cells)
    costs = known or raw_costs(cells)
    deferred = protocol.deferred(cells)
    later = set(deferred)
    execution = (args.workers, args.executor, args.ray_address, args.resume, args.progress)
    first = run_cells(longest_first([c for c in cells if c not in later], costs), out, *execution)
    copied, rest = copy_proved(out, protocol, deferred, args.resume)
    more = run_cells(longest_first(rest, costs), out, *execution)
    cells_run = first["cells_run"] + more["cells_run"]
    skipped = first["skipped"] + more["skipped"] + len(deferred) - len(copied) - len(rest)
    cells_wall = time.perf_counter() - start
    end_costs = raw_costs(cells)
    save_costs(raw_costs_file(), end_costs)
    costs = lower_of(costs, end_costs)
    rows = merge(out, cells)
    merge_gait(out, cells)
    command = "brhl-bench " + " ".join(shlex.quote(a) for a in argv)
    workers = 1 if args.executor != "ray" and args.workers <= 1 else args.workers
    start_cost_from = "an earlier run on this machine" if known else "this run"
    physics = physics_overhead(cells_run, costs, cells_wall, workers, out) | {
        "cells_copied": copied_cells(out, cells), "start_cost_from": start_cost_from,
        "design_s": round(design_s, 3)}
    report = write_report(rows, protocol, out, command.strip(), time.perf_counter() - begun, physics, profile)
    report["failed_cells"] = sorted({f"{r['entry']}__{r['scenario']}__{r['seed']}: {r['status']}"
                                     for r in rows if r["status"].startswith("failed")})
    print(f"brhl-bench: {len(cells)} cells ({skipped} resumed, {len(cells_run)} run, "
          f"{len(copied)} copied after a proof of determinism) in "
          f"{time.perf_counter() - begun:.0f} s; results in {out}", file=sys.stderr)
    return report


def compare_parser() -> argparse.ArgumentParser:
    """The command line of ``brhl-bench compare``."""
    p = argparse.ArgumentParser(prog="brhl-bench compare", description="How far a change moved a leaderboard: "
                                "two brhl-bench runs' leaderboard.json compared.")
    p.add_argument("base", type=Path, help="the reference run's brhl-bench --out folder")
    p.add_argument("other", type=Path, help="the changed run's brhl-bench --out folder")
    p.add_argument("--under", type=float, default=3.0, help="compare means of E_RMS@K below this (deg; default 3)")
    p.add_argument("--moved", type=float, default=0.1, help="list pairs that moved by more (default 0.1)")
    p.add_argument("--scenario", default="nominal", help="the scenario whose ranking is compared")
    p.add_argument("--top", type=int, default=8, help="how many of its first places (default 8)")
    p.add_argument("--out", type=Path, default=None, help="also save the comparison as JSON here")
    return p


def run_compare(argv: list[str]) -> dict:
    """``brhl-bench compare``: print the comparison (and save it with ``--out``); returns it."""
    p = compare_parser()
    args = p.parse_args(argv)
    for name in ("under", "moved"):
        if not getattr(args, name) > 0:
            p.error(f"--{name} must be a positive number; got {getattr(args, name)}")
    if args.top < 1:
        p.error(f"--top must be a positive integer; got {args.top}")
    result = compare(read_board(args.base), read_board(args.other), args.under, args.moved, args.scenario, args.top)
    print(*summary_lines(result), sep="\n")
    if args.out is not None:
        save_json(args.out, result)
    return result


def main(argv: list[str] | None = None) -> int:
    """The ``brhl-bench`` console command: the report on stdout, and the exit status of :data:`EXIT_STATUS`."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        if argv[:1] == ["compare"]:
            run_compare(argv[1:])
            return 0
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
