"""Robot sidecar files: what a URDF cannot hold (command gain K, asymmetric friction).

A sidecar is a TOML file named ``<urdf stem>.tsctl.toml`` beside the URDF, found
automatically, or passed to :func:`tsctl.load_robot` as ``sidecar=``::

    [robot]
    name = "citedi_2dof"
    description = "..."
    command_unit = "V"                      # unit of u, for tables and plots
    controlled_joints = ["joint1", "joint2"]
    initial_configuration = [1.0, 0.0]      # q(0) of the controlled joints [rad]
    tool_frame = "tool"                     # frame whose trace is drawn

    [joints.joint1]
    command_gain = 0.3        # k_i [N·m per command unit], tau = K u (27)
    command_limit = 2.0       # u_max [command unit] (40); else effort / k_i
    torque_limit = 0.6        # tau_max [N·m]; overrides <limit effort>
    viscous = 0.002           # F_v [N·m·s/rad]; overrides <dynamics damping>
    coulomb_positive = 0.017  # f_c while qdot >= 0 [N·m]; overrides <dynamics friction>
    coulomb_negative = 0.002  # |f_c| while qdot < 0 [N·m]
    velocity_limit = 3.0      # v_max [rad/s or m/s]; overrides <limit velocity>
    encoder_counts = 2000     # counts per revolution, quadrature included (sensing)
    armature = 0.1            # rotor inertia through the gearbox [kg·m² or kg]: M + diag
    torque_rate_limit = 1000  # |dtau/dt| max [N·m/s] (a Franka arm's); default none

Every key is optional.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..inputs import parse_toml

JOINT_KEYS = frozenset(
    {
        "command_gain",
        "command_limit",
        "torque_limit",
        "viscous",
        "coulomb_positive",
        "coulomb_negative",
        "velocity_limit",
        "encoder_counts",
        "armature",
        "torque_rate_limit",
    }
)
ROBOT_KEYS = frozenset(
    {"name", "description", "command_unit", "controlled_joints", "initial_configuration",
     "tool_frame"}
)


@dataclass(frozen=True)
class Sidecar:
    """The parsed content of a sidecar file."""

    path: Path | None = None
    robot: dict[str, Any] = field(default_factory=dict)
    joints: dict[str, dict[str, float]] = field(default_factory=dict)


def sidecar_path_for(urdf: Path) -> Path:
    """Where the sidecar of ``urdf`` is looked for."""
    return urdf.with_name(urdf.name.removesuffix(".urdf") + ".tsctl.toml")


POSITIVE = frozenset({"command_gain", "command_limit", "torque_limit", "velocity_limit",
                      "torque_rate_limit"})
"""Joint keys that must be > 0 (a limit or gain of 0 would forbid every motion); the
others >= 0 (friction, and encoder counts 0 for none)."""
TEXT_KEYS = ("name", "description", "command_unit", "tool_frame")


def read_sidecar(path: Path) -> Sidecar:
    """Parse and validate a sidecar file; every bad value is a one-line ConfigError.

    The message names the file and the key (``joints.joint1.command_gain``).
    """
    raw = parse_toml(path, "sidecar file", usage=True)
    unknown = set(raw) - {"robot", "joints"}
    if unknown:
        raise ConfigError(f"sidecar {path}: unknown section(s) {sorted(unknown)}")
    robot = _table(path, "robot", raw.get("robot", {}))
    bad = set(robot) - ROBOT_KEYS
    if bad:
        raise ConfigError(f"sidecar {path}: unknown [robot] key(s) {sorted(bad)}")
    _check_robot(path, robot)
    joints: dict[str, dict[str, float]] = {}
    for joint, entries in _table(path, "joints", raw.get("joints", {})).items():
        entries = _table(path, f"joints.{joint}", entries)
        bad = set(entries) - JOINT_KEYS
        if bad:
            raise ConfigError(
                f"sidecar {path}: unknown key(s) {sorted(bad)} for joint '{joint}'; "
                f"valid keys: {', '.join(sorted(JOINT_KEYS))}"
            )
        for key, value in entries.items():
            positive = key in POSITIVE
            if not _number(value) or not math.isfinite(value) or value < 0 or (
                    positive and value == 0):
                raise ConfigError(
                    f"sidecar {path}: joints.{joint}.{key} must be a finite number "
                    f"{'> 0' if positive else '>= 0'}, got {value!r}"
                )
        joints[joint] = {k: float(v) for k, v in entries.items()}
    return Sidecar(path=path, robot=robot, joints=joints)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _table(path: Path, name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"sidecar {path}: [{name}] must be a table, got {value!r}")
    return dict(value)


def _check_robot(path: Path, robot: dict[str, Any]) -> None:
    """The [robot] values: texts, a list of joint names, a list of finite numbers."""
    for key in TEXT_KEYS:
        if key in robot and not (isinstance(robot[key], str) and
                                 (robot[key] or key == "description")):
            raise ConfigError(f"sidecar {path}: robot.{key} must be a non-empty string, got "
                              f"{robot[key]!r}")
    names = robot.get("controlled_joints")
    if names is not None and not (isinstance(names, list) and names and all(
            isinstance(n, str) and n for n in names) and len(set(names)) == len(names)):
        raise ConfigError(f"sidecar {path}: robot.controlled_joints must be a list of "
                          f"distinct joint names, got {names!r}")
    q = robot.get("initial_configuration")
    if q is not None and not (isinstance(q, list) and all(
            _number(x) and math.isfinite(x) for x in q)):
        raise ConfigError(f"sidecar {path}: robot.initial_configuration must be a list of "
                          f"finite numbers [rad or m], got {q!r}")
