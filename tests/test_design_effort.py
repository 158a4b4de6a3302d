"""The board's design effort: each entry's trials of the plant, read from the records its design left."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from brhl_benchmarks.entries import ENTRIES, SEED_MARK, design_effort
from brhl_benchmarks.protocol import Protocol
from brhl_benchmarks.report.markdown import design_efforts, effort_markdown

pytestmark = pytest.mark.unit

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def trials(name: str) -> int:
    return sum(effort.trials for _, effort in design_effort(name))


def test_a_tuned_preset_counts_every_run_its_search_scored() -> None:
    scored = json.loads((RESULTS / "tune_ilc.json").read_text())  # the search's own output: a score per configuration
    for entry, scheme in (("open_closed_ilc", "open_closed"), ("open_loop_ilc", "open_loop")):
        runs = {len(c["curves"]) for c in scored[scheme]}
        iterations = {len(curve) for c in scored[scheme] for curve in c["curves"]}
        assert len(runs) == 1 and len(iterations) == 1
        assert trials(entry) == len(scored[scheme]) * runs.pop() * iterations.pop()


def test_borrowed_gains_bring_their_design_and_hand_set_gains_cost_nothing() -> None:
    assert trials("pd") == trials("computed_torque") == trials("open_closed_ilc_paper") == 0
    assert trials("ppo_warm_started_ilc") == trials("ppo") + trials("open_closed_ilc")
    assert [e for e, _ in design_effort("norm_optimal_ilc")] == ["norm_optimal_ilc", "open_closed_ilc"]
    # a training seed is its agent's budget; PPO's record says 1 M steps of 160-step trials
    assert trials(f"ppo{SEED_MARK}1") == trials("ppo") == 1_000_000 // 160


def test_the_report_lists_each_entry_once_cheapest_first() -> None:
    protocol = Protocol(entries=("pd", "ppo", f"ppo{SEED_MARK}1", "open_closed_ilc"), scenarios=("nominal",),
                        seeds=(0,), iterations=1)
    assert list(design_efforts(protocol)) == ["pd", "ppo", "open_closed_ilc"]
    rows = [line for line in effort_markdown(protocol) if line.startswith("| `")]
    assert [r.split("`")[1] for r in rows] == ["pd", "ppo", "open_closed_ilc"]
    assert "25,920" in rows[-1] and ENTRIES["pd"].effort is None
