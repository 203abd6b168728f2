"""Figures of a sweep, read from its table (matplotlib, the ``plots`` extra).

- ``<metric>_vs_<axis>.png`` for each numeric grid or zipped axis: the RMS error, the
  saturated steps after the start-up and the success fraction against the axis, one
  line per controller (the median over every other axis and random sample), with the
  band from the minimum to the maximum over them: the spread of the random axes.
- ``random_<axis>.png`` for each random axis: the RMS error of every finished run
  against the sampled value, one colour per controller.
- ``success_map.png``: success over two axes, one panel per controller: the fraction of
  successful runs per grid cell, or one dot per run (green success, red failure) when an
  axis is random. With one numeric axis only, the second axis is the controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import MissingExtra
from .spec import CONTROLLER_KEY, SweepSpec
from .summary import number
from .table import read_rows

PANELS = (("rms_error", "RMS error [rad]"), ("saturated_steps", "saturated steps after start-up"),
          ("success", "success fraction"))


def sweep_figures(spec: SweepSpec, table: Path, folder: Path) -> list[Path]:
    """Write the figures of the table at ``table`` into ``folder``; their paths."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingExtra("matplotlib", "plots") from None
    rows = read_rows(table)
    folder.mkdir(parents=True, exist_ok=True)
    grid = [k for k, values in (*spec.axes, *spec.zipped)
            if k != CONTROLLER_KEY and all(_numeric(v) for v in values)]
    randoms = [d.key for d in spec.random]
    paths = [_axis_figure(plt, rows, key, folder) for key in grid]
    paths += [_random_figure(plt, rows, key, folder) for key in randoms]
    numeric = grid + randoms
    if numeric:
        paths.append(_success_map(plt, rows, numeric[:2], set(randoms), folder))
    return paths


def _axis_figure(plt: Any, rows: Sequence[dict[str, str]], key: str, folder: Path) -> Path:
    """Each metric of :data:`PANELS` against ``key``: median line and min-max band."""
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.4))
    for name in _controllers(rows):
        mine = [r for r in rows if r["controller"] == name]
        xs = sorted({number(r[key]) for r in mine})
        for ax, (metric, _) in zip(axes, PANELS, strict=True):
            stats = [_spread([_metric(r, metric) for r in mine if number(r[key]) == x])
                     for x in xs]
            median, low, high = (np.array(s) for s in zip(*stats, strict=True))
            (line,) = ax.plot(xs, median, marker="o", ms=3, label=name)
            ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.2, lw=0)
    for ax, (_, label) in zip(axes, PANELS, strict=True):
        ax.set_xlabel(key)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"against {key}: median, band min-max over the other axes and samples",
                 fontsize=9)
    return _save(plt, fig, folder / f"metrics_vs_{_slug(key)}.png")


def _random_figure(plt: Any, rows: Sequence[dict[str, str]], key: str, folder: Path) -> Path:
    fig, ax = plt.subplots(figsize=(5.0, 3.6))
    for name in _controllers(rows):
        mine = [r for r in rows if r["controller"] == name and r["status"] == "ok"]
        ax.plot([number(r[key]) for r in mine], [number(r["rms_error"]) for r in mine],
                ".", label=name, alpha=0.7)
    ax.set_xlabel(f"{key} (random)")
    ax.set_ylabel("RMS error [rad]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, folder / f"random_{_slug(key)}.png")


def _success_map(plt: Any, rows: Sequence[dict[str, str]], keys: Sequence[str],
                 randoms: set[str], folder: Path) -> Path:
    """Success over ``keys`` (or over one key and the controller), one panel per controller."""
    names = _controllers(rows)
    if len(keys) == 1:
        fig, ax = plt.subplots(figsize=(6.0, 1.0 + 0.5 * len(names)))
        xs = sorted({number(r[keys[0]]) for r in rows})
        image = [[_fraction(rows, {keys[0]: x, CONTROLLER_KEY: n}) for x in xs] for n in names]
        _cells(ax, xs, list(range(len(names))), image)
        ax.set_yticks(range(len(names)), names)
        ax.set_xlabel(keys[0])
        return _save(plt, fig, folder / "success_map.png")
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        mine = [r for r in rows if r["controller"] == name]
        if randoms & set(keys):
            good = [r["success"] == "true" for r in mine]
            ax.scatter([number(r[keys[0]]) for r in mine], [number(r[keys[1]]) for r in mine],
                       c=["tab:green" if g else "tab:red" for g in good], s=12)
        else:
            xs = sorted({number(r[keys[0]]) for r in mine})
            ys = sorted({number(r[keys[1]]) for r in mine})
            _cells(ax, xs, ys, [[_fraction(mine, {keys[0]: x, keys[1]: y}) for x in xs]
                                for y in ys])
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(keys[0])
        ax.set_ylabel(keys[1])
    fig.suptitle("success: status ok, no saturation after start-up, RMS below the threshold",
                 fontsize=9)
    return _save(plt, fig, folder / "success_map.png")


def _cells(ax: Any, xs: Sequence[float], ys: Sequence[float], image: Any) -> None:
    """Success fractions as coloured cells, each labelled with its value."""
    data = np.array(image, dtype=float)
    ax.imshow(data, origin="lower", aspect="auto", cmap="RdYlGn", vmin=0.0, vmax=1.0,
              extent=(-0.5, len(xs) - 0.5, -0.5, len(ys) - 0.5))
    for (i, j), value in np.ndenumerate(data):
        if math.isfinite(value):
            ax.text(j, i, f"{value:.2g}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs], fontsize=7)
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys], fontsize=7)


def _fraction(rows: Sequence[dict[str, str]], where: dict[str, Any]) -> float:
    cell = [r for r in rows if all(
        (r[k] == v) if k == CONTROLLER_KEY else number(r[k]) == v for k, v in where.items())]
    return sum(r["success"] == "true" for r in cell) / len(cell) if cell else math.nan


def _metric(row: dict[str, str], metric: str) -> float:
    if metric == "success":
        return 1.0 if row["success"] == "true" else 0.0
    return number(row.get(metric, "")) if row["status"] == "ok" else math.nan


def _spread(values: Sequence[float]) -> tuple[float, float, float]:
    """Median, minimum and maximum of the finite values (``nan`` if none)."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return math.nan, math.nan, math.nan
    return float(np.median(finite)), min(finite), max(finite)


def _controllers(rows: Sequence[dict[str, str]]) -> list[str]:
    return list(dict.fromkeys(r["controller"] for r in rows))


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _slug(key: str) -> str:
    return key.replace(".", "_")


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
