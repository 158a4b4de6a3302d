"""The report's figures from a synthetic board: every figure written, listed on the page, readable labels."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from brhl_benchmarks.metrics import aggregate
from brhl_benchmarks.report.figures import figures
from brhl_benchmarks.report.intervals import across_scenarios, scenario_sets
from brhl_benchmarks.report.page import FIGURES, page
from brhl_benchmarks.scenarios import SCENARIOS

pytestmark = pytest.mark.integration

ENTRIES = ("open_closed_ilc", "norm_optimal_ilc", "computed_torque", "pd", "ppo", "ppo__seed1")
SCENARIO_NAMES = ("nominal", "white_noise", "period_0.9s", "torque_bias", "mr_damper")
K, SEEDS = 6, (0, 1, 2, 3, 4)
LEVEL = {"open_closed_ilc": 0.05, "norm_optimal_ilc": 0.08, "computed_torque": 0.2, "pd": 1.0, "ppo": 0.3,
         "ppo__seed1": 0.4}


def synthetic_rows() -> list[dict]:
    """E_RMS falling from 5 deg towards a level per entry (PD flat), with noise per seed and iteration."""
    rng = np.random.default_rng(0)
    rows = []
    for e in ENTRIES:
        for s in SCENARIO_NAMES:
            scale = 12.0 if s == "mr_damper" else 5.0
            for seed in SEEDS:
                for k in range(1, K + 1):
                    level = LEVEL[e] * scale
                    rms = level + (0 if e == "pd" else (scale - level) * 0.5 ** k)
                    rows.append({"entry": e, "scenario": s, "seed": seed, "iteration": k, "status": "ok",
                                 "rms_deg": rms * rng.lognormal(0, 0.1), "rms_all_deg": rms, "peak_err_deg": 2 * rms,
                                 "effort_rms_nm": 20.0, "wall_s": 0.1})
    return rows


@pytest.fixture(scope="module")
def board(tmp_path_factory) -> Path:
    rows = synthetic_rows()
    protocol = SimpleNamespace(entries=ENTRIES, scenarios=SCENARIO_NAMES, seeds=SEEDS, iterations=K)
    track = [s for s in SCENARIO_NAMES if SCENARIOS[s].env_id == "BRHL/Track-v0"]
    across = across_scenarios(rows, scenario_sets(track, SCENARIOS), K, list(ENTRIES))
    out = tmp_path_factory.mktemp("figures")
    written = figures(aggregate(rows, K), protocol, out, across, rows=rows)
    (out / "written.json").write_text(json.dumps([p.name for p in written]))
    (out / "across.json").write_text(json.dumps(across, default=str))
    return out


def test_every_new_figure_is_written_and_listed_on_the_page(board: Path) -> None:
    written = set(json.loads((board / "written.json").read_text()))
    new = {"fig_headline.png", "fig_iqm_iterations.png", "fig_iqm_iterations_scenarios.png", "fig_settled.png",
           "fig_ranks.png", "fig_paired_differences.png", "fig_intervals.png"}
    assert new <= written
    assert new <= {name for name, _ in FIGURES}
    for name in new:
        assert (board / "figures" / name).stat().st_size > 10_000
    data = {"header": {k: "-" for k in ("brhl_gym", "commit", "date", "cpu", "python", "wall_s", "command")},
            "protocol": {"iterations": K, "seeds": list(SEEDS), "scenarios": []}, "aggregates": [],
            "across_scenarios": {}}
    html = page(data, sorted(written))
    assert all(f'src="figures/{name}"' in html for name in new)


def test_the_headline_draws_one_row_per_family_at_most(board: Path) -> None:
    from PIL import Image

    across = json.loads((board / "across.json").read_text())
    from brhl_benchmarks.report.curves import best_per_family

    rows = best_per_family(across)
    assert [f for f, _, _ in rows] == ["ILC", "model-based ILC", "feedback", "RL"]
    assert ("RL", "ppo", False) in rows  # two training seeds: not compared
    width, height = Image.open(board / "figures" / "fig_headline.png").size
    assert width <= 1600 and height < 700  # a laptop's width at most, a short panel


def test_the_interval_figure_fits_a_laptop_width_with_few_rows_per_panel(board: Path) -> None:
    from PIL import Image

    width, _ = Image.open(board / "figures" / "fig_intervals.png").size
    assert width <= 1300
