"""The committed leaderboard is what the code produces now: a few of its cells, rerun, match bit for bit.

Bit for bit on a CPU of the model that ran the board (its header's ``cpu``). On another CPU model,
PyBullet's and numpy's floating-point paths differ in the last bits (measured on an AMD EPYC against a
board run on an Intel Xeon: relative differences of 3e-13 in a first trial, which learning carries to
4e-9 by the fourth iteration and, on the walking rig's contacts, to 1.5e-5 by the ninth), so there only
the first iteration is compared, to a relative 1e-9: the code is still the same, the CPU is not.

If this fails, the code that produced ``benchmarks/results/leaderboard/results.csv`` has changed in a
way that moves its numbers: rerun the board (`brhl-bench --out benchmarks/results/leaderboard`).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from brhl_benchmarks.execute import run_cell
from brhl_benchmarks.protocol import Cell
from brhl_benchmarks.provenance import cpu_name

pytestmark = pytest.mark.regression

BOARD = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "leaderboard" / "results.csv"
BOARD_CPU = json.loads(BOARD.with_name("leaderboard.json").read_text())["header"]["cpu"].rsplit(" (", 1)[0]
"""The CPU model that ran the committed board (its header says "<model> (<n> cores)")."""
SAME_CPU = BOARD_CPU == cpu_name()
"""Whether this machine's CPU model is the one that ran the committed board: then the rows match exactly."""
CELLS = [("pd", "nominal", 0), ("open_closed_ilc", "mismatch", 1), ("ppo_memory", "combined", 2),
         ("open_closed_ilc_paper", "white_noise", 3), ("closed_loop_ilc", "walk_nominal", 4),
         ("sac_residual", "sensor_noise", 0), ("ppo_learned_gain", "heldout_period", 1),
         ("norm_optimal_ilc", "heldout_initial", 2), ("ppo__seed1", "white_noise", 3)]
"""Cells of every kind: feedback, ILC, a memory agent, a preset whose trials blow up, walking (seed 4 of a
scenario without randomness: a proved copy), an SAC export, the held-out scenarios, model-based ILC, and
an RL agent's other training seed."""


def committed_rows() -> dict[tuple[str, str, int], list[dict]]:
    with BOARD.open() as f:
        rows = list(csv.DictReader(f))
    out: dict[tuple[str, str, int], list[dict]] = {}
    for r in rows:
        out.setdefault((r["entry"], r["scenario"], int(r["seed"])), []).append(r)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("entry, scenario, seed", CELLS)
def test_a_committed_cell_reproduces_bit_for_bit(entry: str, scenario: str, seed: int) -> None:
    committed = committed_rows()[(entry, scenario, seed)]
    rows, *_ = run_cell(Cell(entry, scenario, seed, len(committed)))
    assert [r["status"] for r in rows] == [r["status"] for r in committed]
    for fresh, old in zip(rows if SAME_CPU else rows[:1], committed, strict=SAME_CPU):
        for key in ("rms_deg", "rms_all_deg", "peak_err_deg", "effort_rms_nm"):
            where = (entry, scenario, seed, fresh["iteration"], key)
            if SAME_CPU:
                assert repr(fresh[key]) == old[key], where
            else:
                assert fresh[key] == pytest.approx(float(old[key]), rel=1e-9, nan_ok=True), where


def test_the_board_cpu_is_read_as_the_model_name_the_runner_writes() -> None:
    from brhl_benchmarks.provenance import header

    assert header("brhl-bench", 0.0)["cpu"].rsplit(" (", 1)[0] == cpu_name()
