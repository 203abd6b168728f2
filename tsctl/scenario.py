"""Scenarios: one run described reproducibly, as a frozen record and a TOML file.

A :class:`Scenario` names the robot (and its limit overrides), the path, the timing
law, the controllers, their gains, the model error and the run's length and rate. It
is read from TOML (:meth:`Scenario.from_toml`), written back (:meth:`Scenario.to_toml`)
and run by :func:`run_scenario`, the one call behind ``tsctl run``. Every key left out
takes the value of the main job, :meth:`Scenario.paper`; path and timing values that
depend on the robot are chosen by :func:`tsctl.scenario_defaults.resolve` and written
into the resolved scenario of every run. The file format is documented in
``docs/cli.md``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .exceptions import ConfigError
from .model_error import ModelError
from .scenario_toml import (
    PerJoint,
    check_keys,
    choice,
    dumps,
    existing_file,
    gain,
    matrix,
    names,
    number,
    per_joint,
    read_toml,
    text,
    vector,
)

if TYPE_CHECKING:
    from .result import Result

PATH_KINDS: dict[str, tuple[str, ...]] = {
    "circle": ("joints", "center", "radius", "speed"),
    "point-to-point": ("start", "goal", "s_end"),
    "waypoints": ("points", "file", "s_end"),
}
"""Path kinds and the keys each takes (besides ``kind``)."""

TIMING_KINDS: dict[str, tuple[str, ...]] = {
    "paper": ("s_start", "ramp_time", "speed"),
    "constant": ("s_start", "speed"),
    "rest-to-rest": ("s_start", "move_time"),
}
"""Timing-law kinds and the keys each takes (besides ``kind``)."""

_ROBOT = ("spec", "joints", "torque_limits", "command_gain", "command_limits")
_RUN = ("controllers", "duration", "rate", "substeps", "metrics_window")
_GAINS = ("kp", "kv", "kpc", "kvc", "kr")
_ERROR = ("mass_scale", "payload_mass", "payload_frame", "payload_offset", "friction_scale",
          "plant_urdf")
_SECTIONS = ("robot", "path", "timing", "gains", "model_error", "run")


@dataclass(frozen=True)
class RobotSpec:
    """The estimated robot: :func:`tsctl.load_robot` arguments (limits in N·m or command unit)."""

    spec: str = "citedi_2dof"
    joints: tuple[str, ...] | None = None
    torque_limits: PerJoint = None  # tau_max [N·m] (2)
    command_gain: PerJoint = None  # K [N·m per command unit] (27)
    command_limits: PerJoint = None  # u_max [command unit] (40)


@dataclass(frozen=True)
class PathSpec:
    """A path :math:`q_d(s)` (4); ``None`` values are chosen for the robot at run time.

    ``joints`` names the two joints of a circle; ``center``, ``start``, ``goal`` and the
    rows of ``points`` are joint values [rad or m]; ``radius`` :math:`r_0` [rad];
    ``speed`` :math:`v_0` [rad per unit of s]; ``s_end`` :math:`s_f` of a finite path;
    ``file`` a CSV or JSON file of waypoints.
    """

    kind: str = "circle"
    joints: tuple[str, str] | None = None
    center: tuple[float, ...] | None = None
    radius: float | None = None
    speed: float | None = None
    start: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    points: tuple[tuple[float, ...], ...] | None = None
    file: str | None = None
    s_end: float | None = None


@dataclass(frozen=True)
class TimingSpec:
    """A timing law :math:`s(t)` (5); ``kind = None`` picks paper (39) or rest-to-rest.

    ``s_start`` :math:`s_0 > 0` (6); ``ramp_time`` [s] and ``speed`` [1/s] of (39) or
    of a constant speed; ``move_time`` [s] of a rest-to-rest motion.
    """

    kind: str | None = None
    s_start: float = 1.0
    ramp_time: float | None = None
    speed: float | None = None
    move_time: float | None = None


@dataclass(frozen=True)
class GainSpec:
    r""":math:`K_p` [1/s²], :math:`K_v` [1/s] (41)-(42), :math:`k_{pc}, k_{vc}, k_r` (24)-(25).

    ``kvc = None`` means :math:`2\sqrt{k_{pc}}`, ``kr = None`` means :math:`k_{pc}/2`.
    """

    kp: float | tuple[float, ...] = 70.0
    kv: float | tuple[float, ...] = 3.5
    kpc: float = 10.0
    kvc: float | None = None
    kr: float | None = None


@dataclass(frozen=True)
class Scenario:
    """One run: robot, path, timing, controllers, gains, model error, duration and rate.

    Attributes
    ----------
    controllers:
        Names from :data:`tsctl.control.CONTROLLERS`, run in this order.
    duration:
        Length of the run [s] (a cap for a finite task, see :func:`tsctl.simulate`).
    rate:
        Control rate [Hz].
    substeps:
        Plant integration steps per control period.
    metrics_window:
        The error metrics cover the last this many seconds; ``None`` the whole run.
    base_dir:
        Folder that relative file names in the scenario start from (not written).
    """

    name: str = "paper"
    robot: RobotSpec = field(default_factory=RobotSpec)
    path: PathSpec = field(default_factory=PathSpec)
    timing: TimingSpec = field(default_factory=TimingSpec)
    gains: GainSpec = field(default_factory=GainSpec)
    model_error: ModelError = field(default_factory=lambda: ModelError(mass_scale=1.2))
    controllers: tuple[str, ...] = ("classical", "time-scaling")
    duration: float = 10.0
    rate: float = 1000.0
    substeps: int = 1
    metrics_window: float | None = 3.0
    base_dir: Path | None = field(default=None, compare=False)

    @classmethod
    def paper(cls) -> Scenario:
        """Return the main job: section 5 of the paper, with plant masses and inertias +20 %.

        The 2-DOF arm follows the circle of radius 1 rad, :math:`v_0 = 7.5` (section
        5.2.1) with the timing law (39) for 10 s at 1 kHz, under the classical (35)-(36)
        and the time-scaling (37)-(38) controllers with the gains (41)-(42).
        """
        return cls(
            name="paper",
            robot=RobotSpec("citedi_2dof", joints=("joint1", "joint2")),
            path=PathSpec("circle", joints=("joint1", "joint2"), center=(0.0, 0.0),
                          radius=1.0, speed=7.5),
            timing=TimingSpec("paper", s_start=1.0, ramp_time=1.0, speed=1.0),
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, base_dir: Path | None = None,
                  labels: Mapping[str, str] | None = None) -> Scenario:
        """Validate a nested mapping (the TOML layout); missing keys take defaults.

        ``labels`` maps a key such as ``"gains.kp"`` to the name errors should use
        (``"--kp"`` for a command-line value).
        """
        return _parse(data, base_dir, labels or {})

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Read a scenario file; relative file names in it start at its folder."""
        path = Path(path).expanduser()
        return cls.from_dict(read_toml(path), base_dir=path.resolve().parent)

    def to_dict(self) -> dict[str, Any]:
        """Return the TOML layout of this scenario (unset values left out)."""
        def table(record: Any, keys: tuple[str, ...]) -> dict[str, Any]:
            out = {}
            for key in keys:
                value = getattr(record, key)
                if isinstance(value, tuple) and value and isinstance(value[0], tuple) \
                        and isinstance(value[0][0], str):
                    value = dict(value)
                if value is not None:
                    out[key] = value
            return out

        error = table(self.model_error, _ERROR)
        if error.get("payload_offset") == (0.0, 0.0, 0.0):
            del error["payload_offset"]
        run = table(self, _RUN)
        return {
            "name": self.name,
            "robot": table(self.robot, _ROBOT),
            "path": table(self.path, ("kind",) + PATH_KINDS[self.path.kind]),
            "timing": table(self.timing, ("kind",) + _timing_keys(self.timing.kind)),
            "gains": table(self.gains, _GAINS),
            "model_error": error,
            "run": run if self.metrics_window is not None else {**run, "metrics_window": 0.0},
        }

    def to_toml(self, header: tuple[str, ...] = ()) -> str:
        """TOML text that :meth:`from_toml` reads back to this scenario."""
        return dumps(self.to_dict(), header)

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with some fields replaced (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)


def load_scenario(path: str | Path) -> Scenario:
    """Read the scenario file at ``path`` (see :meth:`Scenario.from_toml`)."""
    return Scenario.from_toml(path)


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, force: bool = False,
                 progress: bool = False, figures: bool = True) -> dict[str, Result]:
    """Run every controller of ``scenario``, writing ``out_dir`` if given.

    The results by controller name; see :func:`tsctl.scenario_run.run_scenario` for the
    output folder. ``figures=False`` skips the PNG figures.
    """
    from .scenario_run import run_scenario as run

    return run(scenario, out_dir=out_dir, force=force, progress=progress, figures=figures)


def _timing_keys(kind: str | None) -> tuple[str, ...]:
    if kind is None:
        return tuple(dict.fromkeys(k for keys in TIMING_KINDS.values() for k in keys))
    return TIMING_KINDS[kind]


def _parse(data: Mapping[str, Any], base: Path | None, labels: Mapping[str, str]) -> Scenario:
    def lab(key: str) -> str:
        return labels.get(key, key)

    check_keys(data, ("name",) + _SECTIONS, "")
    for section in _SECTIONS:
        if not isinstance(data.get(section, {}), Mapping):
            raise ConfigError(f"[{section}] must be a table")
    default = Scenario.paper()
    name = text(lab("name"), data.get("name", default.name))

    raw = dict(data.get("robot", {}))
    check_keys(raw, _ROBOT, "robot")
    spec = text(lab("robot.spec"), raw.get("spec", default.robot.spec))
    if spec.endswith(".urdf") or "/" in spec:
        spec = existing_file(lab("robot.spec"), spec, base)
    robot = RobotSpec(
        spec=spec,
        joints=names(lab("robot.joints"), raw["joints"]) if "joints" in raw else None,
        **{k: per_joint(lab(f"robot.{k}"), raw.get(k))
           for k in ("torque_limits", "command_gain", "command_limits")},
    )

    raw = dict(data.get("path", {}))
    kind = choice(lab("path.kind"), raw.pop("kind", "circle"), tuple(PATH_KINDS))
    check_keys(raw, PATH_KINDS[kind], "path", f" for kind '{kind}'")
    path = PathSpec(
        kind=kind,
        joints=names(lab("path.joints"), raw["joints"], 2) if "joints" in raw else None,
        center=vector(lab("path.center"), raw["center"]) if "center" in raw else None,
        radius=number(lab("path.radius"), raw["radius"]) if "radius" in raw else None,
        speed=number(lab("path.speed"), raw["speed"]) if "speed" in raw else None,
        start=vector(lab("path.start"), raw["start"]) if "start" in raw else None,
        goal=vector(lab("path.goal"), raw["goal"]) if "goal" in raw else None,
        points=matrix(lab("path.points"), raw["points"]) if "points" in raw else None,
        file=existing_file(lab("path.file"), raw["file"], base) if "file" in raw else None,
        s_end=number(lab("path.s_end"), raw["s_end"]) if "s_end" in raw else None,
    )
    if path.points is not None and path.file is not None:
        raise ConfigError(f"give {lab('path.points')} or {lab('path.file')}, not both")

    raw = dict(data.get("timing", {}))
    tkind = raw.pop("kind", None)
    if tkind is not None:
        tkind = choice(lab("timing.kind"), tkind, tuple(TIMING_KINDS))
    check_keys(raw, _timing_keys(tkind), "timing", f" for kind '{tkind}'" if tkind else "")
    s0 = raw.get("s_start", 1.0)
    if isinstance(s0, (int, float)) and not isinstance(s0, bool) and s0 <= 0:
        raise ConfigError(f"{lab('timing.s_start')} must be > 0, got {s0!r}: the method needs "
                          "s0 > 0 (6), since beta1 = M q_d'(sigma) s vanishes at s = 0")
    timing = TimingSpec(
        kind=tkind,
        s_start=number(lab("timing.s_start"), s0),
        **{k: number(lab(f"timing.{k}"), raw[k]) if k in raw else None
           for k in ("ramp_time", "speed", "move_time")},
    )

    raw = dict(data.get("gains", {}))
    check_keys(raw, _GAINS, "gains")
    gains = GainSpec(
        kp=gain(lab("gains.kp"), raw.get("kp", 70.0)),
        kv=gain(lab("gains.kv"), raw.get("kv", 3.5)),
        kpc=number(lab("gains.kpc"), raw.get("kpc", 10.0)),
        kvc=number(lab("gains.kvc"), raw["kvc"]) if "kvc" in raw else None,
        kr=number(lab("gains.kr"), raw["kr"]) if "kr" in raw else None,
    )

    raw = dict(data.get("model_error", {}))
    check_keys(raw, _ERROR, "model_error")
    error = ModelError(
        mass_scale=number(lab("model_error.mass_scale"), raw.get("mass_scale", 1.2)),
        payload_mass=number(lab("model_error.payload_mass"), raw.get("payload_mass", 0.0),
                            strict=False),
        payload_frame=text(lab("model_error.payload_frame"), raw["payload_frame"])
        if "payload_frame" in raw else None,
        payload_offset=vector(lab("model_error.payload_offset"),
                              raw.get("payload_offset", (0.0, 0.0, 0.0)), 3),
        friction_scale=number(lab("model_error.friction_scale"),
                              raw.get("friction_scale", 1.0), strict=False),
        plant_urdf=existing_file(lab("model_error.plant_urdf"), raw["plant_urdf"], base)
        if "plant_urdf" in raw else None,
    )

    raw = dict(data.get("run", {}))
    check_keys(raw, _RUN, "run")
    from .scenario_run import expand_controllers

    controllers = expand_controllers(
        names(lab("run.controllers"), raw.get("controllers", default.controllers)),
        lab("run.controllers"))
    window = number(lab("run.metrics_window"), raw.get("metrics_window", 3.0), strict=False)
    return Scenario(
        name=name, robot=robot, path=path, timing=timing, gains=gains, model_error=error,
        controllers=controllers,
        duration=number(lab("run.duration"), raw.get("duration", default.duration)),
        rate=number(lab("run.rate"), raw.get("rate", default.rate)),
        substeps=int(number(lab("run.substeps"), raw.get("substeps", 1), integer=True)),
        metrics_window=window or None,
        base_dir=base,
    )

