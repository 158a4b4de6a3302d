"""The task-level bootstrap of the aggregates across scenarios, and the power statement's two units."""

from __future__ import annotations

import numpy as np
import pytest

from brhl_benchmarks.report.intervals import task_level_intervals, two_level_intervals
from brhl_benchmarks.report.power import power_statement, units_for_power

pytestmark = pytest.mark.unit


def test_with_one_run_per_task_it_is_the_bootstrap_of_the_task_scores() -> None:
    """Three tasks 1, 2, 4, one run each: resampling the tasks moves the aggregates over the whole range.

    Enumerated: a median of three draws is 1 when two or three draws are task 1, probability 7/27; the
    mean of three draws is 1 (all three task 1) with probability 1/27 > 2.5 %, and 4 likewise: both
    intervals are [1, 4]. The within-task interval has nothing to resample: a point.
    """
    stack = np.array([[[1.0, 2.0, 4.0]]])
    tasks = task_level_intervals(stack, reps=4000, seed=0)
    within = two_level_intervals(stack, reps=4000, seed=0)
    assert tasks["median"] == 2.0 and tasks["iqm"] == pytest.approx(7 / 3)  # 3 values: nothing trimmed
    assert tasks["median_ci95"] == [1.0, 4.0] and tasks["iqm_ci95"] == pytest.approx([1.0, 4.0])
    assert within["median_ci95"] == [2.0, 2.0] and within["iqm_ci95"] == pytest.approx([7 / 3, 7 / 3])


def test_with_one_run_per_task_it_matches_the_enumerated_bootstrap_distribution() -> None:
    """Five tasks, one run each: the bootstrap percentiles of the median against all 5^5 resamples."""
    scores = np.array([0.3, 1.0, 1.7, 2.2, 5.0])
    grid = np.stack(np.meshgrid(*[np.arange(5)] * 5, indexing="ij"), axis=-1).reshape(-1, 5)
    medians = np.sort(np.median(scores[grid], axis=1))
    exact = [medians[int(0.025 * medians.size)], medians[int(0.975 * medians.size)]]
    got = task_level_intervals(scores[None, None], reps=20000, seed=3)["median_ci95"]
    assert got == pytest.approx(exact)


def test_identical_tasks_give_the_within_task_interval() -> None:
    """Every column the same: drawing columns changes nothing, and the draws within are the two-level ones."""
    rng = np.random.default_rng(2)
    column = rng.gamma(2.0, 1.0, size=(3, 5, 1))  # 3 training seeds x 5 evaluation seeds
    stack = np.repeat(column, 4, axis=2)
    assert task_level_intervals(stack, reps=500, seed=7) == two_level_intervals(stack, reps=500, seed=7)


def test_distinct_tasks_widen_it_and_it_reproduces() -> None:
    rng = np.random.default_rng(4)
    stack = np.array([0.1, 0.5, 1.0, 3.0])[None, None, :] * (1 + 0.02 * rng.standard_normal((1, 10, 4)))
    tasks = task_level_intervals(stack, reps=1000, seed=1)
    within = two_level_intervals(stack, reps=1000, seed=1)
    width = lambda ci: ci[1] - ci[0]  # noqa: E731
    assert width(tasks["median_ci95"]) > 10 * width(within["median_ci95"])
    assert tasks["iqm"] == within["iqm"] and tasks["median"] == within["median"]  # the same point estimates
    assert task_level_intervals(stack, reps=1000, seed=1) == tasks
    assert task_level_intervals(stack, reps=1000, seed=2) != tasks


def test_the_task_level_interval_covers_the_mean_over_tasks_where_the_within_one_does_not() -> None:
    """Tasks drawn from a population with mean 1: the task-level median-of-means interval covers it."""
    rng = np.random.default_rng(8)
    hits_tasks = hits_within = 0
    trials = 150
    for i in range(trials):
        task_means = rng.normal(1.0, 0.5, size=12)
        stack = (task_means + rng.normal(0.0, 0.05, size=(5, 12)))[None]
        low, high = task_level_intervals(stack, reps=300, seed=i)["median_ci95"]
        hits_tasks += low <= 1.0 <= high
        low, high = two_level_intervals(stack, reps=300, seed=i)["median_ci95"]
        hits_within += low <= 1.0 <= high
    assert hits_tasks / trials > 0.85 and hits_within / trials < 0.5


def test_units_for_power_against_a_hand_computed_case() -> None:
    # mean 1, sample std 2: n = ((1.959964 + 0.841621) * 2 / 1)^2 = 31.39 -> 32 units
    assert units_for_power([-1.0, 1.0, 3.0]) == 32
    assert units_for_power([-1.0, 1.0]) is None  # no mean difference
    assert units_for_power([0.5, 0.5, 0.5]) is None  # no spread: the formula's floor would flatter


def test_deterministic_tasks_add_no_seed_variance_and_the_tasks_are_counted() -> None:
    """Four tasks, three deterministic: the seed std comes from one task, and the statement says so."""
    rng = np.random.default_rng(0)
    b = np.tile([1.0, 2.0, 3.0, 4.0], (6, 1))
    a = b - np.array([0.5, 0.1, -0.2, 0.0])
    a[:, 3] += rng.normal(0.0, 0.3, size=6)  # task "d" is the only one whose seeds differ
    st = power_statement(a, b, ["a", "b", "c", "d"])
    assert st["tasks_with_seed_variance"] == 1
    assert st["largest_seed_variance_task"] == "d" and st["largest_seed_variance_share"] == pytest.approx(1.0)
    # the per-seed std is the one varying task's over 4
    assert st["sd_difference_deg"] == pytest.approx(np.std(a[:, 3] - b[:, 3], ddof=1) / 4)
    diffs = (a - b).mean(axis=0)
    assert st["task_differences"] == pytest.approx(dict(zip("abcd", diffs, strict=True)))
    assert st["task_difference_unit"] == "deg" and st["tasks_a_lower"] == int(np.sum(diffs < 0))
    assert st["tasks_for_power"] == units_for_power(diffs)
    none = power_statement(b - 0.5, b, ["a", "b", "c", "d"])  # every task deterministic
    assert none["tasks_with_seed_variance"] == 0 and none["seeds_for_power"] is None
    assert none["largest_seed_variance_share"] is None and none["tasks_for_power"] is None  # all agree: -0.5


def test_the_task_unit_is_the_normalized_difference() -> None:
    """Two tasks of different scales: normalized by the reference, each weighs as a fraction of it."""
    b = np.array([[1.0, 100.0], [1.0, 100.0], [1.0, 100.0]])
    a = np.array([[0.5, 90.0], [0.5, 90.0], [0.5, 90.0]])
    ref = np.array([[2.0, 200.0]] * 3)
    st = power_statement(a, b, ["small", "large"], a / ref, b / ref)
    assert st["task_difference_unit"] == "fraction of the reference"
    assert st["task_differences"] == pytest.approx({"small": -0.25, "large": -0.05})
    assert st["mean_task_difference"] == pytest.approx(-0.15) and st["tasks_a_lower"] == 2
    # mean -0.15, sd 0.1414: ((2.8016 * 0.1414) / 0.15)^2 = 6.98 -> 7 tasks
    assert st["tasks_for_power"] == 7


def test_the_board_names_both_intervals_and_both_power_units() -> None:
    pytest.importorskip("rliable")
    from brhl_benchmarks.protocol import Protocol
    from brhl_benchmarks.report.intervals import across_scenarios
    from brhl_benchmarks.report.markdown import across_markdown

    scen = ["nominal", "white_noise", "mismatch"]
    rng = np.random.default_rng(1)
    values = {"pd": np.tile([5.0, 6.0, 7.0], (5, 1)), "open_closed_ilc": np.tile([0.3, 1.0, 0.2], (5, 1)),
              "computed_torque": np.tile([1.0, 1.2, 0.9], (5, 1))}
    values["computed_torque"][:, 1] += rng.normal(0.0, 0.1, size=5)  # only white_noise varies over seeds
    rows = [{"entry": e, "scenario": s, "seed": seed, "iteration": 2, "status": "ok", "rms_deg": float(m[seed, j])}
            for e, m in values.items() for j, s in enumerate(scen) for seed in range(5)]
    res = across_scenarios(rows, {"track": scen}, 2, list(values))
    rec = res["track"]["normalized"]["open_closed_ilc"]
    assert rec["iqm_ci95"][1] - rec["iqm_ci95"][0] < rec["iqm_ci95_tasks"][1] - rec["iqm_ci95_tasks"][0]
    pair = next(c for c in res["track"]["probability_of_improvement"]
                if (c["a"], c["b"]) == ("open_closed_ilc", "computed_torque"))
    assert pair["tasks_with_seed_variance"] == 1 and pair["largest_seed_variance_task"] == "white_noise"
    assert pair["task_difference_unit"] == "fraction of the reference" and pair["tasks_a_lower"] == 3
    text = "\n".join(across_markdown(res, Protocol(tuple(values), tuple(scen), tuple(range(5)), 2)))
    assert "normalized IQM [runs 95 % CI] [tasks 95 % CI]" in text
    low, high = rec["iqm_ci95_tasks"]
    assert f"{rec['iqm']:.3f} [{rec['iqm_ci95'][0]:.3f}, {rec['iqm_ci95'][1]:.3f}] [{low:.3f}, {high:.3f}]" in text
    assert f"| {pair['seeds_for_power']} (1 of 3) |" in text and "| 3 of 3 |" in text
