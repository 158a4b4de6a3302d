"""The default leaderboard with 2 workers and with 1, each from a cold cache: the speed-up and overhead factors.

Runs ``brhl-bench`` as a user does, once per worker count, in a subprocess with an empty
``BRHL_GYM_CACHE`` (no lifted model on disk), 2 workers first. Each run's own header gives its wall time
and overhead factor (wall x workers / (control steps x raw step cost)); this script saves them and the
speed-up, wall(1) / wall(2). Targets: speed-up at least 1.85, overhead factor at most 1.4. It takes as
long as the two boards (about an hour on 2 cores); run it on an otherwise idle machine.

    python benchmarks/studies/perf/runner_speedup.py [--keep benchmarks/results/leaderboard]
        [--out benchmarks/results/runner_speedup.json]

``--keep DIR`` writes the 2-worker board to DIR (the committed board can be this run); the 1-worker
board goes to a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from brhl_benchmarks.provenance import cpu_name, save_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py


def run_board(out: Path, workers: int) -> dict:
    """One default board with ``workers`` processes and a cold cache; its header and the command's wall time."""
    if out.exists():
        shutil.rmtree(out)
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, BRHL_GYM_CACHE=cache)
        cmd = [sys.executable, "-m", "brhl_benchmarks", "--out", str(out), "--workers", str(workers), "--no-progress"]
        start = time.perf_counter()
        subprocess.run(cmd, env=env, check=True)
        wall = time.perf_counter() - start
    header = json.loads((out / "leaderboard.json").read_text())["header"]
    return {"command_wall_s": wall, "wall_s": header["wall_s"], "physics": header["physics"],
            "commit": header["commit"]}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the default leaderboard with 2 workers and 1, cold caches")
    parser.add_argument("--keep", type=Path, default=None, help="write the 2-worker board here")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/runner_speedup.json"))
    args = parser.parse_args(argv)
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        runs["2"] = run_board(args.keep or Path(tmp) / "two", 2)
        runs["1"] = run_board(Path(tmp) / "one", 1)
    speedup = runs["1"]["wall_s"] / runs["2"]["wall_s"]
    result = {"cpu": cpu_name(), "runs": runs, "speedup": speedup, "target_speedup": 1.85,
              "target_overhead_factor": 1.4}
    for workers, run in runs.items():
        print(f"{workers} worker(s): {run['wall_s']:.0f} s, overhead factor {run['physics']['overhead_factor']:.2f}")
    print(f"speed-up with 2 workers: {speedup:.2f} (target >= 1.85)")
    save_json(args.out, result)
    return result


if __name__ == "__main__":
    main()
