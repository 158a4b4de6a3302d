"""Aggregates across scenarios: the score matrix from raw rows, rliable's intervals, profiles, paired wins."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("rliable")

from brhl_benchmarks.report.intervals import (  # noqa: E402
    aggregate_intervals,
    paired_improvement,
    performance_profiles,
    probability_of_improvement,
    score_matrices,
)

pytestmark = pytest.mark.unit


def rows_of(values: dict[str, np.ndarray], scenarios: list[str], k: int = 3) -> list[dict]:
    """Raw leaderboard rows: entry -> (seeds x scenarios) E_RMS at iteration k (earlier iterations 99)."""
    out = []
    for entry, m in values.items():
        for j, scenario in enumerate(scenarios):
            for seed in range(m.shape[0]):
                for it in range(1, k + 1):
                    out.append({"entry": entry, "scenario": scenario, "seed": seed, "iteration": it,
                                "status": "ok", "rms_deg": float(m[seed, j]) if it == k else 99.0})
    return out


def test_the_matrix_holds_iteration_k_and_drops_scenarios_not_every_entry_ran() -> None:
    a = np.arange(10.0).reshape(5, 2)
    rows = rows_of({"a": a, "b": a + 1}, ["s1", "s2"]) + rows_of({"a": np.ones((5, 1))}, ["only_a"])
    matrices, common, seeds = score_matrices(rows, ["s1", "s2", "only_a"], 3)
    assert common == ["s1", "s2"] and seeds == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(matrices["a"], a)
    np.testing.assert_array_equal(matrices["b"], a + 1)


def test_intervals_are_rliables_stratified_bootstrap_of_the_iqm() -> None:
    """Against rliable called directly on the same matrix and seed, and the IQM against scipy's trim_mean."""
    from rliable import library as rly
    from rliable import metrics

    rng = np.random.default_rng(1)
    m = {"a": rng.gamma(2.0, 1.0, size=(5, 3)), "b": rng.gamma(3.0, 1.0, size=(5, 3))}
    ours = aggregate_intervals(m, reps=500, seed=4)
    np.random.seed(4)  # rliable resamples with NumPy's global RNG
    points, cis = rly.get_interval_estimates({"a": m["a"]}, metrics.aggregate_iqm, reps=500)
    assert aggregate_intervals(m, reps=500, seed=4) == ours  # reproducible
    assert ours["a"]["iqm"] == pytest.approx(stats.trim_mean(m["a"].ravel(), 0.25))
    assert ours["a"]["iqm"] == pytest.approx(float(points["a"]))
    assert ours["a"]["median"] == pytest.approx(float(np.median(m["a"].mean(axis=0))))  # of the scenario means
    low, high = ours["a"]["iqm_ci95"]
    assert low < ours["a"]["iqm"] < high
    # the same draws: our two-statistic call resamples as rliable's one-statistic call does
    assert [low, high] == pytest.approx(cis["a"].ravel().tolist())


def test_a_constant_scenario_adds_no_spread() -> None:
    m = {"det": np.full((5, 2), 0.7)}
    res = aggregate_intervals(m, reps=200)
    assert res["det"]["iqm"] == pytest.approx(0.7) and res["det"]["iqm_ci95"] == pytest.approx([0.7, 0.7])


def test_the_profile_counts_errors_below_tau() -> None:
    m = {"a": np.array([[0.1, 1.0], [0.2, 3.0], [0.5, 10.0], [0.05, 0.3], [2.0, 5.0]])}
    prof = performance_profiles(m, taus=[0.15, 1.5, 100.0], reps=100)["a"]
    assert prof["fraction"] == pytest.approx([2 / 10, 6 / 10, 1.0])


def test_paired_improvement_uses_the_common_seeds() -> None:
    """Paired, A beats B on every seed although their unpaired ranges overlap; ties count half."""
    b = np.array([[1.0], [2.0], [3.0], [4.0], [5.0]])
    a = b - 0.5
    assert paired_improvement(a, b) == 1.0  # unpaired, 4.5 > 1.0: a rank test would not say 1
    assert paired_improvement(b, a) == 0.0
    assert paired_improvement(b, b) == 0.5
    two = np.hstack([a, b]), np.hstack([b, b])  # scenario 1: A always better; scenario 2: ties
    assert paired_improvement(*two) == pytest.approx(0.75)
    res = probability_of_improvement({"a": a, "b": b}, [("a", "b")], reps=200)[0]
    # paired: 5 wins of 5, with its exact binomial interval; rliable's unpaired P(A < B) sees the overlap
    assert res["paired_win_fraction"] == 1.0 and res["ci95_method"] == "clopper-pearson"
    assert res["ci95"] == pytest.approx([stats.binomtest(5, 5).proportion_ci(method="exact").low, 1.0])
    assert res["p_a_better"] == pytest.approx(0.6)  # U = 15 of 25 pairs of runs


def test_training_seeds_are_runs_of_their_agent_and_pair_by_evaluation_seed() -> None:
    from brhl_benchmarks.report.intervals import merge_training_seeds

    ev = np.array([[1.0], [2.0], [3.0]])
    merged, seeds = merge_training_seeds({"ppo": ev, "ppo__seed1": ev + 10, "ppo__seed2": ev + 20, "pd": ev + 0.5})
    assert seeds == {"ppo": 3, "pd": 1}
    np.testing.assert_array_equal(merged["ppo"][:, 0], [1, 2, 3, 11, 12, 13, 21, 22, 23])
    # pd beats the seed-0 agent on no seed and the others on every seed: 6 of 9 paired runs
    res = probability_of_improvement(merged, [("pd", "ppo")], reps=100)[0]
    assert res["paired_win_fraction"] == pytest.approx(6 / 9) and res["runs"] == 9
