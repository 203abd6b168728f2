"""Reading a URDF with Pinocchio: the model, its visual geometry, and one-line errors.

urdfdom prints its reasons on the C stderr and raises a generic error; :func:`build_urdf`
collects them (:func:`_c_stderr`) so that a bad file is one :class:`URDFError` naming
the reason, and a visual model that does not build is a reason kept beside the model.

Some faults urdfdom only reports and skips: an ``<inertial>`` whose mass or inertia is
``nan`` or ``inf`` is dropped, and the link loads massless. :func:`check_values` reads
the numbers of every link's ``<inertial>`` and every joint's ``<origin>``, ``<axis>``,
``<limit>`` and ``<dynamics>`` first, and refuses a non-finite one, a negative mass,
limit or friction, and a ``<limit>`` whose lower bound is above its upper one, naming
the link or joint and the file; any other element the parser reports and skips is
refused the same way.
"""

from __future__ import annotations

import contextlib
import logging
import math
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
    check_values(path)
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
    skipped = [line.strip().removeprefix("Error:").strip() for line in lines
               if line.strip().startswith("Error:")]
    if skipped:  # reported, then left out of the model: never a silently different arm
        raise URDFError(f"cannot read URDF {path}: {'; '.join(skipped)} (the parser left it "
                        "out of the model); fix the file")
    dirs = package_dirs(path)
    with _c_stderr() as lines:
        try:
            visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL,
                                           package_dirs=dirs)
            error_text = None
        except (RuntimeError, ValueError) as error:
            visual, error_text = None, _parser_reason(error, lines)
    return model, visual, error_text, tuple(dirs)


NUMBERS: dict[str, dict[str, tuple[str, ...]]] = {
    "inertial": {"origin": ("xyz", "rpy"), "mass": ("value",),
                 "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "joint": {"origin": ("xyz", "rpy"), "axis": ("xyz",),
              "limit": ("lower", "upper", "effort", "velocity"),
              "dynamics": ("damping", "friction")},
}
"""The numeric attributes :func:`check_values` reads, by element of a link's
``<inertial>`` and of a joint."""
NON_NEGATIVE = frozenset({"mass.value", "limit.effort", "limit.velocity", "dynamics.damping",
                          "dynamics.friction"})
"""Those of them that are never negative (a mass, a bound's size, a friction)."""


def check_values(path: Path) -> None:
    """Raise :class:`URDFError` for a number of ``path`` that no arm can have.

    A non-finite value in a link's ``<inertial>`` or a joint's ``<origin>``, ``<axis>``,
    ``<limit>`` or ``<dynamics>``, a negative one of :data:`NON_NEGATIVE`, or (revolute
    and prismatic joints) a
    ``<limit>`` with lower above upper; the message names the link or joint, the value
    and the file. Text that is not a number is left to the parser's own message.
    """
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    for tag, owner in (("link", "inertial"), ("joint", "joint")):
        for element in root.findall(tag):
            what = f"URDF {path}: {tag} '{element.get('name', '?')}'"
            body = element.find("inertial") if owner == "inertial" else element
            if body is None:
                continue
            values = {f"{child}.{key}": _numbers(body.find(child), key)
                      for child, keys in NUMBERS[owner].items() for key in keys}
            for name, numbers in values.items():
                if any(not math.isfinite(x) for x in numbers):
                    shown = " ".join(f"{x:g}" for x in numbers)
                    raise URDFError(f"{what} has {name.replace('.', ' ')} {shown}: not a "
                                    "finite number; fix the file")
            for name in NON_NEGATIVE.intersection(values):
                if any(x < 0 for x in values[name]):
                    raise URDFError(f"{what} has {name.replace('.', ' ')} "
                                    f"{values[name][0]:g}: it must be >= 0; fix the file")
            lower, upper = values.get("limit.lower"), values.get("limit.upper")
            if element.get("type") in ("revolute", "prismatic") and lower and upper \
                    and lower[0] > upper[0]:
                raise URDFError(f"{what} has limit lower {lower[0]:g} above upper "
                                f"{upper[0]:g}; swap them, or fix the file")


def _numbers(element: object, key: str) -> tuple[float, ...]:
    """The numbers of attribute ``key`` of ``element`` (``()``: absent or not numbers)."""
    text = getattr(element, "get", lambda _: None)(key)
    if text is None:
        return ()
    try:
        return tuple(float(x) for x in text.split())
    except ValueError:
        return ()


def package_dirs(urdf: Path) -> list[str]:
    """Folders searched for ``package://PKG/...`` meshes of ``urdf``, in this order.

    Every folder above the URDF, nearest first (``PKG`` is often the URDF's package,
    several levels up), then each entry of ``ROS_PACKAGE_PATH``.
    """
    dirs = [str(p) for p in urdf.resolve().parents]
    return dirs + [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
