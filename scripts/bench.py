"""Benchmark tsctl's control step, plant step and closed loop (see docs/performance.md).

Usage: ``python scripts/bench.py [--quick] [--json FILE] [--sweeps] [--write-docs]``,
the same as ``python -m benchmarks`` from the checkout's root (``--sweeps``: also the
sweep benchmarks on Dask). The benchmarks live in ``benchmarks/``, beside this folder
and outside the installed package.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout's benchmarks/

from benchmarks.__main__ import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
