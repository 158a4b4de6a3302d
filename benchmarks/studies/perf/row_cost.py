"""What a board's row costs per entry, against the tuned open-closed ILC's: issue 30's RL row cost target.

Reads a board's ``results.csv`` (no run): per entry (its training seeds pooled with it), the mean ``wall_s``
of a row (one iteration: its steps, the controller's update after it and the trial's metrics) over the
ideal-knee Track-v0 scenarios, and that mean over the tuned open-closed ILC's on the same scenarios. Rows
without a wall time (proved copies) are left out. The RL agents act in numpy on the board
(:class:`brhl_baselines.numpy_policy.NumpyPolicy`); the target is at most 1.3 x the ILC's row for every
trained entry. Both costs come from the same run, so the machine's speed cancels.

    python benchmarks/studies/perf/row_cost.py [--board benchmarks/results/leaderboard] [--out PATH]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

from brhl_benchmarks.entries import SEED_MARK, trained
from brhl_benchmarks.provenance import save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py
from common import RESULTS  # noqa: E402

REFERENCE = "open_closed_ilc"
TARGET = 1.3
"""An RL row's cost over the tuned ILC's, at most."""
SCENARIOS = ("nominal", "white_noise", "white_noise_high", "sensor_noise", "initial_error", "mismatch", "combined",
             "heldout_period", "heldout_initial")
"""The default board's ideal-knee Track-v0 scenarios."""


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--board", type=Path, default=Path("benchmarks/results/leaderboard"))
    p.add_argument("--out", type=Path, default=RESULTS / "row_cost.json")
    args = p.parse_args(argv)
    path = args.board / "results.csv"
    if not path.is_file():
        p.error(f"--board must be a board's folder with results.csv; {path} does not exist")
    walls: dict[str, list[float]] = defaultdict(list)
    with path.open() as f:
        for r in csv.DictReader(f):
            wall = float(r["wall_s"]) if r["wall_s"] else math.nan
            if r["scenario"] in SCENARIOS and math.isfinite(wall):
                walls[r["entry"].partition(SEED_MARK)[0]].append(wall)
    if REFERENCE not in walls:
        p.error(f"--board: {path} has no timed rows of {REFERENCE} on {', '.join(SCENARIOS)}")
    reference = sum(walls[REFERENCE]) / len(walls[REFERENCE])
    entries = {}
    for name in sorted(walls, key=lambda n: sum(walls[n]) / len(walls[n])):
        mean = sum(walls[name]) / len(walls[name])
        rl = trained(name)
        entries[name] = {"rows": len(walls[name]), "mean_row_ms": round(mean * 1e3, 3),
                         "ratio_to_ilc": round(mean / reference, 3), "rl": rl}
        print(f"{name:28s} {mean * 1e3:7.2f} ms a row, {mean / reference:.3f} x {REFERENCE}"
              + ("  (RL)" if rl else ""))
    worst = max((e["ratio_to_ilc"] for e in entries.values() if e["rl"]), default=None)
    met = worst is not None and worst <= TARGET
    print(f"the dearest RL entry's row: {worst} x {REFERENCE}'s (target <= {TARGET}): {met}")
    result = {"command": "python benchmarks/studies/perf/row_cost.py", "board": str(args.board),
              "scenarios": list(SCENARIOS), "reference": REFERENCE, "target": TARGET, "worst_rl_ratio": worst,
              "met": met, "entries": entries}
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
