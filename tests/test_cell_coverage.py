"""The coverage study of a cell's interval (benchmarks/studies/stats/cell_coverage.py) and the board's sentence."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from studies import load

from brhl_benchmarks.metrics import cell_coverage, summary

pytestmark = pytest.mark.unit

study = load("stats/cell_coverage")


def test_the_study_computes_the_boards_interval() -> None:
    """One row, the same generator: the study's batched bootstrap is the board's summary() interval."""
    x = np.array([1.3, 0.7, 2.9, 1.1, 1.6])
    ours = study.percentile_intervals(x[None], 0.95, np.random.default_rng(5))[0]
    assert ours.tolist() == pytest.approx(summary(x, seed=5)["ci95"], rel=1e-12)
    flat = study.percentile_intervals(np.full((2, 5), 0.4), 0.95, np.random.default_rng(0))
    np.testing.assert_allclose(flat, 0.4, rtol=1e-12)  # as summary(): a point where the runs are equal


def test_population_iqms_against_their_definitions() -> None:
    v = np.random.default_rng(0).gamma(2.0, 1.0, size=400)  # 400 values: the middle half is 200 of them
    assert study.discrete_iqm(v) == pytest.approx(stats.trim_mean(v, 0.25))
    # five values: mass 0.2 each, the quartiles cut x(2) and x(4) to 0.15 of mass
    assert study.discrete_iqm([1, 2, 3, 4, 100]) == pytest.approx((0.15 * 2 + 0.2 * 3 + 0.15 * 4) / 0.5)
    draws = np.random.default_rng(1).lognormal(0.0, 1.0, size=2_000_000)
    assert study.lognormal_iqm(1.0) == pytest.approx(stats.trim_mean(draws, 0.25), rel=2e-3)
    assert study.lognormal_iqm(1e-6) == pytest.approx(1.0)


def test_tukey_mclaughlin_against_scipy() -> None:
    """Eight runs: a quarter is two exactly, where scipy's trimming and ours agree."""
    x = np.random.default_rng(2).normal(size=(3, 8))
    ours = study.tukey_mclaughlin_intervals(x)
    for row, ci in zip(x, ours, strict=True):
        assert ci.tolist() == pytest.approx(stats.mstats.trimmed_mean_ci(row, limits=(0.25, 0.25)).tolist())


def test_the_percentile_interval_undercovers_a_normal_population_at_five_runs() -> None:
    """The bound: 5 runs all above (or all below) the centre, 2 / 32, is missed by any percentile interval."""
    rng = np.random.default_rng(3)
    cov = study.coverage(rng.standard_normal((400, 5)), 0.0, rng)
    assert 0.80 < cov["percentile_95"] < 0.93 and cov["percentile_99"] <= 1 - 2 / 32 + 0.02


def _board(folder: Path) -> Path:
    """A results.csv of two cells of five seeds at iteration 2 (one random, one deterministic)."""
    rng = np.random.default_rng(4)
    lines = ["entry,scenario,seed,iteration,rms_deg,rms_all_deg,peak_err_deg,effort_rms_nm,wall_s,status"]
    for entry, values in (("a", rng.lognormal(0.0, 0.5, 5)), ("b", np.full(5, 0.3))):
        for seed, v in enumerate(values):
            lines += [f"{entry},s,{seed},1,9.0,9.0,9.0,1.0,0.1,ok", f"{entry},s,{seed},2,{v},{v},{v},1.0,0.1,ok"]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.csv").write_text("\n".join(lines) + "\n")
    return folder


def test_the_study_runs_and_the_board_reads_what_it_saved(tmp_path: Path) -> None:
    from brhl_benchmarks.report.markdown import coverage_sentence

    board = _board(tmp_path / "board")
    out = tmp_path / "cov.json"
    result = study.main(["--board", str(board), "--trials", "40", "--cell-trials", "20", "--sizes", "5",
                         "--out", str(out)])
    saved = json.loads(out.read_text())
    assert saved["board_cells"]["cells"] == 1  # the deterministic cell is no population
    assert set(saved["populations"]) == {"normal", "lognormal_0.5", "lognormal_1", "board_shapes"}
    assert saved["summary"] == result["summary"] and saved["resamples"] == 2000
    low, high = saved["summary"]["5"]["percentile_95"]["low"], saved["summary"]["5"]["percentile_95"]["high"]
    assert low <= saved["populations"]["normal"]["5"]["percentile_95"] <= high
    read = cell_coverage(5, out)
    assert read["low"] == low and read["high"] == high and cell_coverage(10, out) is None
    assert cell_coverage(5, tmp_path / "absent.json") is None
    # the board's own sentence, from the checkout's file or, without it, the command that measures it
    text = coverage_sentence(7)
    assert "cell_coverage.py --sizes 7" in text and "not measured" in text


def test_the_study_refuses_bad_arguments(tmp_path: Path) -> None:
    for args in (["--sizes", "3"], ["--sizes", "x"], ["--trials", "0"], ["--board", str(tmp_path / "none")]):
        with pytest.raises(SystemExit) as exit_:
            study.main(args + ["--out", str(tmp_path / "x.json")])
        assert exit_.value.code == 2
