"""``python -m brhl_benchmarks.report OUT``: the report of OUT again, from OUT/results.csv."""

import sys
from pathlib import Path

from brhl_benchmarks.report import regenerate

if len(sys.argv) != 2:
    sys.exit("usage: python -m brhl_benchmarks.report OUT  (a brhl-bench --out folder)")
print(regenerate(Path(sys.argv[1]))["markdown"])
