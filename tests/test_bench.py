"""The leaderboard runner and report: a tiny protocol end to end, resume, executors, aggregation."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from brhl_benchmarks import entries as entries_module
from brhl_benchmarks.cli import run
from brhl_benchmarks.execute import run_cells
from brhl_benchmarks.metrics import aggregate, iqm, iterations_to, max_rise, summary
from brhl_benchmarks.protocol import Cell, Protocol
from brhl_benchmarks.results import COLUMNS, read_cell
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.integration

TINY = ["--entries", "pd,open_closed_ilc", "--scenarios", "nominal,white_noise", "--seeds", "0,1",
        "--iterations", "3", "--no-progress"]


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _without_wall(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "serial"
    report = run([*TINY, "--workers", "1", "--out", str(out)])
    return out, report


def test_tiny_protocol_end_to_end(tiny_run):
    out, report = tiny_run
    rows = _rows(out / "results.csv")
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) == 2 * 2 * 2 * 3
    assert {(r["entry"], r["scenario"], r["seed"]) for r in rows} == {
        (e, s, str(seed)) for e in ("pd", "open_closed_ilc") for s in ("nominal", "white_noise") for seed in (0, 1)}
    assert all(r["status"] == "ok" for r in rows)
    for name in ("leaderboard.md", "leaderboard.json", "figures/fig2_knee_tracking.png",
                 "figures/fig3_rms_nominal.png", "figures/fig4_rms_white_noise.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0
    md = (out / "leaderboard.md").read_text()
    assert "## nominal" in md and "## white_noise" in md and "`open_closed_ilc`" in md and "Command: `brhl-bench" in md
    # the PD controller does not learn: the same E_RMS in every nominal iteration
    pd = [float(r["rms_deg"]) for r in rows if r["entry"] == "pd" and r["scenario"] == "nominal" and r["seed"] == "0"]
    assert pd[0] == pd[1] == pd[2]
    ilc = [float(r["rms_deg"]) for r in rows if r["entry"] == "open_closed_ilc" and r["scenario"] == "nominal"
           and r["seed"] == "0"]
    assert ilc[2] < ilc[0]
    # rows whose scenario tuned the entry are labelled in-sample, in the table and in the JSON
    assert "| `open_closed_ilc` *in-sample* |" in md and "| `pd` |" in md and "`pd` *in-sample*" not in md
    recs = {(r["entry"], r["scenario"]): r for r in report["data"]["aggregates"]}
    assert recs[("open_closed_ilc", "nominal")]["in_sample"] and not recs[("pd", "nominal")]["in_sample"]
    # the aggregates across scenarios, with their population
    assert "## Across scenarios" in md and "2 seeds x 2 scenarios (nominal, white_noise)" in md
    across = report["data"]["across_scenarios"]["track"]
    assert across["scenarios"] == ["nominal", "white_noise"] and set(across["aggregates"]) == {"pd", "open_closed_ilc"}
    for name in ("performance_profile.png", "fig_intervals.png", "fig_heatmap.png"):
        assert (out / "figures" / name).stat().st_size > 0


def test_in_sample_names_known_entries_and_scenarios_and_no_held_out_one():
    from brhl_benchmarks.entries import ENTRIES, in_sample
    from brhl_benchmarks.scenarios import HELD_OUT, SCENARIOS

    assert all(set(e.in_sample) <= set(SCENARIOS) for e in ENTRIES.values())
    assert HELD_OUT and all(SCENARIOS[s].held_out for s in HELD_OUT)
    assert not any(in_sample(e, s) for e in ENTRIES for s in HELD_OUT)
    assert in_sample("open_closed_ilc", "white_noise") and not in_sample("open_closed_ilc_paper", "nominal")


def test_resume_after_an_interrupted_run_gives_the_same_results(tiny_run, tmp_path):
    out, _ = tiny_run
    protocol = Protocol(("pd", "open_closed_ilc"), ("nominal", "white_noise"), (0, 1), 3)
    cells = protocol.cells()
    # an "interrupted" run: only some cells finished, one file truncated mid-write, one corrupted
    partial = tmp_path / "partial"
    run_cells(cells[:5], partial, workers=1, progress=False)
    truncated = partial / "cells" / f"{cells[1].name}.csv"
    truncated.write_text(truncated.read_text()[:-20])
    corrupted = partial / "cells" / f"{cells[2].name}.csv"
    corrupted.write_text(corrupted.read_text().replace("ok", "??").replace(",3,", ",7,"))
    assert read_cell(partial, cells[1]) is None and read_cell(partial, cells[3]) is not None
    counts = run_cells(cells, partial, workers=1, resume=True, progress=False)
    assert counts["skipped"] == 3 and counts["run"] == 5
    run([*TINY, "--workers", "1", "--out", str(partial), "--resume"])
    assert _without_wall(_rows(partial / "results.csv")) == _without_wall(_rows(out / "results.csv"))


def test_process_pool_and_serial_give_identical_results(tiny_run, tmp_path):
    out, _ = tiny_run
    run([*TINY, "--workers", "2", "--out", str(tmp_path)])
    assert _without_wall(_rows(tmp_path / "results.csv")) == _without_wall(_rows(out / "results.csv"))


def test_ray_executor_gives_identical_results(tiny_run, tmp_path):
    pytest.importorskip("ray")
    out, _ = tiny_run
    run([*TINY, "--executor", "ray", "--out", str(tmp_path)])
    assert _without_wall(_rows(tmp_path / "results.csv")) == _without_wall(_rows(out / "results.csv"))


def test_a_failing_cell_is_recorded_and_the_others_go_on(tmp_path, monkeypatch):
    def broken(env):
        raise RuntimeError("controller exploded")

    monkeypatch.setitem(entries_module.ENTRIES, "pd", replace(entries_module.ENTRIES["pd"], make=broken))
    run(["--entries", "pd,computed_torque", "--scenarios", "nominal", "--seeds", "0", "--iterations", "2",
         "--workers", "1", "--no-progress", "--out", str(tmp_path)])
    rows = _rows(tmp_path / "results.csv")
    failed = [r for r in rows if r["entry"] == "pd"]
    assert len(failed) == 1 and failed[0]["status"].startswith("failed: RuntimeError: controller exploded")
    assert [r["status"] for r in rows if r["entry"] == "computed_torque"] == ["ok", "ok"]
    assert "(1 failed)" in (tmp_path / "leaderboard.md").read_text()


def test_unknown_names_are_errors_that_list_the_valid_ones(capsys):
    with pytest.raises(SystemExit):
        run(["--entries", "pd,nonsense", "--no-progress"])
    err = capsys.readouterr().err
    assert "nonsense" in err and "open_closed_ilc" in err and "computed_torque" in err
    with pytest.raises(SystemExit):
        run(["--scenarios", "stormy"])
    assert "white_noise_high" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        run(["--seeds", "1,x"])
    assert "integers" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        run(["--iterations", "0", "--no-progress"])
    assert "--iterations" in capsys.readouterr().err


def test_help_lists_entries_and_scenarios(capsys):
    with pytest.raises(SystemExit):
        run(["--help"])
    out = capsys.readouterr().out
    for name in ("open_closed_ilc_paper", "td3_residual", "combined", "mismatch", "--executor", "--resume"):
        assert name in out


def test_metrics_against_hand_values():
    assert iterations_to([5.0, 3.0, 1.9, 2.5]) == 3
    assert iterations_to([5.0, 3.0]) is None
    assert max_rise([5.0, 3.0, 3.5, 1.0, 1.2]) == pytest.approx(0.5)
    assert max_rise([3.0, 2.0, 1.0]) == 0.0
    assert iqm([1.0, 2.0, 3.0, 4.0, 100.0]) == pytest.approx(3.0)  # trims one value at each end
    s = summary([2.0, 2.0, 2.0])
    assert s["mean"] == s["iqm"] == 2.0 and s["std"] == 0.0 and s["ci95"] == [2.0, 2.0]
    s = summary([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    assert s["ci95"][0] <= s["iqm"] <= s["ci95"][1] and s["ci95"][0] < s["ci95"][1]


def test_aggregate_counts_not_reached_as_k_plus_one():
    k = 3
    curves = {0: [3.0, 1.5, 1.0], 1: [3.0, 2.5, 2.2], 2: [1.0, 0.9, 0.8]}
    rows = [{"entry": "e", "scenario": "s", "seed": seed, "iteration": i + 1, "rms_deg": v, "rms_all_deg": v,
             "peak_err_deg": 2 * v, "effort_rms_nm": 10.0, "wall_s": 0.1, "status": "ok"}
            for seed, c in curves.items() for i, v in enumerate(c)]
    (rec,) = aggregate(rows, k)
    assert rec["reached"] == 2
    assert rec["iterations_to_2deg"]["mean"] == pytest.approx((2 + 4 + 1) / 3)
    assert rec["rms_deg_at"][3]["mean"] == pytest.approx((1.0 + 2.2 + 0.8) / 3)
    assert rec["rms_deg_at"][1]["mean"] == pytest.approx(7.0 / 3)
    assert rec["peak_err_deg"]["mean"] == pytest.approx(2 * 4.0 / 3)
    assert rec["max_rise_deg"]["mean"] == 0.0
    assert np.allclose(rec["mean_curve"], np.mean(list(curves.values()), axis=0))
    assert math.isfinite(rec["wall_s_per_iteration"]["mean"])


def test_cells_are_named_and_ordered():
    p = Protocol(("a", "b"), ("x",), (0, 1), 2)
    assert [c.name for c in p.cells()] == ["a__x__0", "a__x__1", "b__x__0", "b__x__1"]
    assert p.cells()[0] == Cell("a", "x", 0, 2)


def test_a_killed_run_resumes_to_the_same_results(tiny_run, tmp_path):
    """SIGKILL mid-run loses at most the cells in flight; --resume completes the identical results."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out, _ = tiny_run
    target = tmp_path / "killed"
    cmd = [sys.executable, "-m", "brhl_benchmarks", *TINY, "--workers", "1", "--out", str(target)]
    env = dict(os.environ)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            cwd=Path(__file__).resolve().parents[1])
    deadline = time.time() + 60
    while time.time() < deadline and len(list((target / "cells").glob("*.csv"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = list((target / "cells").glob("*.csv"))
    assert 2 <= len(finished) < 8, "the kill should land mid-run"
    assert not (target / "results.csv").exists()
    run([*TINY, "--workers", "1", "--out", str(target), "--resume"])
    assert _without_wall(_rows(target / "results.csv")) == _without_wall(_rows(out / "results.csv"))


def test_a_worker_that_dies_is_recorded_and_the_others_go_on(tmp_path, monkeypatch):
    import multiprocessing
    import os

    if multiprocessing.get_start_method() != "fork":
        pytest.skip("the patched entry reaches the workers only when they are forked")

    def die(env):
        os._exit(3)

    monkeypatch.setitem(entries_module.ENTRIES, "pd", replace(entries_module.ENTRIES["pd"], make=die))
    run(["--entries", "pd,computed_torque", "--scenarios", "nominal", "--seeds", "0,1", "--iterations", "2",
         "--workers", "2", "--no-progress", "--out", str(tmp_path)])
    rows = _rows(tmp_path / "results.csv")
    assert [r["status"] for r in rows if r["entry"] == "pd"] == ["failed: the worker process died"] * 2
    assert [r["status"] for r in rows if r["entry"] == "computed_torque"] == ["ok"] * 4


def test_make_env_builds_each_scenario_and_refuses_unknown_ones() -> None:
    from brhl_benchmarks.scenarios import SCENARIOS, make_env

    env = make_env("mr_damper", damper_model="bouc_wen")  # a scenario's options can be overridden
    try:
        assert env.unwrapped.knee_actuator == "mr_damper" and env.unwrapped.knee.model == "bouc_wen"
        assert env.unwrapped.disturbances == SCENARIOS["mr_damper"].disturbances
    finally:
        env.close()
    held = make_env("heldout_period")  # the 1.0 s gait: 200 steps, and a TimeLimit that lets them run
    try:
        assert held.unwrapped.n_steps == 200 and held.spec.max_episode_steps == 200
    finally:
        held.close()
    with pytest.raises(ArgumentError, match="scenario"):
        make_env("hurricane")


def _curve_rows(curves: dict[int, list[float]], statuses: dict[int, list[str]] | None = None) -> list[dict]:
    return [{"entry": "e", "scenario": "s", "seed": seed, "iteration": i + 1, "rms_deg": v, "rms_all_deg": v,
             "peak_err_deg": 2 * v, "effort_rms_nm": 10.0, "wall_s": 0.1,
             "status": (statuses or {}).get(seed, ["ok"] * len(c))[i]}
            for seed, c in curves.items() for i, v in enumerate(c)]


def test_a_lucky_dip_is_not_settling():
    """First touch counts a dip below 2 deg that does not last; settling does not."""
    from brhl_benchmarks.metrics import settled_at

    dip = [5.0, 1.9, 2.5, 2.4, 2.6]
    assert iterations_to(dip) == 2 and settled_at(dip) is None
    assert settled_at([5.0, 1.9, 2.5, 1.5, 1.2]) == 4
    assert settled_at([1.0, 1.0]) == 1 and settled_at([]) is None
    (rec,) = aggregate(_curve_rows({0: dip, 1: [5.0, 1.9, 2.5, 1.5, 1.2], 2: [3.0, 2.0, 2.1, 2.2, 2.3]}), 5)
    st = rec["settling"]["2"]
    assert st == {"settled": 1, "of": 3, "median": 4.0, "median_censored": None, "censored_at": 5}
    assert rec["reached"] == 2  # first touch, kept and labelled as such


def test_a_deterministic_cell_is_one_run():
    same = [4.0, 2.0, 1.0]
    (rec,) = aggregate(_curve_rows({0: same, 1: same, 2: same}), 3)
    assert rec["deterministic"] and rec["runs"] == 1
    assert rec["rms_deg_at"][3]["n"] == 1 and math.isnan(rec["rms_deg_at"][3]["std"])
    (noisy,) = aggregate(_curve_rows({0: same, 1: [4.0, 2.0, 1.1], 2: same}), 3)
    assert not noisy["deterministic"] and noisy["runs"] == 3
    assert noisy["rms_deg_at"][3]["std"] == pytest.approx(np.std([1.0, 1.1, 1.0], ddof=1))  # the sample std


def test_the_board_says_deterministic_instead_of_an_interval():
    from brhl_benchmarks.report.markdown import markdown

    same = [4.0, 2.0, 1.0]
    aggregates = aggregate(_curve_rows({0: same, 1: same}), 3)
    text = markdown(aggregates, Protocol(("e",), ("s",), (0, 1), 3), {"brhl_gym": "x", "commit": "c", "date": "d",
                                                                       "cpu": "cpu", "python": "3", "wall_s": 1.0,
                                                                       "command": "brhl-bench"})
    row = next(line for line in text.splitlines() if line.startswith("| `e`"))
    assert "deterministic" in row and "±" not in row and "3 (1/1)" in row


def test_cells_run_dearest_first_and_the_header_has_the_overhead_factor(tiny_run):
    from brhl_benchmarks.overhead import longest_first, physics_kind

    cells = [Cell("pd", "nominal", 0, 3), Cell("pd", "walk_nominal", 0, 3), Cell("pd", "mr_damper", 0, 3)]
    costs = {physics_kind(cells[0]): {"step_s": 1e-4, "steps_per_trial": 160},
             physics_kind(cells[1]): {"step_s": 4e-4, "steps_per_trial": 160},
             physics_kind(cells[2]): {"step_s": 2e-4, "steps_per_trial": 160}}
    assert [c.scenario for c in longest_first(cells, costs)] == ["walk_nominal", "mr_damper", "nominal"]
    _, report = tiny_run
    physics = report["data"]["header"]["physics"]
    assert set(physics["raw_step_us"]) == {"BRHL/Track-v0"} and physics["raw_step_us"]["BRHL/Track-v0"] > 0
    # 8 cells of 3 trials of 160 steps at the measured raw cost, against the cells' wall time on one worker;
    # the header rounds seconds to 1 ms and the raw step to 0.1 us: the two agree within those roundings
    steps = 8 * 3 * 160
    expected = steps * physics["raw_step_us"]["BRHL/Track-v0"] * 1e-6
    assert physics["cells_run"] == 8 and physics["physics_s"] == pytest.approx(expected, abs=5e-4 + steps * 0.05e-6)
    # both parts rounded to 1 ms and the factor to 0.01: within 0.02
    assert physics["overhead_factor"] == pytest.approx(physics["cells_wall_s"] / physics["physics_s"], abs=0.02)
    assert "overhead factor" in report["markdown"]
    # against each cell's own physics: its last trial replayed, read back from the cells' physics files
    out, _ = tiny_run
    replays = [json.loads(p.read_text()) for p in sorted((out / "cells").glob("*.physics.json"))]
    assert len(replays) == 8 == physics["replays"] == physics["replays_identical"]
    assert all(r["physics_identical"] is True for r in replays)
    assert physics["physics_replayed_s"] == pytest.approx(sum(3 * 160 * r["physics_step_s"] for r in replays), abs=5e-4)
    assert physics["overhead_factor_replayed"] == pytest.approx(
        physics["cells_wall_s"] / physics["physics_replayed_s"], abs=0.02)
    assert f"overhead factor {physics['overhead_factor_replayed']}." in report["markdown"]
    # where the wall time went: the trials (the rows' wall times) within the cells within the run
    rows = [r for p in sorted((out / "cells").glob("*.csv")) for r in csv.DictReader(p.open())]
    assert physics["trials_s"] == pytest.approx(sum(float(r["wall_s"]) for r in rows), abs=2e-3)
    assert physics["trials_s"] < physics["cells_s"] == pytest.approx(sum(r["cell_s"] for r in replays), abs=2e-3)
    assert physics["cells_s"] <= physics["cells_wall_s"] * physics["workers"]
    assert physics["design_s"] == 0.0  # no entry of this run identifies a model


def test_design_identifies_each_missing_model_once_before_the_cells(monkeypatch):
    """One identification per physics kind of the cells whose entry identifies a model, none for the others."""
    from brhl_benchmarks import execute

    made = []
    monkeypatch.setattr(execute, "warm_cache", lambda scenario, env_kwargs: made.append((scenario, env_kwargs)))
    cells = [Cell("norm_optimal_ilc", "nominal", 0, 3), Cell("norm_optimal_ilc", "white_noise", 1, 3),
             Cell("norm_optimal_ilc", "walk_nominal", 0, 3), Cell("pd", "mr_damper", 0, 3)]
    assert execute.design(cells, workers=1) >= 0.0
    assert made == [("nominal", ""), ("walk_nominal", "")]  # white noise shares nominal's physics kind
    made.clear()
    assert execute.design([Cell("pd", "nominal", 0, 3)], workers=2) >= 0.0 and made == []


def test_a_scenario_without_randomness_runs_once_only_after_two_seeds_agree(tmp_path, monkeypatch):
    """Seeds 2 and 3 of `nominal` are copies of seed 0 once seeds 0 and 1 agree bit for bit; they equal a run.

    A controller that draws unseeded random numbers gives seeds 0 and 1 different rows: its other seeds run.
    """
    from brhl_benchmarks.execute import run_cell

    (tmp_path / "noisy_ctrl.py").write_text(
        "import numpy as np\n"
        "class Noisy:\n"
        "    def __init__(self):\n"
        "        self.rng = np.random.default_rng()  # unseeded: differs from cell to cell\n"
        "    def predict(self, obs, state=None, episode_start=None, deterministic=True):\n"
        "        return self.rng.uniform(-0.1, 0.1, 3).astype(np.float32), state\n"
        "def make(env):\n"
        "    return Noisy()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "board"
    report = run(["--entries", "pd,noisy_ctrl:make", "--scenarios", "nominal,white_noise", "--seeds", "0,1,2,3",
                  "--iterations", "2", "--workers", "1", "--no-progress", "--out", str(out)])
    cells = out / "cells"
    assert sorted(p.name for p in cells.glob("*.copy.json")) == ["pd__nominal__2.copy.json", "pd__nominal__3.copy.json"]
    assert report["data"]["header"]["physics"]["cells_copied"] == 2
    assert report["data"]["header"]["physics"]["cells_run"] == 14
    copied = read_cell(out, Cell("pd", "nominal", 3, 2))
    ran, *_ = run_cell(Cell("pd", "nominal", 3, 2))
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(copied) == strip(ran) and all(math.isnan(r["wall_s"]) for r in copied)
    rec = next(r for r in report["data"]["aggregates"] if r["entry"] == "pd" and r["scenario"] == "nominal")
    assert rec["deterministic"] and rec["seeds"] == [0, 1, 2, 3]
    noisy = next(r for r in report["data"]["aggregates"]
                 if r["entry"] == "noisy_ctrl:make" and r["scenario"] == "nominal")
    assert not noisy["deterministic"] and noisy["runs"] == 4
    # a resume keeps the copies and reruns nothing
    again = run(["--entries", "pd,noisy_ctrl:make", "--scenarios", "nominal,white_noise", "--seeds", "0,1,2,3",
                 "--iterations", "2", "--workers", "1", "--no-progress", "--out", str(out), "--resume"])
    assert again["data"]["header"]["physics"]["cells_run"] == 0
    assert again["data"]["header"]["physics"]["cells_copied"] == 2


def test_compare_measures_what_a_solver_setting_moves(tiny_run, tmp_path) -> None:
    """``brhl-bench compare``, as a user runs it: a board against itself moves nothing; against the same
    protocol with a coarse solver residual, the learning entry's errors move and the header says why."""
    import subprocess
    import sys

    base, _ = tiny_run
    coarse = tmp_path / "coarse"
    run([*TINY, "--workers", "1", "--out", str(coarse), "--env-kwargs", '{"solver_residual": 0.001}'])
    script = [sys.executable, "-m", "brhl_benchmarks", "compare"]
    same = subprocess.run([*script, str(base), str(base), "--out", str(tmp_path / "same.json")],
                          capture_output=True, text=True, timeout=120)
    assert same.returncode == 0, same.stderr
    data = json.loads((tmp_path / "same.json").read_text())
    assert data["rms_change"]["max"] == 0.0 and data["moved"]["pairs"] == [] and data["ranking"]["same_top"]
    proc = subprocess.run([*script, str(base), str(coarse), "--moved", "1e-9", "--out", str(tmp_path / "c.json")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "c.json").read_text())
    assert data["other"]["env_kwargs"] == {"solver_residual": 0.001} and data["base"]["env_kwargs"] == {}
    assert data["pairs"] == 4 and data["rms_change"]["max"] > 0.0
    assert {p["entry"] for p in data["moved"]["pairs"]} >= {"open_closed_ilc"}
    assert "relative change" in proc.stdout and "moved: open_closed_ilc" in proc.stdout
    missing = subprocess.run([*script, str(base), str(tmp_path / "nowhere")], capture_output=True, text=True,
                             timeout=120)
    assert missing.returncode != 0 and "nowhere/leaderboard.json does not exist" in missing.stderr
    bad = subprocess.run([*script, str(base), str(base), "--under", "0"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--under must be a positive number" in bad.stderr
