"""Timers of the benchmarks: per-call statistics, call-by-call tails, rounds, the machine.

Not a test: they report numbers, never fail on a slow machine.
"""

from __future__ import annotations

import gc
import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from tsctl import __version__


def stats(samples_ns: Sequence[float]) -> dict[str, float]:
    """Median, quartiles, min and max of per-call times [ns]."""
    xs = sorted(float(x) for x in samples_ns)
    if len(xs) >= 2:
        q1, _, q3 = statistics.quantiles(xs, n=4, method="inclusive")
    else:
        q1 = q3 = xs[0]
    return {"median_ns": statistics.median(xs), "q1_ns": q1, "q3_ns": q3,
            "min_ns": xs[0], "max_ns": xs[-1], "samples": len(xs)}

def time_each_call(call: Callable[[int], None], count: int) -> dict[str, float]:
    """Time ``call(k)`` one by one, ``count`` times after one warm-up call; per-call [ns].

    Median, 99th percentile and max of the individual calls (the timer's own cost,
    tens of ns, included), for the tail a 1 kHz loop must fit.
    """
    call(0)
    times = np.empty(count)
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        clock = time.perf_counter_ns
        for k in range(count):
            start = clock()
            call(k)
            times[k] = clock() - start
    finally:
        if gc_was_enabled:
            gc.enable()
    return tail(times)


def tail(times_ns: np.ndarray) -> dict[str, float]:
    """Median, 99th percentile and max of per-call times [ns], and their number."""
    return {"median_ns": float(np.median(times_ns)),
            "p99_ns": float(np.percentile(times_ns, 99)),
            "max_ns": float(times_ns.max()), "calls": int(times_ns.size)}

def time_per_call(loop: Callable[[int], None], number: int, repeat: int,
                  setup: Callable[[], None] | None = None) -> dict[str, float]:
    """Time ``loop(number)`` ``repeat`` times; per-call statistics [ns].

    ``loop(n)`` runs the measured call ``n`` times; ``setup`` (untimed) runs before each
    sample. One warm-up sample is discarded. The garbage collector is off while timing.
    """
    samples = []
    gc_was_enabled = gc.isenabled()
    try:
        for k in range(repeat + 1):
            if setup is not None:
                setup()
            gc.disable()
            start = time.perf_counter_ns()
            loop(number)
            elapsed = time.perf_counter_ns() - start
            if gc_was_enabled:
                gc.enable()
            if k:  # sample 0 is the warm-up
                samples.append(elapsed / number)
    finally:
        if gc_was_enabled:
            gc.enable()
    return stats(samples)

def time_in_rounds(runs: dict[str, Callable[[], int]], rounds: int
                   ) -> tuple[dict[str, list[int]], dict[str, int]]:
    """Wall time [ns] of each run of ``runs``, in ``rounds`` rounds of one run of each.

    So that a slow spell of the shared machine falls on all of them alike rather than on
    the repeats of one. Returns the wall times per label and the steps each run returns.
    """
    walls: dict[str, list[int]] = {label: [] for label in runs}
    steps: dict[str, int] = {}
    for _ in range(rounds):
        for label, run in runs.items():
            start = time.perf_counter_ns()
            steps[label] = run()
            walls[label].append(time.perf_counter_ns() - start)
    return walls, steps

def machine() -> dict[str, Any]:
    """The machine and versions the numbers were measured on."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "tsctl": __version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
    }
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        lscpu = ""
    for line in lscpu.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("Model name", "CPU(s)", "Thread(s) per core", "Hypervisor vendor",
                           "L2 cache", "L3 cache", "CPU max MHz"):
            info[key.strip()] = value.strip()
    try:
        info["loadavg_start"] = list(os.getloadavg())
    except OSError:
        pass
    return info
