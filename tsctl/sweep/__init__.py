"""Sweeps: thousands of closed-loop runs over scenario keys, on Dask.

The modules import downwards only:

- :mod:`~tsctl.sweep.spec`: the records (:class:`SweepSpec`, :class:`Run`);
- :mod:`~tsctl.sweep.parse`: :func:`load_sweep`, :func:`parse_sweep`, every key checked;
- :mod:`~tsctl.sweep.expand`: :func:`expand`, the runs of a sweep (grid, zip, random);
- :mod:`~tsctl.sweep.table`: the CSV table, appended row by row;
- :mod:`~tsctl.sweep.task`: :func:`run_one`, one run as a worker performs it;
- :mod:`~tsctl.sweep.execute`: :func:`execute`, the runs on a Dask cluster;
- :mod:`~tsctl.sweep.summary`, :mod:`~tsctl.sweep.figures`: the views;
- :mod:`~tsctl.sweep.run`: :func:`run_sweep`, the one call behind ``tsctl sweep``.

Dask is imported only when runs execute (extra ``tsctl[sweep]``). This package only
re-exports them.
"""

from .execute import Outcome, check_workers, default_workers, execute, probe_scheduler
from .expand import expand
from .parse import load_sweep, parse_sweep
from .run import format_plan, format_summary, plan, run_sweep
from .spec import Distribution, Run, Success, SweepSpec
from .table import TABLE_NAME, read_rows
from .task import run_one

__all__ = [
    "Distribution",
    "Outcome",
    "Run",
    "Success",
    "SweepSpec",
    "TABLE_NAME",
    "check_workers",
    "default_workers",
    "execute",
    "expand",
    "format_plan",
    "format_summary",
    "load_sweep",
    "parse_sweep",
    "plan",
    "probe_scheduler",
    "read_rows",
    "run_one",
    "run_sweep",
]
