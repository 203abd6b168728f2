"""The sweep folder: which sweep owns it, checked before anything is written into it.

A sweep folder's marker (:data:`tsctl.scenario.folder.MARKER`, kind ``sweep``) holds
the sweep's identity (:func:`identity`): its name, the digest of its expansion (every
run's index and id, in table order: the base scenario, ``[set]``, the axes, the samples
and the seeds), its axis keys and its ``[success]`` criterion, which decides the table's
``success`` column. :func:`claim` refuses a folder of another kind, a folder tsctl did
not write, and the folder of another sweep, or of this one with another ``[success]``
(``--resume`` would mix two tables, or two criteria, in one); then it writes the marker.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..scenario.folder import (
    KINDS,
    MARKER,
    check_not_nested,
    folder_kind,
    read_marker,
    write_marker,
)
from .parse import SWEEP_FILE
from .spec import Run, SweepSpec
from .table import TABLE_NAME, finished_ids


def identity(spec: SweepSpec, runs: Sequence[Run]) -> dict[str, Any]:
    """What makes a sweep's table mean what it means (the marker's fields, JSON-ready)."""
    expansion = hashlib.sha256("\n".join(f"{r.index} {r.run_id}" for r in runs).encode()
                               ).hexdigest()[:16]
    success = dataclasses.asdict(spec.success)  # every field of the criterion
    whole = json.dumps({"expansion": expansion, "success": success}, sort_keys=True)
    return {"name": spec.name, "identity": hashlib.sha256(whole.encode()).hexdigest()[:16],
            "runs": len(runs), "expansion": expansion, "axes": list(spec.axis_keys),
            "success": success}


def claim(out: Path, spec: SweepSpec, runs: Sequence[Run], source: Path | None = None
          ) -> None:
    """Check that ``out`` may hold this sweep; create it, write its marker and sweep file.

    ``source``: the sweep file, copied to ``OUT/sweep.toml`` if the folder has none.
    Raises :class:`~tsctl.exceptions.ConfigError` (see the module docstring).
    """
    own = identity(spec, runs)
    check_not_nested(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise ConfigError(f"--out {out} is {'a link' if out.is_symlink() else 'a file'}, not "
                          "a folder: choose a folder for the sweep")
    if out.is_dir() and any(out.iterdir()):
        kind = folder_kind(out)
        if kind == "run":
            raise ConfigError(f"--out {out} is {KINDS['run']}, not a sweep folder: choose "
                              "another --out")
        if kind != "sweep":
            raise ConfigError(f"--out {out} is not a sweep folder of tsctl (it holds files "
                              f"tsctl did not write, and no {MARKER} of a sweep): choose "
                              "another --out, or an empty folder")
        _same_sweep(out, own)
    out.mkdir(parents=True, exist_ok=True)
    marker = read_marker(out)
    if marker is None or marker.get("identity") != own["identity"]:
        write_marker(out, "sweep", **own)  # a resumed sweep keeps its marker
    if source is not None and not (out / SWEEP_FILE).exists():
        shutil.copyfile(source, out / SWEEP_FILE)


def _same_sweep(out: Path, own: dict[str, Any]) -> None:
    """Raise unless the sweep folder ``out`` holds this sweep, or no row yet."""
    if not finished_ids(out / TABLE_NAME):
        return  # nothing of another sweep is kept: the folder starts again
    marker = read_marker(out) or _earlier(out)
    name = marker.get("name", "?")
    if "expansion" in marker and marker["expansion"] != own["expansion"]:
        raise ConfigError(f"--out {out} holds another sweep ('{name}', {marker.get('runs')} "
                          "runs): this sweep file defines other runs (its scenario, [set], "
                          "axes, samples or seed differ); choose another --out")
    theirs = marker.get("success") or {}
    changed = [key for key in theirs if key in own["success"]
               and theirs[key] != own["success"][key]]
    if changed:
        there = ", ".join(f"{key} {theirs[key]}" for key in changed)
        here = ", ".join(f"{key} {own['success'][key]}" for key in changed)
        raise ConfigError(f"--out {out} was started with another [success] ({there}) than this "
                          f"sweep file's ({here}): its table would mix two criteria; restore "
                          "[success], or choose another --out")


def _earlier(out: Path) -> dict[str, Any]:
    """What a sweep folder of an earlier tsctl (no marker) says of its sweep: [success]."""
    try:
        data = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        criterion = data["success_criterion"]
        names = {"startup_s": "startup", "rms_rad": "rms", "velocity_ratio": "velocity_ratio",
                 "final_error_rad": "final_error"}
        return {"name": data.get("name", "?"), "success": {
            key: criterion[old] for old, key in names.items() if old in criterion}}
    except (OSError, ValueError, KeyError, TypeError):
        return {}
