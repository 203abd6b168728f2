"""Reading a URDF with Pinocchio: the model, its visual geometry, and one-line errors.

urdfdom prints its reasons on the C stderr and raises a generic error; :func:`build_urdf`
collects them (:func:`_c_stderr`) so that a bad file is one :class:`URDFError` naming
the reason, and a visual model that does not build is a reason kept beside the model.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pinocchio as pin

from ..exceptions import URDFError
from ..inputs import InputFileError, InputFileUsageError, URDFFileError, check_xml

log = logging.getLogger(__name__)


@contextlib.contextmanager
def _c_stderr() -> Iterator[list[str]]:
    """Collect what C++ code writes to file descriptor 2 (urdfdom's parse errors).

    The parser prints its reasons there and raises a generic error; the reasons become
    part of tsctl's one-line message instead of stray lines on the terminal.
    """
    sys.stderr.flush()
    saved = os.dup(2)
    lines: list[str] = []
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode(errors="replace").splitlines())
    for line in lines:
        log.debug("urdf parser: %s", line)


def _parser_reason(error: Exception, lines: list[str]) -> str:
    """The first reason the URDF parser gave, else the exception's first line."""
    for line in lines:
        if line.strip().startswith("Error:"):
            return line.strip().removeprefix("Error:").strip()
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def build_urdf(path: Path) -> tuple[pin.Model, pin.GeometryModel | None, str | None,
                                    tuple[str, ...]]:
    """The model, the visual model (or ``None`` and why) and the mesh folders of a URDF.

    Raises
    ------
    URDFError
        A file that is not a readable URDF, with the parser's reason in one line.
    """
    try:  # missing, a folder (usage errors), unreadable, binary, truncated, corrupt
        check_xml(path, "URDF file")
    except InputFileError as error:
        if isinstance(error, InputFileUsageError):
            raise
        raise URDFFileError(error.path, error.kind, str(error)) from None
    with _c_stderr() as lines:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as error:
            failure: Exception | None = error
        else:
            failure = None
    if failure is not None:
        raise URDFError(f"cannot read URDF {path}: {_parser_reason(failure, lines)}; "
                        "fix the file") from failure
    dirs = package_dirs(path)
    with _c_stderr() as lines:
        try:
            visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL,
                                           package_dirs=dirs)
            error_text = None
        except (RuntimeError, ValueError) as error:
            visual, error_text = None, _parser_reason(error, lines)
    return model, visual, error_text, tuple(dirs)


def package_dirs(urdf: Path) -> list[str]:
    """Folders searched for ``package://PKG/...`` meshes of ``urdf``, in this order.

    Every folder above the URDF, nearest first (``PKG`` is often the URDF's package,
    several levels up), then each entry of ``ROS_PACKAGE_PATH``.
    """
    dirs = [str(p) for p in urdf.resolve().parents]
    return dirs + [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
