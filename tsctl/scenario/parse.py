"""Reading a scenario: every value of the TOML layout checked, with the key named.

:func:`from_toml` reads a file, :func:`from_dict` a nested mapping (the TOML layout).
A missing key takes its default (the main job's, or ``None`` where
:func:`tsctl.scenario.defaults.resolve` chooses it for the robot); a bad one is a
:class:`~tsctl.exceptions.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

from ..exceptions import ConfigError
from ..model_error import ModelError
from .controllers import expand_controllers
from .spec import (
    ERROR_KEYS,
    GAIN_KEYS,
    PATH_KINDS,
    ROBOT_KEYS,
    RUN_KEYS,
    SECTIONS,
    TIMING_KINDS,
    GainSpec,
    PathSpec,
    RobotSpec,
    Scenario,
    TimingSpec,
    check_timing_keys,
    default_timing,
    timing_keys,
)
from .toml import (
    check_keys,
    choice,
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


def from_dict(data: Mapping[str, Any], *, base_dir: Path | None = None,
              labels: Mapping[str, str] | None = None) -> Scenario:
    """Validate a nested mapping (the TOML layout); missing keys take defaults.

    ``base_dir`` is the folder relative file names start from; ``labels`` maps a key
    such as ``"gains.kp"`` to the name errors should use (``"--kp"`` for a
    command-line value).
    """
    return parse_scenario(data, base_dir, labels or {})


def from_toml(path: str | Path) -> Scenario:
    """Read a scenario file; relative file names in it start at its folder."""
    path = Path(path).expanduser()
    return from_dict(read_toml(path), base_dir=path.resolve().parent)


load_scenario = from_toml
"""Read the scenario file at a path (the name ``tsctl.scenario`` exports)."""


def parse_scenario(data: Mapping[str, Any], base: Path | None,
                   labels: Mapping[str, str]) -> Scenario:
    """Validate the TOML layout ``data`` into a :class:`Scenario` (:func:`from_dict`)."""
    def lab(key: str) -> str:
        return labels.get(key, key)

    check_keys(data, ("name",) + SECTIONS, "")
    for section in SECTIONS:
        if not isinstance(data.get(section, {}), Mapping):
            raise ConfigError(f"[{section}] must be a table")
    default = Scenario.paper()
    name = text(lab("name"), data.get("name", default.name))

    raw = dict(data.get("robot", {}))
    check_keys(raw, ROBOT_KEYS, "robot")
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
        joints=cast("tuple[str, str]", names(lab("path.joints"), raw["joints"], 2))
        if "joints" in raw else None,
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
    law = tkind or default_timing(kind)
    check_timing_keys([k for k in raw if k in timing_keys(None)], tkind, kind, lab)
    check_keys(raw, TIMING_KINDS[law], "timing", f" for the {law} timing law")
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
    check_keys(raw, GAIN_KEYS, "gains")
    gains = GainSpec(
        kp=gain(lab("gains.kp"), raw.get("kp", 70.0)),
        kv=gain(lab("gains.kv"), raw.get("kv", 3.5)),
        kpc=number(lab("gains.kpc"), raw.get("kpc", 10.0)),
        kvc=number(lab("gains.kvc"), raw["kvc"]) if "kvc" in raw else None,
        kr=number(lab("gains.kr"), raw["kr"]) if "kr" in raw else None,
        margin=number(lab("gains.margin"), raw.get("margin", 0.9)),
    )
    if gains.margin > 1.0:
        raise ConfigError(f"{lab('gains.margin')} must be in (0, 1], got {gains.margin!r}")

    raw = dict(data.get("model_error", {}))
    check_keys(raw, ERROR_KEYS, "model_error")
    error = ModelError(
        mass_scale=number(lab("model_error.mass_scale"), raw.get("mass_scale", 1.2)),
        payload_mass=number(lab("model_error.payload_mass"), raw.get("payload_mass", 0.0),
                            strict=False),
        payload_frame=text(lab("model_error.payload_frame"), raw["payload_frame"])
        if "payload_frame" in raw else None,
        payload_offset=cast("tuple[float, float, float]", vector(
            lab("model_error.payload_offset"), raw.get("payload_offset", (0.0, 0.0, 0.0)), 3)),
        friction_scale=number(lab("model_error.friction_scale"),
                              raw.get("friction_scale", 1.0), strict=False),
        plant_urdf=existing_file(lab("model_error.plant_urdf"), raw["plant_urdf"], base)
        if "plant_urdf" in raw else None,
    )

    raw = dict(data.get("run", {}))
    check_keys(raw, RUN_KEYS, "run")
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

