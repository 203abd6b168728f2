"""From a resolved scenario to tsctl objects: waypoint files, paths, timing laws.

:func:`build_reference` turns the ``path`` and ``timing`` tables of a resolved
:class:`~tsctl.scenario.Scenario` into a :class:`~tsctl.Reference`; the checks of (4)-(6)
then run in :class:`~tsctl.Reference` itself. :func:`read_waypoints` reads the waypoint
files that ``tsctl run --waypoints FILE`` accepts:

- CSV: one configuration per line, values separated by commas; an optional first line
  of joint names fixes the column order; lines starting with ``#`` are skipped.
- JSON: a list of configurations, or ``{"joints": [...], "points": [[...], ...]}``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar, cast

from ..exceptions import ConfigError
from ..inputs import InputFileUsageError, parse_json, read_text
from ..paths import Circle, PointToPoint, Spline
from ..paths import Path as JointPath
from ..reference import Reference
from ..robot import Robot
from ..timing import ConstantSpeed, PaperTiming, RestToRest, TimingLaw

if TYPE_CHECKING:
    from .spec import Scenario

_T = TypeVar("_T")


def _resolved(value: _T | None) -> _T:
    """``value`` of a resolved scenario, which is never ``None``: a typing cast, no check."""
    return cast(_T, value)


def read_waypoints(path: Path) -> tuple[tuple[str, ...] | None, list[list[float]]]:
    """Joint names (or ``None``) and rows of a CSV or JSON waypoint file."""
    if path.suffix.lower() == ".json":
        data = parse_json(path, "waypoint file", usage=True)
        header = None
        if isinstance(data, dict):
            header = data.get("joints")
            data = data.get("points")
            if header is not None and not (isinstance(header, list)
                                           and all(isinstance(h, str) for h in header)):
                raise ConfigError(f"waypoint file {path}: 'joints' must be a list of names")
        if not isinstance(data, list) or not all(isinstance(r, list) for r in data):
            raise ConfigError(f"waypoint file {path}: expected a list of configurations or "
                              '{"joints": [...], "points": [[...], ...]}')
        rows = [[_cell(path, k + 1, v) for v in row] for k, row in enumerate(data)]
        return (tuple(header) if header else None), rows
    header, rows = None, []
    content = read_text(path, "waypoint file", usage=True)
    for number, line in enumerate(content.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None and not rows and not _numeric(cells[0]):
            header = tuple(cells)
            continue
        rows.append([_cell(path, number, c) for c in cells])
    if len(rows) > 1 and len(rows[-1]) < len(rows[0]) and not content.endswith("\n"):
        raise InputFileUsageError(path, "truncated", f"waypoint file {path} is truncated: "
                                  f"its last row has {len(rows[-1])} of {len(rows[0])} "
                                  "values and no line end")
    return header, rows


def _numeric(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _cell(path: Path, line: int, value: object) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputFileUsageError(path, "corrupt", f"waypoint file {path} is corrupt: row "
                                  f"{line}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise ConfigError(f"waypoint file {path}, row {line}: {value!r} is not finite")
    return number


def order_columns(rows: Sequence[Sequence[float]], header: Sequence[str] | None,
                  robot: Robot, where: str) -> tuple[tuple[float, ...], ...]:
    """Rows as tuples in the robot's joint order; check one column per controlled joint."""
    n = robot.dof
    if header is not None:
        missing = [j for j in robot.joint_names if j not in header]
        extra = [h for h in header if h not in robot.joint_names]
        if missing or extra or len(header) != n:
            raise ConfigError(
                f"{where}: the columns {list(header)} must be the controlled joints of "
                f"{robot.name}: {', '.join(robot.joint_names)}")
        index = [list(header).index(j) for j in robot.joint_names]
        rows = [[row[i] for i in index] if len(row) == n else row for row in rows]
    for k, row in enumerate(rows):
        if len(row) != n:
            raise ConfigError(
                f"{where}: waypoint {k} has {len(row)} values but {robot.name} controls {n} "
                f"joints ({', '.join(robot.joint_names)}); give one value per joint")
    return tuple(tuple(float(x) for x in row) for row in rows)


def build_path(scenario: Scenario, robot: Robot) -> JointPath:
    """Build the path of a resolved scenario, :math:`q_d(s)` on :math:`[s_0, s_f]` (4)."""
    spec, s0 = scenario.path, scenario.timing.s_start
    if spec.kind == "circle":
        joints = tuple(robot.joint_names.index(j) for j in _resolved(spec.joints))
        return Circle(center=_resolved(spec.center), radius=_resolved(spec.radius),
                      speed=_resolved(spec.speed), joints=cast("tuple[int, int]", joints),
                      s_ref=s0)
    s_end = _resolved(spec.s_end)
    if s_end <= s0:
        raise ConfigError(f"path.s_end = {s_end:g} must exceed timing.s_start = {s0:g}")
    if spec.kind == "point-to-point":
        return PointToPoint(_resolved(spec.start), _resolved(spec.goal), s0, s_end)
    return Spline(_resolved(spec.points), s0, s_end)


def build_timing(scenario: Scenario, path: JointPath) -> TimingLaw:
    """Build the timing law :math:`s(t)` of a resolved scenario (5), (39)."""
    spec = scenario.timing
    if spec.kind == "paper":
        return PaperTiming(spec.s_start, _resolved(spec.ramp_time), _resolved(spec.speed))
    if spec.kind == "constant":
        return ConstantSpeed(_resolved(spec.speed), spec.s_start, path.s_end)
    if path.periodic:
        raise ConfigError("timing 'rest-to-rest' needs a path with an end (point-to-point or "
                          "waypoints); use 'paper' or 'constant' on a circle")
    return RestToRest(spec.s_start, path.s_end, _resolved(spec.move_time))


def build_reference(scenario: Scenario, robot: Robot) -> Reference:
    """Path and timing law of a resolved scenario, checked against (4)-(6) and the robot."""
    path = build_path(scenario, robot)
    reference = Reference(path, build_timing(scenario, path))
    reference.check_robot(robot)
    return reference
