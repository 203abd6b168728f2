"""Reading a scenario: every value of the TOML layout checked, with the key named.

:func:`from_toml` reads a file, :func:`from_dict` a nested mapping (the TOML layout).
A missing key takes its default (the main job's, or ``None`` where
:func:`tsctl.scenario.defaults.resolve` chooses it for the robot); a bad one is a
:class:`~tsctl.exceptions.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..model_error import PLANT_ACTUATORS, PLANT_ENGINES, ModelError
from ..run_size import MAX_POINTS, check_count, check_run_size
from .controllers import delays, expand_controllers
from .spec import (
    ERROR_KEYS,
    GAIN_KEYS,
    HARDWARE_KEYS,
    PATH_KINDS,
    ROBOT_KEYS,
    RUN_KEYS,
    SECTIONS,
    SENSING_KEYS,
    TIMING_KINDS,
    GainSpec,
    HardwareSpec,
    PathSpec,
    RobotSpec,
    Scenario,
    SensingSpec,
    TimingSpec,
    check_timing_keys,
    default_timing,
    timing_keys,
)
from .toml import (
    check_keys,
    choice,
    existing_file,
    folder_name,
    gain,
    matrix,
    name_map,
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
    """Read a scenario file; relative file names in it start at its folder.

    Parameters
    ----------
    path:
        The scenario's TOML file (``~`` expanded).
    """
    path = Path(path).expanduser()
    return from_dict(read_toml(path), base_dir=path.resolve().parent)


load_scenario = from_toml
"""Read the scenario file at a path (the name ``tsctl.scenario`` exports)."""


Label = Callable[[str], str]
"""Maps a scenario key (``"gains.kp"``) to the name an error message uses (``"--kp"``)."""

Check = Callable[[str, Any], Any]
"""Checks one value; called with the value's label and the value."""


def parse_scenario(data: Mapping[str, Any], base: Path | None,
                   labels: Mapping[str, str]) -> Scenario:
    """Validate the TOML layout ``data`` into a :class:`Scenario` (:func:`from_dict`).

    One helper per section, in file order; each takes its table and returns its record.
    """
    def lab(key: str) -> str:
        return labels.get(key, key)

    check_keys(data, ("name",) + SECTIONS, "")
    for section in SECTIONS:
        if not isinstance(data.get(section, {}), Mapping):
            raise ConfigError(f"[{section}] must be a table")
    table = {section: dict(data.get(section, {})) for section in SECTIONS}
    name = folder_name(lab("name"), text(lab("name"), data.get("name", Scenario.name)))
    robot = parse_robot(table["robot"], base, lab)
    path = parse_path(table["path"], base, lab)
    scenario = Scenario(
        name=name,
        robot=robot,
        path=path,
        timing=parse_timing(table["timing"], path.kind, lab),
        gains=parse_gains(table["gains"], lab),
        model_error=parse_model_error(table["model_error"], base, lab),
        sensing=parse_sensing(table["sensing"], lab),
        hardware=parse_hardware(table["hardware"], lab),
        base_dir=base,
        **parse_run(table["run"], lab),
    )
    delay, observer_delay = delays(scenario)  # before any work: the robot is not loaded yet
    check_run_size(scenario.duration, scenario.rate, substeps=scenario.substeps, delay=delay,
                   observer_delay=observer_delay)
    return scenario


def optional(raw: Mapping[str, Any], section: str, lab: Label,
             checks: Mapping[str, Check]) -> dict[str, Any]:
    """``{key: check(label, value)}`` for each key of ``checks``; ``None`` where it is absent."""
    return {key: check(lab(f"{section}.{key}"), raw[key]) if key in raw else None
            for key, check in checks.items()}


def parse_robot(raw: dict[str, Any], base: Path | None, lab: Label) -> RobotSpec:
    """The ``[robot]`` table: a preset, example-robot-data name or URDF file, and limits."""
    check_keys(raw, ROBOT_KEYS, "robot")
    spec = text(lab("robot.spec"), raw.get("spec", RobotSpec.spec))
    if spec.endswith(".urdf") or "/" in spec:
        spec = existing_file(lab("robot.spec"), spec, base)
    return RobotSpec(spec=spec, **optional(raw, "robot", lab, {
        "joints": names,
        "torque_limits": per_joint,
        "command_gain": per_joint,
        "command_limits": per_joint,
        "velocity_limits": per_joint,
        "armature": lambda key, value: per_joint(key, value, strict=False),
        "torque_rate_limit": per_joint,
    }))


def parse_path(raw: dict[str, Any], base: Path | None, lab: Label) -> PathSpec:
    """The ``[path]`` table: its kind, then the keys of that kind."""
    kind = choice(lab("path.kind"), raw.pop("kind", PathSpec.kind), tuple(PATH_KINDS))
    check_keys(raw, PATH_KINDS[kind], "path", f" for kind '{kind}'")
    path = PathSpec(kind=kind, **optional(raw, "path", lab, {
        "joints": lambda key, value: names(key, value, 2),
        "center": vector,
        "radius": number,
        "speed": number,
        "start": vector,
        "goal": vector,
        "points": matrix,
        "file": lambda key, value: existing_file(key, value, base),
        "s_end": number,
    }))
    if path.points is not None and path.file is not None:
        raise ConfigError(f"give {lab('path.points')} or {lab('path.file')}, not both")
    return path


def parse_timing(raw: dict[str, Any], path_kind: str, lab: Label) -> TimingSpec:
    """The ``[timing]`` table: only keys of the chosen law (or the default one of the path)."""
    kind = raw.pop("kind", None)
    if kind is not None:
        kind = choice(lab("timing.kind"), kind, tuple(TIMING_KINDS))
    law = kind or default_timing(path_kind)
    check_timing_keys([k for k in raw if k in timing_keys(None)], kind, path_kind, lab)
    check_keys(raw, TIMING_KINDS[law], "timing", f" for the {law} timing law")
    s0 = raw.get("s_start", TimingSpec.s_start)
    if isinstance(s0, (int, float)) and not isinstance(s0, bool) and s0 <= 0:
        raise ConfigError(f"{lab('timing.s_start')} must be > 0, got {s0!r}: the method needs "
                          "s0 > 0 (6), since beta1 = M q_d'(sigma) s vanishes at s = 0")
    return TimingSpec(kind=kind, s_start=number(lab("timing.s_start"), s0),
                      **optional(raw, "timing", lab, dict.fromkeys(
                          ("ramp_time", "speed", "move_time"), number)))


def parse_gains(raw: dict[str, Any], lab: Label) -> GainSpec:
    """The ``[gains]`` table; the defaults are those of :class:`GainSpec`."""
    check_keys(raw, GAIN_KEYS, "gains")
    default = GainSpec()
    gains = GainSpec(
        kp=None if raw.get("kp") is None else gain(lab("gains.kp"), raw["kp"]),
        kv=None if raw.get("kv") is None else gain(lab("gains.kv"), raw["kv"]),
        kpc=number(lab("gains.kpc"), raw.get("kpc", default.kpc)),
        margin=number(lab("gains.margin"), raw.get("margin", default.margin)),
        lookahead_margin=number(lab("gains.lookahead_margin"),
                                raw.get("lookahead_margin", default.lookahead_margin)),
        lookahead_points=int(number(lab("gains.lookahead_points"),
                                    raw.get("lookahead_points", default.lookahead_points),
                                    integer=True)),
        **optional(raw, "gains", lab, {"kvc": number, "kr": number}),
    )
    for key in ("margin", "lookahead_margin"):
        if getattr(gains, key) > 1.0:
            raise ConfigError(f"{lab('gains.' + key)} must be in (0, 1], got "
                              f"{getattr(gains, key)!r}")
    if gains.lookahead_points < 9:
        raise ConfigError(f"{lab('gains.lookahead_points')} must be >= 9, got "
                          f"{gains.lookahead_points}")
    check_count(lab("gains.lookahead_points"), gains.lookahead_points, MAX_POINTS,
                "a viable set of that many points takes minutes to build and more memory")
    return gains


def parse_model_error(raw: dict[str, Any], base: Path | None, lab: Label) -> ModelError:
    """The ``[model_error]`` table; the defaults are those of :meth:`Scenario.paper`."""
    check_keys(raw, ERROR_KEYS, "model_error")
    default = Scenario().model_error

    def get(key: str, check: Check) -> Any:
        return check(lab(f"model_error.{key}"), raw.get(key, getattr(default, key)))

    def non_negative(key: str, value: Any) -> float:
        return number(key, value, strict=False)

    plant = {key: value for key, value in optional(raw, "model_error", lab, {
        "plant_armature": lambda key, value: per_joint(key, value, strict=False),
        "plant_engine": lambda key, value: choice(key, value, PLANT_ENGINES),
        "plant_mjcf": lambda key, value: existing_file(key, value, base),
        "plant_joints": name_map,
        "plant_actuators": lambda key, value: choice(key, value, PLANT_ACTUATORS),
    }).items() if value is not None}
    if plant.get("plant_engine") == "pinocchio" and "plant_mjcf" in plant:
        raise ConfigError(f"{lab('model_error.plant_mjcf')} is integrated by MuJoCo: drop "
                          f"{lab('model_error.plant_engine')} = \"pinocchio\" or the MJCF")
    try:
        return ModelError(
            mass_scale=get("mass_scale", number),
            payload_mass=get("payload_mass", non_negative),
            payload_offset=get("payload_offset", lambda key, value: vector(key, value, 3)),
            friction_scale=get("friction_scale", non_negative),
            armature_scale=get("armature_scale", non_negative),
            **optional(raw, "model_error", lab, {
                "payload_frame": text,
                "plant_urdf": lambda key, value: existing_file(key, value, base),
            }),
            **plant,
        )
    except ConfigError as error:  # a combination of keys: name the table
        raise ConfigError(f"[model_error]: {error}") from None


def parse_sensing(raw: dict[str, Any], lab: Label) -> SensingSpec:
    """The ``[sensing]`` table: a preset and field overrides, checked as a Sensing would be."""
    from ..simulation.sensing import REALISTIC, SENSING_PRESETS, VELOCITY_ESTIMATORS, Sensing

    check_keys(raw, SENSING_KEYS, "sensing")

    def non_negative(key: str, value: Any) -> float:
        return number(key, value, strict=False)

    def whole(key: str, value: Any) -> int:
        return int(number(key, value, integer=True, strict=False))

    spec = SensingSpec(**optional(raw, "sensing", lab, {
        "preset": lambda key, value: choice(key, value, SENSING_PRESETS),
        "encoder_counts": gain,
        "velocity": lambda key, value: choice(key, value, VELOCITY_ESTIMATORS),
        "cutoff": number,
        "filter_order": whole,
        "noise": non_negative,
        "seed": whole,
        "delay": non_negative,
        "dac_bits": whole,
        "dac_range": gain,
        "lag": number,
    }))
    base = REALISTIC if spec.preset == "realistic" else {}
    try:  # the values together, as the run will combine them (encoder counts aside)
        Sensing(**{**base, **spec.overrides()})
    except ConfigError as error:
        for key, value in spec.overrides().items():  # a value bad on its own is named
            try:
                Sensing(**{**base, key: value})
            except ConfigError as own:
                raise ConfigError(f"{lab('sensing.' + key)}: {own}") from None
        raise ConfigError(f"[sensing]: {error}") from None
    return spec


def parse_hardware(raw: dict[str, Any], lab: Label) -> HardwareSpec:
    """The ``[hardware]`` table: the arm's address and the settings of a run on it."""
    from ..hardware import ARMS, GRAVITY_SOURCES, REALTIME

    check_keys(raw, HARDWARE_KEYS, "hardware")
    default = HardwareSpec()

    def get(key: str, check: Check) -> Any:
        return check(lab(f"hardware.{key}"), raw[key]) if key in raw else getattr(default, key)

    def host(key: str, value: Any) -> str:
        value = text(key, value).strip()
        if not value or any(c.isspace() for c in value):
            raise ConfigError(f"{key} must be the arm's address (a host name or IP address), "
                              f"got {value!r}")
        return value

    others = [k for k in raw if k != "host"]
    if others and "host" not in raw:
        raise ConfigError(f"{lab('hardware.' + others[0])} sets a run on a robot, and no robot "
                          f"is given: add {lab('hardware.host')} (the arm's address)")
    return HardwareSpec(
        host=get("host", host),
        arm=get("arm", lambda key, value: choice(key, value, tuple(ARMS))),
        gravity=get("gravity", lambda key, value: choice(key, value, GRAVITY_SOURCES)),
        realtime=get("realtime", lambda key, value: choice(key, value, REALTIME)),
        start_tolerance=get("start_tolerance", number),
        approach=get("approach", _flag),
        stop_time=get("stop_time", number),
        missed_limit=get("missed_limit", lambda key, value: int(
            number(key, value, integer=True, strict=False))),
    )


def parse_run(raw: dict[str, Any], lab: Label) -> dict[str, Any]:
    """The ``[run]`` table, as the :class:`Scenario` fields it sets."""
    check_keys(raw, RUN_KEYS, "run")
    default = Scenario()
    window = number(lab("run.metrics_window"), raw.get("metrics_window",
                                                      default.metrics_window), strict=False)
    rate = number(lab("run.rate"), raw.get("rate", default.rate))
    if 0 < window < 1.0 / rate:
        raise ConfigError(f"{lab('run.metrics_window')} must be 0 (the whole run) or at least "
                          f"one control period ({1.0 / rate:g} s), got {window:g}")
    return {
        "controllers": expand_controllers(
            names(lab("run.controllers"), raw.get("controllers", default.controllers)),
            lab("run.controllers")),
        "duration": number(lab("run.duration"), raw.get("duration", default.duration)),
        "rate": rate,
        "substeps": int(number(lab("run.substeps"), raw.get("substeps", default.substeps),
                               integer=True)),
        "metrics_window": window or None,
        "adapt": _flag(lab("run.adapt"), raw.get("adapt", default.adapt)),
        "velocity_limits": _flag(lab("run.velocity_limits"),
                                 raw.get("velocity_limits", default.velocity_limits)),
        **parse_observer(raw, rate, lab),
    }


def parse_observer(raw: dict[str, Any], rate: float, lab: Label) -> dict[str, Any]:
    """The ``[run]`` keys of the state observer, checked against the control ``rate`` [Hz]."""
    from ..estimation import DEFAULT_BANDWIDTH, ObserverOptions

    on = _flag(lab("run.observer"), raw.get("observer", Scenario().observer))
    out: dict[str, Any] = {"observer": on, "observer_bandwidth": None, "observer_delay": None}
    for key, check in (("observer_bandwidth", number),
                       ("observer_delay", lambda key, value: int(
                           number(key, value, integer=True, strict=False)))):
        if key in raw:
            if not on:
                raise ConfigError(f"{lab('run.' + key)} sets the state observer, which is "
                                  f"off: add {_switch(lab('run.observer'))}")
            out[key] = check(lab(f"run.{key}"), raw[key])
    if on:
        bandwidth = out["observer_bandwidth"]
        options = ObserverOptions(DEFAULT_BANDWIDTH if bandwidth is None else bandwidth)
        try:
            options.check_rate(rate)
        except ConfigError as error:
            raise ConfigError(f"{lab('run.observer_bandwidth')}: {error}") from None
    return out


def _switch(label: str) -> str:
    """How to turn a flag on where ``label`` was read: ``--flag`` or ``key = true``."""
    return label if label.startswith("-") else f"{label} = true"


def _flag(key: str, value: Any) -> bool:
    """A boolean scenario value (TOML ``true`` / ``false``)."""
    if not isinstance(value, bool):
        raise ConfigError(f"{key} must be true or false, got {value!r}")
    return value
