"""The curves and distributions of the report (brhl_benchmarks.report.curves) and the log-axis ticks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from brhl_benchmarks.report.curves import (
    best_per_family,
    iqm_curves,
    paired_differences,
    rank_distributions,
    settled_by,
    settled_curves,
)
from brhl_benchmarks.report.ticks import log_ticks

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("low,high", [(10.6, 25.0), (0.3, 6.0), (0.004, 1.0), (1e-4, 30.0), (0.9, 1.6), (2.0, 9.0)])
def test_log_ticks_lie_in_the_range_and_are_few_and_apart(low: float, high: float) -> None:
    ticks = log_ticks(low, high)
    assert 2 <= len(ticks) <= 4 and all(low <= t <= high for t in ticks)
    gaps = np.diff(np.log10(ticks))
    assert np.all(gaps >= math.log10(high / low) / 6 - 1e-12)  # no two labels crowd each other


def test_log_ticks_of_the_mr_damper_range_are_round_plain_values() -> None:
    """The range of the board's mr_damper panel (10.6 to 25 deg) reads at round values, not 2 x 10^1."""
    assert log_ticks(10.6, 25.0) == [15.0, 20.0, 25.0]


def test_settled_by_is_censored_at_k_and_ignores_a_dip_that_does_not_last() -> None:
    curves = np.array([[[5.0, 1.0, 3.0, 1.0, 0.5],     # settles at 4: the dip at 2 does not last
                        [5.0, 4.0, 3.0, 2.5, 2.1],     # never below 2: not settled at any k
                        [1.0, 1.0, 1.0, 1.0, 1.0]]])   # settled from 1 but blows up at 3: settles at 4
    blown = np.zeros_like(curves, dtype=bool)
    blown[0, 2, 2] = True
    got = settled_by(curves, blown)
    assert got[0, 0].tolist() == [False, False, False, True, True]
    assert not got[0, 1].any()
    assert got[0, 2].tolist() == [False, False, False, True, True]


def test_settled_fraction_counts_runs_that_never_settle_as_not_settled() -> None:
    settled = np.zeros((4, 1, 3), dtype=bool)
    settled[:2, 0, 1:] = True  # two of four runs settle at iteration 2, two never do
    got = settled_curves({"e": settled[None]}, {"all": [0]}, reps=200)["e"]["all"]
    assert got["fraction"] == [0.0, 0.5, 0.5]
    assert got["low"][0] == got["high"][0] == 0.0 and got["low"][1] <= 0.5 <= got["high"][1]


def test_iqm_curves_are_rliables_iqm_at_each_iteration() -> None:
    rng = np.random.default_rng(1)
    cube = rng.lognormal(size=(8, 3, 4))
    got = iqm_curves({"e": cube[None]}, {"all": [0, 1, 2], "first": [0]}, reps=300)["e"]
    for k in range(4):
        assert got["all"]["iqm"][k] == pytest.approx(stats.trim_mean(cube[:, :, k].ravel(), 0.25))
        assert got["first"]["iqm"][k] == pytest.approx(stats.trim_mean(cube[:, 0, k], 0.25))
        assert got["all"]["low"][k] <= got["all"]["iqm"][k] <= got["all"]["high"][k]


def test_iqm_curves_with_training_seeds_widen_by_the_spread_between_them() -> None:
    """Two training seeds far apart: the two-level band spans both; the points pool all runs."""
    base = np.ones((5, 2, 3))
    stack = np.stack([base, 3.0 * base])
    got = iqm_curves({"e": stack}, {"all": [0, 1]}, reps=400)["e"]["all"]
    assert got["iqm"] == pytest.approx([2.0, 2.0, 2.0])
    assert got["low"][0] == pytest.approx(1.0) and got["high"][0] == pytest.approx(3.0)


def test_rank_distributions_of_separated_entries_are_certain_and_rows_and_columns_sum_to_one() -> None:
    rng = np.random.default_rng(0)
    m = {"a": rng.uniform(0, 1, (5, 4)), "b": rng.uniform(2, 3, (5, 4)), "c": rng.uniform(4, 5, (5, 4))}
    got = rank_distributions(m, draws=500)
    assert got == {"a": [1.0, 0.0, 0.0], "b": [0.0, 1.0, 0.0], "c": [0.0, 0.0, 1.0]}
    tied = rank_distributions({"x": np.ones((3, 2)), "y": np.ones((3, 2))}, draws=4000)
    assert tied["x"][0] == pytest.approx(0.5, abs=0.03)
    assert np.allclose(np.sum(list(tied.values()), axis=0), 1.0)


def test_paired_differences_pair_on_seed_and_average_training_seeds() -> None:
    rng = np.random.default_rng(2)
    b = rng.lognormal(size=(1, 6, 3))
    same = paired_differences(b + 0.5, b, reps=200)  # a constant paired difference has no spread
    assert same["mean"] == pytest.approx([0.5] * 3) and same["low"] == pytest.approx([0.5] * 3)
    assert same["high"] == pytest.approx([0.5] * 3)
    a = np.stack([b[0] + 1.0, b[0] + 3.0])  # two training seeds: +1 and +3 over B
    two = paired_differences(a, b, reps=400)
    assert two["mean"] == pytest.approx([2.0] * 3)
    assert all(lo == pytest.approx(1.0) for lo in two["low"]) and all(hi == pytest.approx(3.0) for hi in two["high"])


def test_best_per_family_reads_the_normalized_order_and_marks_entries_not_compared() -> None:
    norm = {"open_closed_ilc": 0.05, "closed_loop_ilc": 0.3, "pd": 1.0, "computed_torque": 0.2, "ppo": 0.25}
    result = {"track": {"order": list(norm), "normalized": {e: {"iqm": v} for e, v in norm.items()},
                        "aggregates": {e: {"iqm": 1.0} for e in norm}, "not_compared": ["ppo"]}}
    assert best_per_family(result) == [("ILC", "open_closed_ilc", True), ("feedback", "computed_torque", True),
                                       ("RL", "ppo", False)]
    assert best_per_family({}) == []
