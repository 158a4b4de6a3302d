"""``python -m benchmarks``: the same as ``brhl-bench``."""

from benchmarks.run import main

main()
