"""``summary.json`` of a sweep: what ran, how it went, per controller, read from the table."""

from __future__ import annotations

import json
import math
import os
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from .spec import SweepSpec
from .table import read_rows

SUMMARY_NAME = "summary.json"
METRICS = ("rms_error", "max_error", "saturated_steps", "c_final")
"""The metrics summarised per controller (median, min, max over the finished runs)."""


def number(text: str) -> float:
    """A table cell as a float (``nan`` for an empty or non-numeric cell)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def summarize(spec: SweepSpec, table: Path, info: dict[str, Any]) -> dict[str, Any]:
    """The summary of the table at ``table``; ``info`` adds execution facts (wall time)."""
    rows = read_rows(table)
    controllers = list(dict.fromkeys(row["controller"] for row in rows))
    return {
        "tsctl": __version__,
        "name": spec.name,
        "scenario": str(spec.scenario) if spec.scenario else "paper",
        "seed": spec.seed,
        "axes": {key: list(values) for key, values in spec.axes},
        "zip": {key: list(values) for key, values in spec.zipped},
        "random": {"n": spec.samples,
                   **{d.key: {d.kind: [d.a, d.b]} for d in spec.random}},
        "fixed": dict(spec.fixed),
        "success_criterion": {"startup_s": spec.success.startup, "rms_rad": spec.success.rms,
                              "velocity_ratio": spec.success.velocity_ratio,
                              "final_error_rad": spec.success.final_error,
                              "text": "status ok, no saturated step after the start-up, "
                                      "RMS error below rms" + (
                                          "" if spec.success.velocity_ratio is None else
                                          " and joint speeds within velocity_ratio of "
                                          "their limits") + (
                                          "" if spec.success.final_error is None else
                                          ", the final error within final_error")},
        "runs": len(rows),
        "status": _counts(row["status"] for row in rows),
        "controllers": {name: _controller([r for r in rows if r["controller"] == name])
                        for name in controllers},
        "table": table.name,
        **info,
    }


def write_summary(summary: dict[str, Any], out: Path) -> Path:
    """Write ``summary.json`` in ``out`` (atomically); return its path."""
    path = out / SUMMARY_NAME
    temporary = out / f".{SUMMARY_NAME}.writing"
    temporary.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(temporary, path)
    return path


def _controller(rows: Sequence[dict[str, str]]) -> dict[str, Any]:
    ok = [row for row in rows if row["status"] == "ok"]
    success = sum(row["success"] == "true" for row in rows)
    out: dict[str, Any] = {"runs": len(rows), "ok": len(ok), "success": success,
                           "success_fraction": success / len(rows) if rows else None}
    for name in METRICS:
        values = [x for x in (number(row.get(name, "")) for row in ok) if math.isfinite(x)]
        out[name] = ({"median": statistics.median(values), "min": min(values),
                      "max": max(values)} if values else None)
    return out


def _counts(statuses: Any) -> dict[str, int]:
    counts: dict[str, int] = {}
    for status in statuses:
        counts[status] = counts.get(status, 0) + 1
    return dict(sorted(counts.items()))
