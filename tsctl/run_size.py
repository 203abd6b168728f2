"""Sizes too large for memory or too long to wait for are refused before any work.

Every size a user can type is checked where it is read, against what the run can hold:

- a run records every control step: ``steps = rate × duration`` rows of the joint
  signals and the diagnostics. :func:`check_run_size` refuses a run of more than
  :data:`MAX_STEPS` control steps, or of more than :data:`MAX_STEPS` model steps (each
  control step costs its plant substeps and, behind a state observer, one prediction
  per period of the observer's delay), a measurement or observer delay that is not
  shorter than the run, and a run whose arrays would not fit in the memory available;
- :func:`check_count` refuses a count above its limit (viable-set grid points,
  :data:`MAX_POINTS`; a sweep's runs, :data:`MAX_RUNS`; a delay, :data:`MAX_STEPS`);
- :func:`check_memory` refuses an allocation above :data:`MEMORY_SHARE` of the memory
  available (``MemAvailable`` of ``/proc/meminfo``, else the physical memory).

Each error names the figures and the options to change.
"""

from __future__ import annotations

import os

from .exceptions import ConfigError

MAX_STEPS = 100_000_000
"""Control (or model) steps above which a run is refused [-] (about 25 min at
:data:`STEP_COST`)."""
STEP_COST = 15e-6
"""Rough cost of one closed-loop step on a 7-DOF arm [s] (``docs/performance.md``)."""
MEMORY_SHARE = 0.8
"""Share of the available memory a run's arrays may take [-]."""
MAX_POINTS = 100_000
"""Grid points of a viable set above which it is refused [-]: 250 times the default 400;
its build costs three regressors per point (seconds at this size on a 7-DOF arm), its
memory 3 n × 10 bodies numbers per point (1.2 GB on Panda)."""
MAX_RUNS = 100_000
"""Runs of one sweep above which it is refused [-]: about 85 µs and 3 kB each to expand,
and at the measured 47 s per 1,000 runs on 2 workers a day and a half of computing."""
RUN_BYTES = 4096
"""Memory of one expanded run of a sweep (its scenario) [bytes], measured about 2.2 kB."""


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


def check_memory(what: str, need: float, fix: str) -> None:
    """Raise :class:`~tsctl.exceptions.ConfigError` if ``need`` bytes would not fit.

    ``what`` says what needs them ("a viable set of 1e+07 grid points"), ``fix`` which
    option to change.
    """
    have = available_memory()
    if have is not None and need > MEMORY_SHARE * have:
        raise ConfigError(f"{what}: about {need / 1e9:.3g} GB, more than the "
                          f"{have / 1e9:.3g} GB of memory available; {fix}")


def check_count(what: str, count: float, limit: float, fix: str) -> None:
    """Raise :class:`~tsctl.exceptions.ConfigError` if ``count`` exceeds ``limit``."""
    if not count <= limit:  # NaN too
        raise ConfigError(f"{what} is {count:.3g}, more than {limit:.0e}; {fix}")


def run_bytes(steps: int, dof: int, scalars: int, runs: int = 1) -> int:
    """Bytes the arrays of ``runs`` runs take: 8 joint signals, the diagnostics, copies."""
    per_step = 8 * (11 * dof + 2 * scalars)  # q, v, q_ref, v_ref, u, u_applied, e, ...
    return steps * per_step * runs


def check_run_size(duration: float, rate: float, dof: int | None = None, scalars: int = 12,
                   runs: int = 1, *, substeps: int = 1, delay: float = 0,
                   observer_delay: float = 0) -> None:
    """Raise :class:`~tsctl.exceptions.ConfigError` for a run too long or too large.

    ``runs``: how many such runs are kept in memory together (one per controller);
    ``substeps``: plant steps per control period; ``delay``, ``observer_delay``: the
    measurement chain's and the state observer's delays [periods]. Without ``dof``
    the memory is not checked (the robot is not loaded yet).
    """
    steps = duration * rate
    what = f"{duration:g} s at {rate:g} Hz is {steps:.3g} control steps"
    if steps > MAX_STEPS:
        hours = steps * STEP_COST * runs / 3600.0
        raise ConfigError(f"{what}: more than {MAX_STEPS:.0e}, about {hours:.2g} h of "
                          "computing; shorten --duration (run.duration) or lower --rate "
                          "(run.rate)")
    for value, name in ((delay, "a measurement delay --delay (sensing.delay)"),
                        (observer_delay, "the observer's delay --observer-delay "
                                         "(run.observer_delay)")):
        if value and value >= steps:
            raise ConfigError(f"{name} of {value:.3g} periods is not shorter than the run "
                              f"({what}): the controller would see nothing of the motion; "
                              "lower it, or lengthen --duration (run.duration)")
    if not all(isinstance(x, (int, float)) for x in (substeps, delay, observer_delay)):
        return  # not numbers: the simulator's own checks name them
    work = steps * (substeps + observer_delay)
    if work > MAX_STEPS:
        causes = " and ".join(option for option, value in (
            ("--substeps (run.substeps)", substeps), ("--observer-delay (run.observer_delay)",
                                                      observer_delay)) if value > 1)
        raise ConfigError(f"{what} of {substeps} plant substeps and {observer_delay} "
                          f"observer predictions each: {work:.3g} model steps, more than "
                          f"{MAX_STEPS:.0e}; lower {causes or '--substeps'}, or shorten "
                          "--duration (run.duration)")
    if dof is None:
        return
    need = run_bytes(int(steps), dof, scalars, runs) + 8 * dof * (
        steps + delay + observer_delay)  # position noise, the delay lines
    check_memory(f"{what} for {runs} controller(s): their arrays", need,
                 "shorten --duration (run.duration), lower --rate (run.rate) or run fewer "
                 "controllers (--controller)")
