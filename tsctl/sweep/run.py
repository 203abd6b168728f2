"""The one call behind ``tsctl sweep``: run a sweep, then write its views.

The output folder::

    OUT/tsctl-folder.json what the folder is: kind sweep, the sweep's identity (tsctl.sweep.folder)
    OUT/sweep.toml       the sweep file (when run from a file)
    OUT/runs.csv         one row per run (tsctl.sweep.table), appended as runs complete
    OUT/summary.json     what ran and how it went, per controller (tsctl.sweep.summary)
    OUT/figures/*.png    metrics against each axis, success map (tsctl.sweep.figures)
    OUT/runs/<id>.npz    every recorded signal of each run (and .metrics.json), save_runs
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

from ..exceptions import MissingExtra
from ..scenario.folder import folder_lock
from .execute import execute
from .expand import expand
from .figures import sweep_figures
from .parse import load_sweep
from .spec import Run, SweepSpec
from .summary import summarize, write_summary
from .table import TABLE_NAME


def run_sweep(sweep: SweepSpec | str | Path, out: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, save_runs: bool = False,
              progress: bool = False, figures: bool = True) -> dict[str, Any]:
    """Run ``sweep`` (a file or a checked spec) into ``out``; return its summary.

    Parameters
    ----------
    sweep:
        The sweep file (read by :func:`load_sweep`) or its checked spec.
    out:
        The sweep's folder (``~`` expanded): its table, summary and figures.
    scheduler, workers:
        Address of a running Dask scheduler (``tcp://host:8786``); default: a local
        cluster of ``workers`` processes (default one per core).
    resume:
        Complete the table in ``out``: skip the runs it holds.
    save_runs:
        Also write every run's ``.npz`` into ``out/runs/``.
    progress:
        Show a progress bar.
    figures:
        Write the PNG figures (needs the ``plots`` extra).
    """
    out = Path(out).expanduser()
    if figures and importlib.util.find_spec("matplotlib") is None:
        raise MissingExtra("matplotlib", "plots")
    spec = load_sweep(sweep) if isinstance(sweep, (str, Path)) else sweep
    source = Path(sweep).expanduser() if isinstance(sweep, (str, Path)) else None
    with folder_lock(out):  # no other tsctl process writes OUT meanwhile
        outcome = execute(spec, out, scheduler=scheduler, workers=workers, resume=resume,
                          save_runs=save_runs, progress=progress, source=source)
        paths = sweep_figures(spec, out / TABLE_NAME, out / "figures") if figures else []
        info = {"ran": outcome.ran, "skipped": outcome.skipped, "wall_s": outcome.wall_s,
                "runs_per_s": outcome.ran / outcome.wall_s if outcome.ran else None,
                "workers": outcome.workers, "scheduler": outcome.scheduler,
                "figures": [str(p.relative_to(out)) for p in paths]}
        summary = summarize(spec, out / TABLE_NAME, info)
        write_summary(summary, out)
    return summary


def plan(sweep: SweepSpec | str | Path) -> list[Run]:
    """The runs ``sweep`` would do, in table order (``tsctl sweep --dry-run``).

    Parameters
    ----------
    sweep:
        The sweep file or its checked spec, as for :func:`run_sweep`.
    """
    spec = load_sweep(sweep) if isinstance(sweep, (str, Path)) else sweep
    return expand(spec)


def format_plan(runs: list[Run]) -> str:
    """One line per run: index, run id, controller, axis values."""
    lines = [f"{len(runs)} runs"]
    for run in runs:
        values = ", ".join(f"{k}={_short(v)}" for k, v in run.values)
        lines.append(f"{run.index:5d}  {run.run_id}  {run.controller:14s} {values}")
    return "\n".join(lines)


def format_summary(summary: dict[str, Any]) -> str:
    """A few lines for the terminal: statuses, and per controller success and RMS error."""
    status = ", ".join(f"{n} {s}" for s, n in summary["status"].items())
    lines = [f"sweep '{summary['name']}': {summary['runs']} runs ({status}); ran "
             f"{summary['ran']} in {summary['wall_s']:.1f} s on {summary['workers']} "
             f"worker{'' if summary['workers'] == 1 else 's'} ({summary['scheduler']})"]
    for name, c in summary["controllers"].items():
        rms = c["rms_error"]
        spread = (f"RMS error median {rms['median']:.3g} rad [{rms['min']:.3g}, "
                  f"{rms['max']:.3g}]" if rms else "no finished run")
        lines.append(f"  {name:14s} success {c['success']}/{c['runs']}, {spread}")
    return "\n".join(lines)


def _short(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)
