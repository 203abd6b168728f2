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
POSITIVE_KEYS = frozenset({"torque_rate_limit"})
"""Joint keys whose value must be > 0 (the others may be 0)."""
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


def read_sidecar(path: Path) -> Sidecar:
    """Parse and validate a sidecar file."""
    raw = parse_toml(path, "sidecar file", usage=True)
    unknown = set(raw) - {"robot", "joints"}
    if unknown:
        raise ConfigError(f"sidecar {path}: unknown section(s) {sorted(unknown)}")
    robot = dict(raw.get("robot", {}))
    bad = set(robot) - ROBOT_KEYS
    if bad:
        raise ConfigError(f"sidecar {path}: unknown [robot] key(s) {sorted(bad)}")
    joints: dict[str, dict[str, float]] = {}
    for joint, entries in raw.get("joints", {}).items():
        bad = set(entries) - JOINT_KEYS
        if bad:
            raise ConfigError(
                f"sidecar {path}: unknown key(s) {sorted(bad)} for joint '{joint}'; "
                f"valid keys: {', '.join(sorted(JOINT_KEYS))}"
            )
        for key, value in entries.items():
            strict = key in POSITIVE_KEYS  # a limit of 0 would forbid every motion
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value) or value < 0 or (strict and value == 0):
                raise ConfigError(
                    f"sidecar {path}: joints.{joint}.{key} must be a finite number "
                    f"{'> 0' if strict else '>= 0'}, got {value!r}"
                )
        joints[joint] = {k: float(v) for k, v in entries.items()}
    return Sidecar(path=path, robot=robot, joints=joints)
