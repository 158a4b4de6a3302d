"""``python -m brhl_benchmarks``: the same as ``brhl-bench``."""

from brhl_benchmarks.run import main

main()
