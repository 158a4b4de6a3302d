"""``python -m brhl_benchmarks``: the same as ``brhl-bench``."""

import sys

from brhl_benchmarks.cli import main

sys.exit(main())
