"""``python -m brhl_benchmarks``: the same as ``brhl-bench``."""

import sys

from brhl_benchmarks.run import main

sys.exit(main())
