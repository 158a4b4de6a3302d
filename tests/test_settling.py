"""The settling iteration's median over all runs, a run that never settles censored at K."""

from __future__ import annotations

import numpy as np
import pytest

from brhl_benchmarks.metrics import aggregate, censored_median
from brhl_benchmarks.protocol import Protocol

pytestmark = pytest.mark.unit


def test_the_censored_median_is_the_kaplan_meier_one() -> None:
    # every censoring at K: the empirical distribution, the smallest t where half have settled
    assert censored_median([3, 1, 2, 5, 4], 30) == 3
    assert censored_median([3, None, 2, None, 4], 30) == 4  # 3 of 5 settle: the 3rd smallest
    assert censored_median([3, None, None, None, 4], 30) is None  # 2 of 5: only known to be > K
    assert censored_median([1, 2, 3, 4, 5, 6, 7, 8, 9, 10], 30) == 5  # 10 runs: the 5th, not 5.5
    assert censored_median([1, 2, 3, 4, 5, None, None, None, None, None], 30) == 5  # half settle: defined
    assert censored_median([1, 2, 3, 4, None, None, None, None, None, None], 30) is None
    assert censored_median([7], 30) == 7 and censored_median([None], 30) is None and censored_median([], 30) is None


def test_one_seed_that_stops_settling_moves_it_at_most_one_rank() -> None:
    """Over the settling runs alone, losing the latest run halves the median; censored, it does not move."""
    settled = [1, 1, 24, 25, 26]
    one_lost = [1, 1, 24, 25, None]
    assert np.median(settled) == 24 and np.median([v for v in one_lost if v is not None]) == 12.5
    assert censored_median(settled, 30) == 24 and censored_median(one_lost, 30) == 24
    assert censored_median([1, None, 24, 25, 26], 30) == 25  # an early run lost: one rank up


def _rows(curves: dict[int, list[float]]) -> list[dict]:
    return [{"entry": "e", "scenario": "s", "seed": seed, "iteration": i + 1, "rms_deg": v, "rms_all_deg": v,
             "peak_err_deg": 2 * v, "effort_rms_nm": 10.0, "wall_s": 0.1, "status": "ok"}
            for seed, c in curves.items() for i, v in enumerate(c)]


def test_the_record_and_the_board_show_the_censored_median() -> None:
    from brhl_benchmarks.report.markdown import markdown

    never = [5.0, 4.0, 3.0, 3.0]
    curves = {0: [5.0, 1.0, 1.0, 1.0], 1: never, 2: [5.0, 3.0, 3.0, 1.5], 3: never, 4: never}
    (rec,) = aggregate(_rows(curves), 4)
    st = rec["settling"]["2"]
    assert st["settled"] == 2 and st["median"] == 3.0  # over the two that settle: (2 + 4) / 2
    assert st["median_censored"] is None and st["censored_at"] == 4  # 3 of 5 never settle
    head = {"brhl_gym": "x", "commit": "c", "date": "d", "cpu": "cpu", "python": "3", "wall_s": 1.0,
            "command": "brhl-bench"}
    text = markdown([rec], Protocol(("e",), ("s",), tuple(range(5)), 4), head)
    row = next(line for line in text.splitlines() if line.startswith("| `e`"))
    assert "| > 4 (2/5) |" in row
    (rec,) = aggregate(_rows({0: curves[0], 1: curves[2], 2: never}), 4)
    text = markdown([rec], Protocol(("e",), ("s",), (0, 1, 2), 4), head)
    assert "| 4 (2/3) |" in next(line for line in text.splitlines() if line.startswith("| `e`"))


def test_the_area_under_the_curve_is_the_sum_over_the_iterations() -> None:
    from brhl_benchmarks.report.markdown import markdown

    curves = {0: [5.0, 1.0, 1.0, 1.0], 1: [4.0, 4.0, 3.0, 3.0], 2: [5.0, 3.0, 3.0, 1.5]}
    (rec,) = aggregate(_rows(curves), 4)
    sums = [8.0, 14.0, 12.5]
    assert rec["auc_deg"]["mean"] == pytest.approx(np.mean(sums))
    assert rec["auc_deg"]["std"] == pytest.approx(np.std(sums, ddof=1))
    head = {"brhl_gym": "x", "commit": "c", "date": "d", "cpu": "cpu", "python": "3", "wall_s": 1.0,
            "command": "brhl-bench"}
    text = markdown([rec], Protocol(("e",), ("s",), (0, 1, 2), 4), head)
    header = next(line for line in text.splitlines() if line.startswith("| entry"))
    row = next(line for line in text.splitlines() if line.startswith("| `e`"))
    column = [c.strip() for c in header.strip("|").split("|")].index("AUC @1-4")
    assert [c.strip() for c in row.strip("|").split("|")][column] == f"{np.mean(sums):.1f} ± {np.std(sums, ddof=1):.1f}"
