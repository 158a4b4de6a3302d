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


def test_a_tuned_preset_counts_every_run_its_searches_scored() -> None:
    """The rig's search and the ground's (``--env walk``: each run from the same start and continuous)."""
    rig = json.loads((RESULTS / "tune_ilc.json").read_text())  # the searches' own outputs: a score per configuration
    ground = json.loads((RESULTS / "tune_ilc_walk.json").read_text())
    for entry, scheme in (("open_closed_ilc", "open_closed"), ("open_loop_ilc", "open_loop")):
        expected = 0
        for scored, keys in ((rig, ("curves",)), (ground, ("curves", "continuous_curves"))):
            curves = [curve for c in scored[scheme] for key in keys for curve in c[key]]
            iterations = {len(curve) for curve in curves}
            assert len(iterations) == 1
            expected += len(curves) * iterations.pop()
        assert trials(entry) == expected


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
    assert "32,400" in rows[-1] and ENTRIES["pd"].effort is None


def test_the_damping_knee_counts_every_stride_its_choice_ran_and_the_ilc_it_borrows() -> None:
    scored = json.loads((RESULTS / "damping_knee.json").read_text())  # the study's own output, stride by stride
    strides = sum(len(run["rms_deg"]) for stage in ("grid", "terminal") for setting in scored[stage].values()
                  for run in setting["seeds"].values())
    assert strides > 0
    assert [e for e, _ in design_effort("damping_knee")] == ["damping_knee", "open_closed_ilc"]
    assert trials("damping_knee") == strides + trials("open_closed_ilc")
