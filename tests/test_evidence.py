"""The leaderboard's evidence: in-sample labels from the records, normalized scores, two-level intervals, tests."""

from __future__ import annotations

import pytest

from brhl_benchmarks.entries import ENTRIES, components, in_sample, in_sample_scenarios
from brhl_benchmarks.scenarios import HELD_OUT, SCENARIOS

pytestmark = pytest.mark.unit


def test_combined_is_split_into_its_components_by_the_records() -> None:
    assert set(components("combined")) == {"combined", "white_noise", "sensor_noise", "initial_error", "mismatch"}
    # another environment, level or period is not a component
    assert "walk_white_noise" not in components("combined") and "heldout_period" not in components("combined")
    assert "white_noise_high" not in components("combined") and components("nominal") == ("nominal",)


def test_the_expansion_labels_memory_agents_and_borrowed_gains() -> None:
    for agent in ("ppo_memory", "ppo_residual_memory", "ppo_increment", "ppo_learned_gain"):
        assert in_sample(agent, "white_noise") and in_sample(agent, "mismatch") and in_sample(agent, "combined")
    assert ENTRIES["ppo_memory"].in_sample == ("combined",)  # the record keeps what it declares
    assert not in_sample("ppo_memory", "nominal")
    # ppo_learned_gain takes the tuned open-closed law's gains, selected on nominal and white_noise
    assert ENTRIES["ppo_learned_gain"].borrows_from == ("open_closed_ilc",)
    assert in_sample("ppo_learned_gain", "nominal") and in_sample("ppo_learned_gain", "white_noise")
    assert in_sample("ppo_learned_gain__seed1", "nominal")  # a training seed inherits its agent's record
    assert set(in_sample_scenarios("open_closed_ilc")) <= set(in_sample_scenarios("norm_optimal_ilc"))
    assert not any(in_sample(e, s) for e in ENTRIES for s in HELD_OUT)
    assert all(set(in_sample_scenarios(e)) <= set(SCENARIOS) for e in ENTRIES)
