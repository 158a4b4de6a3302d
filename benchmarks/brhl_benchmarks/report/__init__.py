"""The leaderboard's report from its raw rows: ``leaderboard.md``, ``leaderboard.json``, the figures and the page.

python -m brhl_benchmarks.report OUT     # the report of OUT again, from OUT/results.csv
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

from brhl_benchmarks.gait import aggregate_gait, read_gait
from brhl_benchmarks.metrics import aggregate
from brhl_benchmarks.protocol import Protocol
from brhl_benchmarks.provenance import git_commit, header, utc_now
from brhl_benchmarks.report.figures import figures
from brhl_benchmarks.report.intervals import across_scenarios, scenario_sets
from brhl_benchmarks.report.markdown import design_efforts, markdown
from brhl_benchmarks.report.page import write_page
from brhl_benchmarks.results import parse_rows
from brhl_benchmarks.scenarios import SCENARIOS


def across(rows: list[dict], protocol: Protocol) -> dict:
    """Aggregates across scenarios (:mod:`brhl_benchmarks.report.intervals`), in three sets.

    Track-v0's ideal-knee scenarios, the held-out ones among them, and those that change the actuator, apart.

    None for a run of one Track-v0 scenario (nothing to pool), and none without rliable (a plain ``pip install
    brhl-gym``): a line on stderr says so.
    """
    track = [s for s in protocol.scenarios if s in SCENARIOS and SCENARIOS[s].env_id == "BRHL/Track-v0"]
    if len(track) < 2:
        return {}
    if importlib.util.find_spec("rliable") is None:
        print("brhl-bench: no aggregates across scenarios: they need rliable (pip install 'brhl-gym[bench]')",
              file=sys.stderr)
        return {}
    return across_scenarios(rows, scenario_sets(track, SCENARIOS), protocol.iterations, list(protocol.entries))


def write(rows: list[dict], protocol: Protocol, out: Path, head: dict, protocol_record: dict | None = None) -> dict:
    """Write the report of ``rows`` under ``head`` into ``out``; returns its markdown, data and figures.

    The walking cells' gait table comes from ``OUT/gait.csv`` (:mod:`brhl_benchmarks.gait`), where there is one.
    """
    aggregates = aggregate(rows, protocol.iterations)
    across_scenarios = across(rows, protocol)
    gait = aggregate_gait(read_gait(out))
    md = markdown(aggregates, protocol, head, across_scenarios, gait)
    (out / "leaderboard.md").write_text(md + "\n")
    data = {"header": head, "protocol": protocol_record or protocol.as_dict(), "aggregates": aggregates,
            "design_effort": design_efforts(protocol), "gait": gait, "across_scenarios": across_scenarios}
    (out / "leaderboard.json").write_text(json.dumps(data, indent=1, default=str) + "\n")
    figs = figures(aggregates, protocol, out, across_scenarios, rows=rows)
    write_page(out)
    return {"markdown": md, "data": data, "figures": [str(f) for f in figs]}


def write_report(rows: list[dict], protocol: Protocol, out: Path, command: str, wall_s: float,
                 physics: dict | None = None, profile: str | None = None) -> dict:
    """``leaderboard.md``, ``leaderboard.json``, the figures and ``leaderboard.html`` in ``out``; returns them.

    ``physics``: the run's raw step costs and overhead factor (:func:`brhl_benchmarks.overhead.physics_overhead`).
    ``profile``: what kind of board this is, where it is not the protocol asked for (the quick profile).
    """
    head = header(command, wall_s) | {"env_kwargs": json.loads(protocol.env_kwargs or "{}")}
    if profile:
        head["profile"] = profile
    if physics:
        head["physics"] = physics
    return write(rows, protocol, out, head)


def regenerate(out: Path) -> dict:
    """Rewrite the report of ``out`` from its ``results.csv``, keeping the run's header.

    A board committed without its raw rows keeps its ``leaderboard.md`` and ``leaderboard.json`` (nothing
    to recompute them from; a line on stderr says so); its page is rewritten from the JSON.
    """
    old = json.loads((out / "leaderboard.json").read_text())
    if not (out / "results.csv").is_file():
        print(f"brhl_benchmarks.report: {out} has no results.csv: its leaderboard.md and leaderboard.json are "
              "kept as they are (the raw rows are needed to recompute them); the page is rewritten", file=sys.stderr)
        write_page(out)
        md = out / "leaderboard.md"
        return {"markdown": md.read_text() if md.is_file() else "", "data": old, "figures": []}
    protocol = Protocol.from_dict(old["protocol"])
    rows = parse_rows((out / "results.csv").read_text())
    command = f"`python -m brhl_benchmarks.report {out}`"
    head = old["header"] | {"report_regenerated": f"{command} at commit {git_commit()}, {utc_now()}"}
    return write(rows, protocol, out, head, old["protocol"])
