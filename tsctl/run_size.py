"""Runs too large for memory or too long to wait for are refused before they start.

A run records every control step: ``steps = rate × duration`` rows of the joint signals
and the diagnostics. :func:`check_run_size` refuses, with the figures and the options
to change, a run

- of more than :data:`MAX_STEPS` control steps (at the step cost of
  ``docs/performance.md``, :data:`STEP_COST` each, hours of computing), or
- whose arrays would not fit in the memory available (``MemAvailable`` of
  ``/proc/meminfo``, else the physical memory), with :data:`MEMORY_SHARE` to spare.
"""

from __future__ import annotations

import os

from .exceptions import ConfigError

MAX_STEPS = 100_000_000
"""Control steps above which a run is refused [-] (about 25 min at :data:`STEP_COST`)."""
STEP_COST = 15e-6
"""Rough cost of one closed-loop step on a 7-DOF arm [s] (``docs/performance.md``)."""
MEMORY_SHARE = 0.8
"""Share of the available memory a run's arrays may take [-]."""


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation, or ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as stream:
            for line in stream:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def run_bytes(steps: int, dof: int, scalars: int, runs: int = 1) -> int:
    """Bytes the arrays of ``runs`` runs take: 8 joint signals, the diagnostics, copies."""
    per_step = 8 * (11 * dof + 2 * scalars)  # q, v, q_ref, v_ref, u, u_applied, e, ...
    return steps * per_step * runs


def check_run_size(duration: float, rate: float, dof: int, scalars: int = 12,
                   runs: int = 1) -> None:
    """Raise :class:`~tsctl.exceptions.ConfigError` for a run too long or too large.

    ``runs``: how many such runs are kept in memory together (one per controller).
    """
    steps = duration * rate
    what = f"{duration:g} s at {rate:g} Hz is {steps:.3g} control steps"
    if steps > MAX_STEPS:
        hours = steps * STEP_COST * runs / 3600.0
        raise ConfigError(f"{what}: more than {MAX_STEPS:.0e}, about {hours:.2g} h of "
                          "computing; shorten --duration (run.duration) or lower --rate "
                          "(run.rate)")
    need, have = run_bytes(int(steps), dof, scalars, runs), available_memory()
    if have is not None and need > MEMORY_SHARE * have:
        raise ConfigError(f"{what} for {runs} controller(s): their arrays need about "
                          f"{need / 1e9:.3g} GB, more than the {have / 1e9:.3g} GB of memory "
                          "available; shorten --duration (run.duration), lower --rate "
                          "(run.rate) or run fewer controllers (--controller)")
