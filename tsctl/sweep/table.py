"""The results table of a sweep: one CSV row per run, appended as runs complete.

CSV, not Parquet: a row is appended with one ``write`` of one line to a file opened
for appending, so a sweep stopped at any moment (Ctrl-C, SIGTERM, SIGKILL, a lost
machine) leaves every finished row on disk, readable by any tool. A Parquet file
cannot be appended to: its footer is written on close, so a killed writer leaves an
unreadable file, and a part file per row would make thousands of files. The table is
rewritten once at the end, sorted by run index (atomically, by rename); ``pandas``
users read it with ``pd.read_csv`` and may save it as Parquet themselves.

Cells: floats as ``repr`` (exact round trip), booleans as ``true``/``false``, ``None``
as an empty cell, lists (per-joint metrics, vector values) as JSON.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError

TABLE_NAME = "runs.csv"
HEAD = ("run", "run_id", "point", "sample", "controller")
"""The columns before the axis values."""
TAIL = ("seed", "status", "reason", "success", "saturated_steps", "wall_s")
"""The columns after the axis values, before the metrics."""


def columns(axis_keys: Sequence[str], metric_names: Sequence[str]) -> tuple[str, ...]:
    """The table's columns: run identity, axis values, outcome, every metric, ``npz``."""
    return HEAD + tuple(axis_keys) + TAIL + tuple(metric_names) + ("npz",)


def cell(value: Any) -> str:
    """One value as CSV text (see the module docstring); numpy scalars as Python ones."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(float(value)) if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return str(value)


class Table:
    """Append-only CSV table at ``path`` with the given columns.

    A new table gets its header; an existing one (``--resume``) must have the same
    columns. A partial last line (a writer killed mid-write) is removed on opening.
    """

    def __init__(self, path: Path, names: Sequence[str]) -> None:
        self.path, self.columns = Path(path), tuple(names)
        if self.path.exists():
            header = _own_header(self.path)
            _drop_partial_line(self.path)
            if header != self.columns and not read_rows(self.path):  # no run yet: renew
                self._write(self.columns, mode="w")
            elif header != self.columns:
                raise ConfigError(f"{self.path} has other columns than this sweep (another "
                                  "sweep file, or a sweep from another tsctl version); "
                                  "choose another --out")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._write(self.columns, mode="w")

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row (missing columns empty) with a single ``write`` call."""
        self._write([cell(row.get(name)) for name in self.columns], mode="a")

    def _write(self, cells: Iterable[str], mode: str) -> None:
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(list(cells))
        flags = os.O_WRONLY | os.O_CREAT | (os.O_APPEND if mode == "a" else os.O_TRUNC)
        fd = os.open(self.path, flags, 0o644)
        try:
            os.write(fd, buffer.getvalue().encode("utf-8"))
        finally:
            os.close(fd)

    def sort(self) -> None:
        """Rewrite the table sorted by run index, atomically (temporary file, rename)."""
        rows = read_rows(self.path)
        rows.sort(key=lambda r: int(r["run"]))
        temporary = self.path.with_name(f".{self.path.name}.sorting")
        with open(temporary, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream, lineterminator="\n")
            writer.writerow(self.columns)
            writer.writerows([row[name] for name in self.columns] for row in rows)
        os.replace(temporary, self.path)


def read_header(path: Path) -> tuple[str, ...]:
    """The column names of the table at ``path`` (``()`` for an empty file)."""
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            return tuple(next(csv.reader(stream), []))
    except (UnicodeDecodeError, csv.Error) as error:
        raise _foreign(path, f"it is not UTF-8 CSV text ({error})") from None


def read_rows(path: Path) -> list[dict[str, str]]:
    """Every complete row of the table at ``path``, as text cells.

    Raises :class:`~tsctl.exceptions.ConfigError` for a file that is not a sweep table
    of tsctl: other first columns than :data:`HEAD`, or a row whose ``run`` is no index.
    """
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            reader = csv.DictReader(stream)
            header = tuple(reader.fieldnames or ())
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as error:
        raise _foreign(path, f"it is not UTF-8 CSV text ({error})") from None
    if not header:
        return []
    _check_head(path, header)
    for line, row in enumerate(rows, start=2):
        if not (row.get("run") or "").isdigit() or not row.get("run_id"):
            raise _foreign(path, f"line {line} has no run index and run id")
    return rows


def _foreign(path: Path, why: str) -> ConfigError:
    return ConfigError(f"{path} is not a sweep table of tsctl: {why}; choose another --out")


def finished_ids(path: Path) -> dict[str, int]:
    """Run id to run index of the rows already in the table (for ``--resume``)."""
    if not path.exists():
        return {}
    _own_header(path)  # a file of another program is left as it is
    _drop_partial_line(path)
    return {row["run_id"]: int(row["run"]) for row in read_rows(path)}


def _own_header(path: Path) -> tuple[str, ...]:
    """The header of the table at ``path``; ConfigError unless it is a sweep table's."""
    header = read_header(path)
    if header:
        _check_head(path, header)
    return header


def _check_head(path: Path, header: tuple[str, ...]) -> None:
    if header[:len(HEAD)] != HEAD:
        raise _foreign(path, f"its first columns are {', '.join(header[:len(HEAD)])}, not "
                       f"{', '.join(HEAD)}")


def _drop_partial_line(path: Path) -> None:
    """Cut a last line without its newline (the row of a writer killed mid-write)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as stream:
            stream.truncate(data.rfind(b"\n") + 1)
