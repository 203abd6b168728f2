"""Reading the files tsctl is given, with one-line errors that say what is wrong.

Every file tsctl reads (scenario and sidecar TOML, waypoint CSV and JSON, URDF, the
``.npz`` and JSON of a results folder) goes through :func:`read_bytes` and, for text,
:func:`read_text`, :func:`parse_toml`, :func:`parse_json` or :func:`check_xml`. A
problem is an :class:`InputFileError` naming the file and the kind of problem:

``missing``     the path does not exist
``folder``      the path is a folder
``unreadable``  the file exists but cannot be read (permissions)
``binary``      a text format was expected (a NUL byte, or not UTF-8)
``truncated``   the content ends in the middle (a parse error at its end)
``corrupt``     the content is not of its format (a parse error before the end)

``missing`` and ``folder`` are usage errors (:class:`InputFileUsageError`, a
:class:`~tsctl.exceptions.ConfigError`: exit code 2); the others are usage errors too
for files the user writes by hand (``usage=True``: scenario, sidecar, waypoints) and
runtime errors for the others (URDF, results: exit code 1).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from ._tomllib import tomllib
from .exceptions import ConfigError, TsctlError, URDFError

KINDS = ("missing", "folder", "unreadable", "binary", "truncated", "corrupt")


class InputFileError(TsctlError):
    """A file tsctl was given cannot be used; ``kind`` is one of :data:`KINDS`.

    Attributes
    ----------
    path:
        The file.
    kind:
        What is wrong with it.
    """

    def __init__(self, path: Path, kind: str, message: str) -> None:
        self.path, self.kind = Path(path), kind
        super().__init__(message)


class InputFileUsageError(InputFileError, ConfigError):
    """An :class:`InputFileError` that is a usage error (exit code 2)."""


class URDFFileError(InputFileError, URDFError):
    """A URDF file that exists but cannot be used (a :class:`~tsctl.exceptions.URDFError`)."""


def _error(path: Path, what: str, kind: str, detail: str, usage: bool) -> InputFileError:
    text = {"missing": "does not exist", "folder": "is a folder, not a file",
            "unreadable": "is not readable", "binary": "is a binary file, not text",
            "truncated": "is truncated", "corrupt": "is corrupt"}[kind]
    message = f"{what} {path} {text}" + (f": {detail}" if detail else "")
    cls = InputFileUsageError if usage or kind in ("missing", "folder") else InputFileError
    return cls(path, kind, message)


def _syntax_error(path: str | os.PathLike[str], what: str, usage: bool, language: str,
                  ended: bool, line: int, column: int, reason: str) -> InputFileError:
    """A parse failure of a text file: ``truncated`` if it ``ended`` early, else ``corrupt``."""
    if ended:
        return _error(Path(path), what, "truncated", f"its {language} ends early ({reason})",
                      usage)
    return _error(Path(path), what, "corrupt", f"not valid {language} at line {line}, "
                  f"column {column} ({reason})", usage)


def read_bytes(path: str | os.PathLike[str], what: str, usage: bool = False) -> bytes:
    """The content of ``path``; ``what`` names the file in errors (``"URDF file"``)."""
    path = Path(path)
    if path.is_dir():
        raise _error(path, what, "folder", "give the file inside it", usage)
    if not path.exists():
        raise _error(path, what, "missing", "", usage)
    try:
        return path.read_bytes()
    except PermissionError as error:
        raise _error(path, what, "unreadable", "permission denied", usage) from error
    except OSError as error:
        raise _error(path, what, "unreadable", error.strerror or type(error).__name__,
                     usage) from error


def read_text(path: str | os.PathLike[str], what: str, usage: bool = False) -> str:
    """The UTF-8 text of ``path``; a NUL byte or invalid UTF-8 is ``binary``."""
    data = read_bytes(path, what, usage)
    if b"\x00" in data:
        raise _error(Path(path), what, "binary", "", usage)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise _error(Path(path), what, "binary", "not UTF-8", usage) from error


def _at_end(text: str, line: int, column: int = 0) -> bool:
    """Whether (line, column) is at or past the last non-blank character of ``text``."""
    rest = text.rstrip()
    lines = rest.splitlines() or [""]
    return line > len(lines) or (line == len(lines) and column >= len(lines[-1]))


_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")


def parse_toml(path: str | os.PathLike[str], what: str, usage: bool = True) -> dict[str, Any]:
    """The TOML document of ``path``; a parse error is ``truncated`` or ``corrupt``."""
    text = read_text(path, what, usage)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        where = _TOML_AT.search(message)
        reason = _TOML_AT.sub("", message).replace("(at end of document)", "").strip()
        reason = reason[:1].lower() + reason[1:]
        ended = where is None or _at_end(text, int(where[1]), int(where[2]) - 1)
        line, column = (0, 0) if where is None else (int(where[1]), int(where[2]))
        raise _syntax_error(path, what, usage, "TOML", ended, line, column, reason) from None


def parse_json(path: str | os.PathLike[str], what: str, usage: bool = False) -> Any:
    """The JSON value of ``path``; a parse error is ``truncated`` or ``corrupt``."""
    text = read_text(path, what, usage)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        reason = error.msg[:1].lower() + error.msg[1:]
        opened = sum(text.count(c) for c in "[{") - sum(text.count(c) for c in "]}")
        ended = error.pos >= len(text.rstrip()) or (opened > 0 and not set("]}") & set(
            text[error.pos:]))  # cut off: brackets left open, none closed after
        raise _syntax_error(path, what, usage, "JSON", ended, error.lineno, error.colno,
                            reason) from None


def check_xml(path: str | os.PathLike[str], what: str, usage: bool = False) -> None:
    """Raise unless ``path`` is well-formed XML (``truncated`` or ``corrupt`` otherwise)."""
    import xml.etree.ElementTree as ET

    text = read_text(path, what, usage)
    start = text.lstrip("\ufeff \t\r\n")[:1]
    if start and start != "<":  # not a cut-off document: no XML at all
        raise _error(Path(path), what, "corrupt", f"it is not XML (it starts with {start!r}, "
                     "not '<')", usage)
    try:
        ET.fromstring(text)
    except ET.ParseError as error:
        line, column = error.position
        reason = str(error).split(":")[0]
        closed = re.search(r"(</\s*[\w:.-]+\s*>|/>)\s*$", text)  # ends with an end tag
        ended = _at_end(text, line, column) or not closed
        raise _syntax_error(path, what, usage, "XML", ended, line, column + 1,
                            reason) from None
