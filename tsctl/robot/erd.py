"""example-robot-data models by name, checked against the name that was asked for.

example-robot-data's table ``ROBOTS`` maps names to loader classes, and a loader may
load other files than its name says: ``ROBOTS["ur3"]`` is the UR5 loader
(``ur5_robot.urdf``). :func:`loader_class` detects a name whose loader is registered
under another name that matches its URDF (``ur5`` for ``ur5_robot.urdf``) and then
takes the loader class of the module whose URDF is ``<name>.urdf`` or
``<name>_robot.urdf`` (``UR3Loader``, ``ur3_robot.urdf``); without one the name is
refused. :data:`FIXED_BASE_ARMS` are desk arms that example-robot-data loads with a
free-flyer root: tsctl loads them with their base fixed, as their URDF describes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..exceptions import URDFError

FIXED_BASE_ARMS = frozenset({"so100", "so101"})
"""Names whose example-robot-data loader adds a free-flyer root to a fixed-base arm."""


def robots() -> dict[str, type[Any]]:
    """example-robot-data's name table (empty if it is not installed)."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover
        return {}
    return dict(ROBOTS)


def _stem(cls: type) -> str:
    return Path(getattr(cls, "urdf_filename", "") or getattr(cls, "sdf_filename", "")
                or "").stem.lower()


def _owns(name: str, cls: type) -> bool:
    """Whether the URDF of ``cls`` is named after ``name`` (``ur5`` for ``ur5_robot``)."""
    stem = _stem(cls)
    return stem in (name, f"{name}_robot")


def _all_loaders() -> list[type[Any]]:
    from example_robot_data import robots_loader
    from example_robot_data.utils import RobotLoader

    return [c for c in vars(robots_loader).values()
            if isinstance(c, type) and issubclass(c, RobotLoader)]


def loader_class(name: str) -> type[Any]:
    """The loader class that loads the robot called ``name``.

    Raises
    ------
    URDFError
        example-robot-data maps ``name`` to another robot's files and has no loader
        of ``name``'s own.
    """
    table = robots()
    cls = table[name]
    owners = [n for n, c in table.items() if c is cls and n != name and _owns(n, c)]
    if not owners or _owns(name, cls):
        return cls
    for other in _all_loaders():
        if _owns(name, other):
            return other
    raise URDFError(f"example-robot-data maps '{name}' to the files of '{owners[0]}' "
                    f"({cls.urdf_filename}) and has no model of its own for it; load a "
                    f"URDF of {name} by path")


def is_floating(name: str) -> bool:
    """Whether tsctl treats example-robot-data's ``name`` as a floating-base robot."""
    return name not in FIXED_BASE_ARMS and bool(getattr(robots()[name], "free_flyer", False))


def load(name: str) -> Any:
    """An example-robot-data loader instance of ``name`` (fixed base), checked.

    Raises
    ------
    URDFError
        A floating-base robot, a name mapped to another robot's files, or a model
        example-robot-data cannot build here (the reason in one line).
    """
    if is_floating(name):
        raise URDFError(f"robot '{name}' has a floating base; tsctl controls fixed-base "
                        "arms only")
    cls = loader_class(name)
    if getattr(cls, "free_flyer", False):  # FIXED_BASE_ARMS: the URDF's own fixed base
        cls = type(cls.__name__, (cls,), {"free_flyer": False})
    try:
        return cls()
    except Exception as error:  # noqa: BLE001  (a third-party loader: any failure is its own)
        reason = str(error).strip().splitlines()[0] if str(error).strip() else \
            type(error).__name__
        raise URDFError(f"example-robot-data cannot load '{name}': {reason}") from error


def urdf_path(name: str) -> Path | None:
    """The URDF file example-robot-data would load for ``name``, without loading it."""
    from example_robot_data.utils import getModelPath

    cls = loader_class(name)
    filename = getattr(cls, "urdf_filename", "")
    if not filename:
        return None
    sub = Path(cls.path) / cls.urdf_subpath / filename
    try:
        return Path(getModelPath(str(sub))) / sub
    except OSError:  # pragma: no cover
        return None


def joints_without_effort(name: str) -> list[str]:
    """Movable joints of ``name``'s URDF whose ``<limit effort>`` is missing, 0 or inf.

    Read from the XML (no model is built), for ``tsctl robots``: such a model loads
    only with ``--torque-limit``.
    """
    import math
    import xml.etree.ElementTree as ET

    path = urdf_path(name)
    if path is None or not path.is_file():
        return []
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return []
    missing = []
    for joint in root.iter("joint"):
        if joint.get("type") not in ("revolute", "prismatic", "continuous"):
            continue
        if joint.find("mimic") is not None:
            continue
        limit = joint.find("limit")
        try:
            effort = float(limit.get("effort", "0")) if limit is not None else 0.0
        except ValueError:
            effort = 0.0
        if not (math.isfinite(effort) and effort > 0):
            missing.append(joint.get("name", "?"))
    return missing
