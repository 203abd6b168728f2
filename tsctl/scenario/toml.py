"""Reading and checking the values of a scenario file, and writing TOML back.

The checks here turn any bad scenario value into a :class:`~tsctl.exceptions.ConfigError`
whose one-line message names the key (``path.radius``) or, for a value given on the
command line, the option (``--radius``). :func:`dumps` writes a scenario back with
``tomli-w``, so that a written scenario reads back to the same values.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import tomli_w

from ..exceptions import ConfigError
from ..inputs import parse_toml

PerJoint = float | tuple[tuple[str, float], ...] | None
"""A value for every joint, one per named joint, or unset."""


def read_toml(path: Path, what: str = "scenario file") -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed file is a :class:`ConfigError`.

    (:class:`tsctl.inputs.InputFileUsageError`, naming the file and what is wrong.)
    """
    return parse_toml(path, what, usage=True)


def check_keys(table: Mapping[str, Any], valid: Iterable[str], section: str,
               note: str = "") -> None:
    """Raise if ``table`` has a key outside ``valid``; the message lists the valid ones.

    ``section`` is the table's name (``""`` for the top level), ``note`` qualifies it
    (``" for kind 'circle'"``).
    """
    valid = sorted(valid)
    for key in table:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            where = f" in [{section}]" if section else " at the top level"
            full = f"{section}.{key}" if section else key
            raise ConfigError(f"unknown key '{full}'{hint}; valid keys{where}{note}: "
                              f"{', '.join(valid)}")


def number(key: str, value: Any, *, minimum: float = 0.0, strict: bool = True,
           integer: bool = False) -> float:
    """Check a finite number above ``minimum`` (``>`` if ``strict``, else ``>=``)."""
    ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok_type:
        kind = "an integer" if integer else "a number"
        raise ConfigError(f"{key} must be {kind}, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{key} must be a finite number, got {value!r}")
    if (strict and value <= minimum) or (not strict and value < minimum):
        sign = ">" if strict else ">="
        raise ConfigError(f"{key} must be {sign} {minimum:g}, got {value!r}")
    return int(value) if integer else float(value)


def finite(key: str, value: Any) -> float:
    """Any finite number."""
    return number(key, value, minimum=-math.inf, strict=False)


def vector(key: str, value: Any, size: int | None = None) -> tuple[float, ...]:
    """Check a list of finite numbers (of length ``size`` if given)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{key} must be a list of numbers, got {value!r}")
    out = tuple(finite(f"{key}[{i}]", v) for i, v in enumerate(value))
    if size is not None and len(out) != size:
        raise ConfigError(f"{key} needs {size} numbers, got {len(out)}")
    if not out:
        raise ConfigError(f"{key} must not be empty")
    return out


def matrix(key: str, value: Any) -> tuple[tuple[float, ...], ...]:
    """Check a list of rows of finite numbers, all of one length."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not value:
        raise ConfigError(f"{key} must be a list of rows of numbers, got {value!r}")
    rows = tuple(vector(f"{key}[{i}]", row) for i, row in enumerate(value))
    if len({len(r) for r in rows}) != 1:
        raise ConfigError(f"{key}: every row needs the same number of values")
    return rows


def names(key: str, value: Any, size: int | None = None) -> tuple[str, ...]:
    """Check a list of distinct non-empty strings."""
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ConfigError(f"{key} must be a list of names, got {value!r}")
    out = tuple(value)
    if not all(isinstance(v, str) and v for v in out):
        raise ConfigError(f"{key} must be a list of names, got {value!r}")
    if len(set(out)) != len(out):
        raise ConfigError(f"{key} repeats a name: {list(out)}")
    if size is not None and len(out) != size:
        raise ConfigError(f"{key} needs {size} names, got {len(out)}")
    return out


def text(key: str, value: Any) -> str:
    """Check a non-empty string."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{key} must be a non-empty string, got {value!r}")
    return value


def choice(key: str, value: Any, valid: Sequence[str]) -> str:
    """One of ``valid``."""
    if value not in valid:
        close = difflib.get_close_matches(str(value), valid, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"{key} must be one of {', '.join(valid)}, got {value!r}{hint}")
    return str(value)


def per_joint(key: str, value: Any, strict: bool = True) -> PerJoint:
    """Check a value for all joints, or a table ``{joint = value}`` of them.

    Each value > 0 (``strict``), else >= 0.
    """
    if value is None:
        return None
    if isinstance(value, Mapping):
        if not value:
            raise ConfigError(f"{key} must not be an empty table")
        return tuple((text(f"{key} joint name", j), number(f"{key}.{j}", v, strict=strict))
                     for j, v in value.items())
    return number(key, value, strict=strict)


def name_map(key: str, value: Any) -> tuple[tuple[str, str], ...]:
    """Check a table ``{name = "other name"}`` of non-empty strings."""
    if not isinstance(value, Mapping) or not value:
        raise ConfigError(f"{key} must be a table {{JOINT = \"PLANT_JOINT\"}}, got {value!r}")
    return tuple((text(f"{key} joint name", j), text(f"{key}.{j}", v))
                 for j, v in value.items())


def per_joint_arg(value: PerJoint) -> float | dict[str, float] | None:
    """Convert to the form :func:`tsctl.load_robot` takes."""
    return dict(value) if isinstance(value, tuple) else value


def gain(key: str, value: Any) -> float | tuple[float, ...]:
    """Check a positive gain, or one positive value per joint."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        values = vector(key, value)
        for i, v in enumerate(values):
            number(f"{key}[{i}]", v)
        return values
    return number(key, value)


_NOT_IN_NAMES = re.compile(r"[/\\\x00-\x1f\x7f:*?\"<>|]")


def folder_name(key: str, value: str) -> str:
    """``value`` if it can name one folder inside ``runs/``, else a :class:`ConfigError`.

    A scenario name becomes ``runs/<name>-<date>-<time>``: a path separator or ``..``
    would put the folder elsewhere, a leading dot would hide it, control characters and
    ``:*?"<>|`` are not portable.
    """
    if not value or len(value) > 100 or value.startswith(".") or ".." in value \
            or _NOT_IN_NAMES.search(value):
        raise ConfigError(f"{key} {value!r} cannot name a results folder: no '/', '\\', "
                          "'..', leading '.', control characters or :*?\"<>|, at most 100 "
                          "characters; or choose the folder itself with --out")
    return value


def existing_file(key: str, value: Any, base: Path | None) -> str:
    """Return the absolute path of an existing file; relative paths start at ``base``."""
    path = Path(text(key, value)).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    if path.is_dir():
        raise ConfigError(f"{key}: {path} is a folder, not a file; give the file inside it")
    if not path.is_file():
        raise ConfigError(f"{key}: file {path} does not exist")
    return os.path.abspath(path)  # links kept: errors name the file as the user gave it


def dumps(data: Mapping[str, Any], header: Sequence[str] = ()) -> str:
    """TOML text of ``data`` (by ``tomli-w``), after ``header`` as comment lines.

    ``None`` values are left out (TOML has no null); tables follow the top-level values.
    """
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header)
    return comments + tomli_w.dumps(_without_none(data))


def _without_none(table: Mapping[str, Any]) -> dict[str, Any]:
    return {key: _without_none(value) if isinstance(value, Mapping) else value
            for key, value in table.items() if value is not None}
