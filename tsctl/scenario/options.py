"""The command-line face of a scenario: one option per scenario key, and overrides.

:data:`OPTIONS` is the table behind ``tsctl run``'s scenario options: each row maps a
flag to a scenario key (``--kp`` to ``gains.kp``). :func:`apply_overrides` merges the
values given on the command line into a scenario and validates the result, so an error
names the option. Changing the robot (or its controlled joints) drops what depended on
the old one: the path's parameters, per-joint limit and armature tables, the payload
frame, the plant URDF or MJCF and its joint map, and the name; changing a path or timing
kind drops that kind's parameters. A plant MJCF given on the command line brings its
engine (MuJoCo) with it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..estimation import DEFAULT_BANDWIDTH
from ..exceptions import ConfigError
from .parse import from_dict
from .spec import PATH_KINDS, TIMING_KINDS, HardwareSpec, Scenario, default_timing


@dataclass(frozen=True)
class Option:
    """A command-line option setting scenario key ``key``; ``kind`` says how to parse it.

    Kinds: ``flag`` (no value: sets true), ``off`` (no value: sets false), ``float``,
    ``int``, ``str``, ``file`` (a path, made absolute), ``list`` (comma-separated
    numbers), ``names`` (comma-separated names), ``gain`` (a number or comma-separated
    numbers), ``joints`` (``VALUE`` or repeated ``JOINT=VALUE``), ``map`` (repeated
    ``NAME=OTHER``).
    """

    flag: str
    key: str
    kind: str
    help: str
    metavar: str | None = None
    choices: tuple[str, ...] | None = None
    group: str = "scenario"
    show_default: bool = False  # help ends with the value of the default scenario
    unset: Any = None  # shown instead where the default scenario leaves the key unset


OPTIONS: tuple[Option, ...] = (
    Option("--name", "name", "str", "scenario name (default folder name)", group="run"),
    Option("--robot", "robot.spec", "str", "preset name, example-robot-data name or "
           "FILE.urdf", "NAME|FILE", group="robot", show_default=True),
    Option("--joints", "robot.joints", "names", "controlled joints, comma-separated; the "
           "others are locked", "J1,J2,...", group="robot"),
    Option("--torque-limit", "robot.torque_limits", "joints", "tau_max [N·m] for all "
           "joints, or JOINT=VALUE (repeatable); overrides <limit effort>", "[J=]TAU",
           group="robot"),
    Option("--command-gain", "robot.command_gain", "joints", "K [N·m per command unit], "
           "tau = K u (27); VALUE or JOINT=VALUE", "[J=]K", group="robot"),
    Option("--command-limit", "robot.command_limits", "joints", "u_max [command unit] (40);"
           " VALUE or JOINT=VALUE", "[J=]U", group="robot"),
    Option("--velocity-limit", "robot.velocity_limits", "joints", "v_max [rad/s] for all "
           "joints, or JOINT=VALUE (repeatable); overrides <limit velocity>", "[J=]V",
           group="robot"),
    Option("--armature", "robot.armature", "joints", "armature [kg·m²] (rotor inertia "
           "through the gearbox) for all joints, or JOINT=VALUE (repeatable): M + "
           "diag(armature); overrides the sidecar's", "[J=]A", group="robot"),
    Option("--torque-rate-limit", "robot.torque_rate_limit", "joints", "|dtau/dt| max "
           "[N·m/s] for all joints, or JOINT=VALUE (repeatable); overrides the sidecar's "
           "(fr3, panda: 1000)", "[J=]RATE", group="robot"),
    Option("--path", "path.kind", "str", "path kind", "KIND", tuple(PATH_KINDS),
           group="path", show_default=True),
    Option("--waypoints", "path.file", "file", "CSV or JSON waypoint file (implies --path "
           "waypoints)", "FILE", group="path"),
    Option("--circle-joints", "path.joints", "names", "the circle's two joints", "J1,J2",
           group="path"),
    Option("--center", "path.center", "list", "circle centre, one value per joint [rad]",
           "Q,...", group="path"),
    Option("--radius", "path.radius", "float", "circle radius r0 [rad]", "R", group="path"),
    Option("--speed", "path.speed", "float", "circle speed v0 [rad per unit of s]", "V0",
           group="path"),
    Option("--start", "path.start", "list", "point-to-point start [rad]", "Q,...",
           group="path"),
    Option("--goal", "path.goal", "list", "point-to-point goal [rad]", "Q,...",
           group="path"),
    Option("--s-end", "path.s_end", "float", "s_f of a finite path (default s0 + 1)", "SF",
           group="path"),
    Option("--timing", "timing.kind", "str", "timing law (default paper on a circle, else "
           "rest-to-rest)", "KIND", tuple(TIMING_KINDS), group="timing"),
    Option("--s0", "timing.s_start", "float", "s0 > 0 (6)", "S0", group="timing",
           show_default=True),
    Option("--ramp-time", "timing.ramp_time", "float", "ramp time T of (39) [s]", "T",
           group="timing"),
    Option("--path-speed", "timing.speed", "float", "final path speed [1/s] (paper, "
           "constant)", "SDOT", group="timing"),
    Option("--move-time", "timing.move_time", "float", "rest-to-rest duration [s]", "T",
           group="timing"),
    Option("--duration", "run.duration", "float", "run length [s]", "S", group="run",
           show_default=True),
    Option("--rate", "run.rate", "float", "control rate [Hz]", "HZ", group="run",
           show_default=True),
    Option("--substeps", "run.substeps", "int", "plant steps per control period", "N",
           group="run", show_default=True),
    Option("--adapt", "run.adapt", "flag", "identify the plant online and update every "
           "controller's model from it (docs/method.md)", group="run"),
    Option("--observer", "run.observer", "flag", "every controller reads the measurement "
           "through a state observer on its own model that predicts across the delay "
           "(docs/method.md)", group="run"),
    Option("--observer-bandwidth", "run.observer_bandwidth", "float", "the observer's "
           "bandwidth [Hz], below rate / 2", "HZ", group="run", show_default=True,
           unset=DEFAULT_BANDWIDTH),
    Option("--observer-delay", "run.observer_delay", "int", "measurement delay the "
           "observer predicts across [control periods] (default the sensing chain's)", "N",
           group="run"),
    Option("--no-velocity-limits", "run.velocity_limits", "off", "do not keep joint speeds "
           "within the velocity limits (by default time-scaling, lookahead and toppra do; "
           "docs/simulation.md)", group="run"),
    Option("--metrics-window", "run.metrics_window", "float", "error metrics over the last "
           "S seconds (0: whole run)", "S", group="run", show_default=True),
    Option("--kp", "gains.kp", "gain", "Kp [1/s²] (41), one value or one per joint", "KP",
           group="gains", show_default=True),
    Option("--kv", "gains.kv", "gain", "Kv [1/s] (42)", "KV", group="gains",
           show_default=True),
    Option("--kpc", "gains.kpc", "float", "k_pc [1/s²] of (24)", "K", group="gains",
           show_default=True),
    Option("--kvc", "gains.kvc", "float", "k_vc [1/s] of (24), default 2 sqrt(k_pc)", "K",
           group="gains"),
    Option("--kr", "gains.kr", "float", "k_r [1/s] of (25), default k_pc / 2", "K",
           group="gains"),
    Option("--toppra-margin", "gains.margin", "float", "fraction of the limits the toppra "
           "baseline plans for, in (0, 1]", "M", group="gains", show_default=True),
    Option("--lookahead-margin", "gains.lookahead_margin", "float", "fraction of the limits "
           "the lookahead controller's viable set keeps, in (0, 1]", "M", group="gains",
           show_default=True),
    Option("--lookahead-points", "gains.lookahead_points", "int", "grid points of the "
           "lookahead controller's viable set", "N", group="gains", show_default=True),
    Option("--plant-mass-scale", "model_error.mass_scale", "float", "plant masses and "
           "inertias = estimate x this", "X", group="model error", show_default=True),
    Option("--payload-mass", "model_error.payload_mass", "float", "unmodelled payload [kg]",
           "KG", group="model error", show_default=True),
    Option("--payload-frame", "model_error.payload_frame", "str", "frame carrying it "
           "(default the tool frame)", "FRAME", group="model error"),
    Option("--payload-offset", "model_error.payload_offset", "list", "its position in "
           "that frame [m]", "X,Y,Z", group="model error"),
    Option("--friction-scale", "model_error.friction_scale", "float", "estimated friction "
           "= plant's x this (0: left out)", "X", group="model error",
           show_default=True),
    Option("--plant-urdf", "model_error.plant_urdf", "file", "a second URDF as the true "
           "plant", "FILE", group="model error"),
    Option("--plant-armature", "model_error.plant_armature", "joints", "the plant's armature "
           "[kg·m²] for all joints, or JOINT=VALUE (repeatable), instead of the estimate's "
           "or the MJCF's", "[J=]A", group="model error"),
    Option("--armature-scale", "model_error.armature_scale", "float", "plant armature = "
           "estimate's (or --plant-armature, or the MJCF's) x this", "X",
           group="model error", show_default=True),
    Option("--plant-engine", "model_error.plant_engine", "str", "what integrates the plant: "
           "pinocchio (ABA) or mujoco (the plant's URDF compiled by MuJoCo; tsctl[mujoco])",
           "ENGINE", ("pinocchio", "mujoco"), group="model error", show_default=True),
    Option("--plant-mjcf", "model_error.plant_mjcf", "file", "an MJCF file as the true plant "
           "(MuJoCo; docs/plants.md)", "FILE", group="model error"),
    Option("--plant-joint", "model_error.plant_joints", "map", "JOINT=PLANT_JOINT: the MJCF "
           "joint of an estimate joint whose name does not match (repeatable)", "J=PJ",
           group="model error"),
    Option("--plant-actuators", "model_error.plant_actuators", "str", "required: every "
           "controlled joint of the MJCF needs an actuator or actuatorfrcrange; optional: "
           "one without has tsctl's limits only", "RULE", ("required", "optional"),
           group="model error"),
)

SENSING_OPTIONS: tuple[Option, ...] = (
    Option("--sensing", "sensing.preset", "str", "measurement chain: ideal (none) or "
           "realistic (the robot's encoders, one period of delay, 50 Hz filter, 14-bit D/A)",
           "PRESET", ("ideal", "realistic"), group="sensing"),
    Option("--encoder-counts", "sensing.encoder_counts", "gain", "encoder counts per "
           "revolution, quadrature included; one value or one per joint", "N",
           group="sensing"),
    Option("--velocity-estimator", "sensing.velocity", "str", "velocity from the counts "
           "(default difference)", "KIND", ("difference", "observer"), group="sensing"),
    Option("--velocity-cutoff", "sensing.cutoff", "float", "low-pass cut-off (or observer "
           "bandwidth) [Hz], below rate / 2", "HZ", group="sensing"),
    Option("--filter-order", "sensing.filter_order", "int", "first-order stages of the "
           "low-pass, 1 or 2", "N", group="sensing"),
    Option("--position-noise", "sensing.noise", "float", "position noise, standard "
           "deviation [rad]", "RAD", group="sensing"),
    Option("--noise-seed", "sensing.seed", "int", "seed of the position noise", "N",
           group="sensing"),
    Option("--delay", "sensing.delay", "float", "measurement delay, whole control periods",
           "N", group="sensing"),
    Option("--dac-bits", "sensing.dac_bits", "int", "D/A resolution of the command [bits]",
           "B", group="sensing"),
    Option("--dac-range", "sensing.dac_range", "gain", "D/A range +-R [command unit] "
           "(default u_max)", "R", group="sensing"),
    Option("--actuator-lag", "sensing.lag", "float", "first-order actuator time constant "
           "[s]", "S", group="sensing"),
)
HARDWARE_OPTIONS: tuple[Option, ...] = (
    Option("--robot-host", "hardware.host", "str", "drive the arm at this address through "
           "libfranka instead of simulating (tsctl[franka]; docs/hardware.md)", "HOST",
           group="robot run"),
    Option("--arm", "hardware.arm", "str", "the arm whose limits are checked (default the "
           "robot preset's)", "ARM", ("fr3", "panda"), group="robot run"),
    Option("--gravity", "hardware.gravity", "str", "gravity taken out of the command: the "
           "robot's model or the controllers' estimate (default robot)", "SOURCE",
           ("robot", "estimate"), group="robot run"),
    Option("--realtime", "hardware.realtime", "str", "libfranka's real-time kernel check "
           "(default enforce; ignore for a simulator)", "MODE", ("enforce", "ignore"),
           group="robot run"),
    Option("--start-tolerance", "hardware.start_tolerance", "float", "largest distance "
           "from the path's start at which a run starts [rad]", "RAD", group="robot run",
           show_default=True, unset=HardwareSpec.start_tolerance),
    Option("--approach", "hardware.approach", "flag", "move the arm slowly to the path's "
           "start first (else a run away from it is refused)", group="robot run"),
    Option("--stop-time", "hardware.stop_time", "float", "a stop brings the path speed to "
           "0 within this time [s]", "S", group="robot run", show_default=True,
           unset=HardwareSpec.stop_time),
    Option("--missed-limit", "hardware.missed_limit", "int", "missed periods within one "
           "second that stop the run on its path", "N", group="robot run",
           show_default=True, unset=HardwareSpec.missed_limit),
)
OPTIONS = OPTIONS + SENSING_OPTIONS + HARDWARE_OPTIONS

LABELS: dict[str, str] = {o.key: o.flag for o in OPTIONS}


def help_text(option: Option) -> str:
    """``option.help``, ending with the default scenario's value where ``show_default``.

    The values come from :meth:`Scenario.paper` (what ``tsctl run`` runs without a
    scenario file), or, for a key it leaves unset, from the constant in
    ``option.unset``, so no default is written twice.
    """
    if not option.show_default:
        return option.help
    value: Any = Scenario.paper().to_dict()
    for part in option.key.split("."):
        value = value.get(part) if isinstance(value, Mapping) else None
    if value is None:
        value = option.unset
    if value is None:
        return option.help
    if isinstance(value, float):
        value = f"{value:g}"
    return f"{option.help} (default {value})"
_ROBOT_DEPENDENT = {"robot": ("torque_limits", "command_gain", "command_limits",
                              "velocity_limits", "armature", "torque_rate_limit"),
                    "gains": ("kp", "kv"),  # the paper's arm's: another robot gets its own
                    "model_error": ("payload_frame", "plant_urdf", "plant_armature",
                                    "plant_mjcf", "plant_joints", "plant_actuators")}


def parse_value(option: Option, raw: Any) -> Any:
    """Parse the scenario value of a command-line string (or list of strings, for ``joints``)."""
    flag = option.flag
    if option.kind == "joints":
        return _per_joint(flag, raw)
    if option.kind == "map":
        return _name_map(flag, raw)
    if option.kind in ("flag", "off"):
        return bool(raw)
    try:
        if option.kind == "float":
            return float(raw)
        if option.kind == "int":
            return int(raw)
        if option.kind == "file":
            return os.path.abspath(Path(raw).expanduser())  # as given, links not resolved
        if option.kind == "list":
            return [float(x) for x in raw.split(",")]
        if option.kind == "names":
            return [x.strip() for x in raw.split(",") if x.strip()]
        if option.kind == "gain":
            values = [float(x) for x in raw.split(",")]
            return values[0] if len(values) == 1 else values
    except ValueError:
        form = _FORMS.get(option.kind, option.kind)
        raise ConfigError(f"{flag}: cannot read {raw!r} as {form}") from None
    return raw


_FORMS = {"float": "a number", "int": "an integer",
          "list": "comma-separated numbers (Q1,Q2,...)",
          "gain": "a number, or comma-separated numbers (one per joint)"}


def _per_joint(flag: str, items: Sequence[str]) -> float | dict[str, float]:
    form = f"give VALUE for all joints, or JOINT=VALUE (e.g. {flag} joint1=2.5)"
    if len(items) == 1 and "=" not in items[0]:
        return _number(flag, items[0], form)
    table: dict[str, float] = {}
    for item in items:
        joint, sep, value = item.partition("=")
        if not sep or not joint.strip():
            raise ConfigError(f"{flag}: cannot read {item!r}; {form}")
        table[joint.strip()] = _number(f"{flag} {joint.strip()}", value, form)
    return table


def _name_map(flag: str, items: Sequence[str]) -> dict[str, str]:
    """Repeated ``NAME=OTHER`` values as a table."""
    table: dict[str, str] = {}
    for item in items:
        name, sep, other = (x.strip() for x in item.partition("="))
        if not (sep and name and other):
            raise ConfigError(f"{flag}: cannot read {item!r}; give JOINT=PLANT_JOINT (e.g. "
                              f"{flag} joint1=robot0_joint1)")
        table[name] = other
    return table


def _number(what: str, text: str, form: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"{what}: cannot read {text!r} as a number; {form}") from None


def drop_dependents(data: dict[str, Any], new: dict[str, Any]) -> None:
    """Drop from ``data`` the values that the overrides ``new`` leave without meaning.

    :func:`apply_overrides`'s rules, on a scenario in the TOML layout (``data``, changed in
    place) before the overrides are set: a new robot or joint set drops the values chosen
    for the old one (the path's joints, centre, ...), a new path kind the path's values, a
    new timing law the old law's values; ``new`` is normalised alike (``path.file``
    implying waypoints). A sweep's runs take the same rules
    (:func:`tsctl.sweep.expand`), so a run is the scenario ``tsctl run`` would build.

    Parameters
    ----------
    data:
        The scenario as :meth:`Scenario.to_dict` gives it.
    new:
        Dotted key -> new value, as :func:`apply_overrides` takes them.
    """
    spec = new.get("robot.spec")
    robot_changed = spec is not None and spec != data["robot"].get("spec")
    joints_changed = "robot.joints" in new and new["robot.joints"] != data["robot"].get(
        "joints")
    if robot_changed or joints_changed:
        for section, keys in _ROBOT_DEPENDENT.items():
            for key in keys:
                data[section].pop(key, None)
        data["path"] = {"kind": data["path"]["kind"]}
        if robot_changed:
            data["robot"].pop("joints", None)
    if "model_error.plant_mjcf" in new and "model_error.plant_engine" not in new:
        data["model_error"].pop("plant_engine", None)  # an MJCF implies MuJoCo
    if "path.file" in new and "path.kind" not in new:
        new["path.kind"] = "waypoints"
    old_kind = data["path"]["kind"]
    old_law = data["timing"].get("kind") or default_timing(old_kind)
    kind = new.get("path.kind", old_kind)
    kind_changed = kind != old_kind
    if kind_changed:
        data["path"] = {}
        new.setdefault("timing.kind", None)
    if robot_changed or kind_changed:
        data["name"] = f"{Path(str(data['robot']['spec'] if spec is None else spec)).stem}-{kind}"
    timing_kind = new["timing.kind"] if "timing.kind" in new else data["timing"].get("kind")
    if (timing_kind or default_timing(kind)) != old_law:  # the law changes: drop its values
        data["timing"] = {k: v for k, v in data["timing"].items() if k == "s_start"}
    if "timing.kind" in new and new["timing.kind"] is None:
        del new["timing.kind"]
        data["timing"].pop("kind", None)
    if "path.file" in new:
        data["path"].pop("points", None)


def apply_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """``scenario`` with the scenario keys in ``overrides`` set, validated anew.

    A new robot or joint set drops the values chosen for the old one, a new path kind
    the path's values, a new timing law the old law's values.

    Parameters
    ----------
    scenario:
        The scenario to change (not changed itself).
    overrides:
        Dotted key (``"gains.kp"``, ``"run.duration"``; a top-level key without a dot)
        -> new value, as the TOML file would give it.
    """
    data = scenario.to_dict()
    new = dict(overrides)
    spec = new.get("robot.spec")
    if isinstance(spec, str) and (spec.endswith(".urdf") or "/" in spec):
        new["robot.spec"] = os.path.abspath(Path(spec).expanduser())
    drop_dependents(data, new)
    for key, value in new.items():
        section, _, name = key.rpartition(".")
        (data.setdefault(section, {}) if section else data)[name or key] = value
    return from_dict(data, base_dir=scenario.base_dir, labels=LABELS)
