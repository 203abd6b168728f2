"""Benchmark tsctl's control step, plant step and closed loop (see docs/performance.md).

Usage: ``python scripts/bench.py [--quick] [--json FILE] [--sweeps]`` (``--sweeps``: also
the sweep benchmarks on Dask).
"""

from __future__ import annotations

import sys

from tsctl.bench import main

if __name__ == "__main__":
    sys.exit(main())
