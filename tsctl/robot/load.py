"""Loading a robot: :func:`load_robot` turns a URDF path or a robot name into a :class:`Robot`.

The model keeps only the controlled joints; the others are locked at a given
configuration (``pinocchio.buildReducedModel``). Limits, the command gain and friction
come from the arguments, else the robot's sidecar (:mod:`.sidecar`), else the URDF.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, JointError, RobotNotFound, URDFError
from ..inputs import read_bytes
from . import erd
from .friction import Friction
from .inertia import check_inertias
from .limits import check_joint_ranges
from .presets import PRESET_NAMES, find_preset
from .robot import CONTINUOUS_JOINTS, SIMPLE_JOINTS, Robot
from .sidecar import Sidecar, read_sidecar, sidecar_path_for
from .units import joint_kinds, label
from .urdf import build_urdf

log = logging.getLogger(__name__)


def shipped_robot_dir() -> Path:
    """The folder holding the URDFs shipped with tsctl (``tsctl/robot/shipped/``)."""
    return Path(str(resources.files("tsctl.robot.shipped")))


def known_robot_names() -> list[str]:
    """Presets plus every example-robot-data model name, sorted."""
    return sorted(set(PRESET_NAMES) | set(erd.robots()))


def _as_map(value: Mapping[str, float] | float | None, joints: Sequence[str], what: str,
            minimum: float | None = None) -> dict[str, float]:
    """Per-joint overrides from a mapping or one value for all joints.

    Each value must be > 0, or >= ``minimum`` where one is given.
    """
    if value is None:
        return {}
    if isinstance(value, Mapping):
        unknown = [j for j in value if j not in joints]
        if unknown:
            raise JointError(unknown[0], f"{what}: '{unknown[0]}' is not a controlled joint.",
                             joints)
        items = dict(value)
    else:
        items = {j: value for j in joints}
    for joint, v in items.items():
        number = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not number or (v < minimum if minimum is not None else v <= 0):
            bound = "> 0" if minimum is None else f">= {minimum:g}"
            raise ConfigError(f"{what} of joint '{joint}' must be a finite number {bound}, "
                              f"got {v!r}")
    return {j: float(v) for j, v in items.items()}


def _source(spec: str | os.PathLike[str]) -> tuple[str, Path | None, str | None]:
    """Resolve ``spec`` to (name, URDF path or None, example-robot-data name or None)."""
    text = os.fspath(spec)
    path = Path(text).expanduser()
    if path.suffix == ".toml":
        raise ConfigError(f"robot {text!r} is a TOML file, not a robot: give a preset, an "
                          "example-robot-data name or FILE.urdf (a scenario file runs with "
                          "'tsctl run FILE.toml'; a sidecar goes beside its URDF)")
    if path.suffix == ".urdf" or os.sep in text or path.is_file():
        read_bytes(path, "URDF file")  # missing or a folder: a usage error (exit code 2)
        return path.stem, path, None
    preset = find_preset(text)
    source = preset.source if preset else text
    if source.startswith("tsctl:"):
        return text, shipped_robot_dir() / source.removeprefix("tsctl:"), None
    if source in erd.robots():
        return text, None, source
    raise RobotNotFound(text, known_robot_names())


def load_robot(
    spec: str | os.PathLike[str],
    *,
    joints: Sequence[str] | None = None,
    locked: Mapping[str, float] | None = None,
    torque_limits: Mapping[str, float] | float | None = None,
    command_gain: Mapping[str, float] | float | None = None,
    command_limits: Mapping[str, float] | float | None = None,
    friction: Friction | None = None,
    sidecar: str | os.PathLike[str] | None = None,
    q_initial: Sequence[float] | np.ndarray | None = None,
    command_unit: str | None = None,
    velocity_limits: Mapping[str, float] | float | None = None,
    armature: Mapping[str, float] | float | None = None,
    torque_rate_limits: Mapping[str, float] | float | None = None,
) -> Robot:
    """Load a fixed-base arm from a URDF file or a robot name.

    Parameters
    ----------
    spec:
        Path to a ``.urdf`` file, a preset (``tsctl robots``) or any
        example-robot-data model name.
    joints:
        Controlled joints; the others are locked. Default: the preset's, the
        sidecar's, else every movable joint.
    locked:
        Values [rad or m] of locked joints; default: the model's reference posture.
    torque_limits:
        :math:`\\tau^{max}` [N·m] per joint (mapping) or for all; overrides
        ``<limit effort>``.
    command_gain:
        :math:`K` per joint or for all (27); default 1, so that ``u`` is a torque.
    command_limits:
        :math:`u^{max}` [command unit]; default :math:`\\tau^{max}/K`.
    friction:
        Friction of the model; default from the sidecar and URDF ``<dynamics>``.
    sidecar:
        A sidecar TOML file (see :mod:`tsctl.sidecar`); default
        ``<urdf stem>.tsctl.toml`` beside the URDF, if present.
    q_initial:
        Default initial configuration of the controlled joints.
    command_unit:
        Unit of ``u`` for display.
    velocity_limits:
        :math:`v^{max}` [rad/s or m/s] per joint (mapping) or for all; overrides the
        sidecar's ``velocity_limit`` and URDF ``<limit velocity>``.
    armature:
        Armature [kg·m² or kg] per joint (mapping) or for all, each >= 0: the rotor
        inertia reflected through the gearbox, which no URDF holds; overrides the
        sidecar's ``armature`` (default 0). Set into ``model.armature``, so that
        :math:`M(q) + \\mathrm{diag}(a)` is the mass matrix of every algorithm.
    torque_rate_limits:
        :math:`|\\dot\\tau|^{max}` [N·m/s] per joint (mapping) or for all; overrides the
        sidecar's ``torque_rate_limit``. Default: the sidecar's, else none
        (:attr:`Robot.torque_rate_limit`).

    Raises
    ------
    RobotNotFound, URDFError, JointError, ConfigError
    """
    src = _load_source(spec)
    side = _find_sidecar(spec, sidecar, src.urdf)
    name = side.robot.get("name", src.name)
    movable = _movable_joints(src.model, src.urdf or name)
    check_joint_ranges(src.model, src.urdf or name)  # every source, not only URDF files
    wanted, posture = _controlled_joints(spec, joints, side, movable, name)
    _check_posture(src.model, posture, side)
    lock_names = [j for j in movable if j not in wanted]
    q_full = _locked_posture(src, {**posture, **_check_locked(locked, lock_names)})
    model, visual = _reduce(src.model, src.visual, lock_names, q_full)
    names = tuple(model.names[i] for i in range(1, model.njoints))
    gain, u_max = _command_limits(model, names, side, torque_limits, command_gain,
                                  command_limits)
    counts = _joint_speed_and_counts(model, names, side, velocity_limits)
    model.armature = _armature(names, side, armature)
    q0 = _initial_configuration(src.model, q_full, names, q_initial)
    if visual is None and src.visual_error:
        log.warning("no visual geometry for %s: %s", name, src.visual_error)
    robot = Robot(
        name=name,
        model=model,
        visual_model=visual,
        joint_names=names,
        command_gain=gain,
        command_limit=u_max,
        friction=friction or _friction(model, names, side),
        q_initial=q0,
        command_unit=command_unit or side.robot.get(
            "command_unit",  # K = 1: u is the joint effort, N·m or N (prismatic)
            label(joint_kinds(model), "effort") if np.all(gain == 1) else "command"),
        tool_frame=side.robot.get("tool_frame", ""),
        urdf_path=src.urdf,
        package_dirs=src.dirs,
        visual_error=src.visual_error,
        spec=os.fspath(spec),
        encoder_counts=counts,
        locked_joints=_locked_values(src.model, lock_names, q_full),
        torque_rate_limit=_torque_rate_limit(names, side, torque_rate_limits),
    )
    check_inertias(model, robot.pin_q(robot.q_initial), src.urdf or name)  # M(q) regular
    return robot


@dataclass(frozen=True)
class _Source:
    """The full model of a robot as its source gives it, before joints are locked."""

    name: str
    urdf: Path | None
    model: pin.Model
    visual: pin.GeometryModel | None
    visual_error: str | None
    q_ref: np.ndarray | None  # the source's reference posture (example-robot-data's q0)
    dirs: tuple[str, ...]  # package folders of its meshes


def _load_source(spec: str | os.PathLike[str]) -> _Source:
    """Build the full model of a URDF file, a preset or an example-robot-data name."""
    name, urdf, erd_name = _source(spec)
    if erd_name is None:
        assert urdf is not None
        model, visual, visual_error, dirs = build_urdf(urdf)
        return _Source(name, urdf, model, visual, visual_error, None, dirs)
    loader = erd.load(erd_name)  # the model of that name, fixed base, or URDFError
    return _Source(name, Path(loader.df_path), loader.robot.model, loader.robot.visual_model,
                   None, np.array(loader.robot.q0, dtype=float),
                   (str(Path(loader.model_path).parent.parent),))


def _find_sidecar(spec: str | os.PathLike[str], sidecar: str | os.PathLike[str] | None,
                  urdf: Path | None) -> Sidecar:
    """The sidecar given, else the preset's shipped one, else ``<stem>.tsctl.toml``, else none."""
    preset_side = getattr(find_preset(os.fspath(spec)), "sidecar", None)
    if sidecar is None and preset_side:  # a shipped correction of the preset's URDF
        sidecar = shipped_robot_dir() / preset_side.removeprefix("tsctl:")
    side = read_sidecar(Path(sidecar)) if sidecar else None
    if side is None and urdf is not None and sidecar_path_for(urdf).is_file():
        side = read_sidecar(sidecar_path_for(urdf))
    return side or Sidecar()


def _movable_joints(full: pin.Model, what: object) -> list[str]:
    """Names of the model's joints, refusing a floating base or an unsupported joint."""
    movable = []
    for i in range(1, full.njoints):
        kind = full.joints[i].shortname().removeprefix("JointModel")
        jname = full.names[i]
        if kind == "FreeFlyer" or kind == "Planar" or kind == "Spherical":
            raise URDFError(f"joint '{jname}' is {kind}: tsctl controls fixed-base serial arms "
                            "with revolute, prismatic or continuous joints only")
        if kind not in SIMPLE_JOINTS | CONTINUOUS_JOINTS:
            raise JointError(jname, f"joint '{jname}' has unsupported type {kind}")
        movable.append(jname)
    if not movable:
        raise URDFError(f"{what} has no movable joint")
    return movable


def _controlled_joints(spec: str | os.PathLike[str], joints: Sequence[str] | None,
                       side: Sidecar, movable: list[str], name: str
                       ) -> tuple[Sequence[str], dict[str, float]]:
    """The controlled joints (argument, sidecar, preset, else all) and the sidecar posture."""
    unknown = [j for j in side.joints if j not in movable]
    if unknown:
        raise JointError(unknown[0], f"sidecar {side.path}: [joints.{unknown[0]}] is not a "
                         f"movable joint of {name}.", movable)
    side_joints = list(side.robot.get("controlled_joints") or movable)
    side_q = side.robot.get("initial_configuration")
    if side_q is not None and len(side_q) != len(side_joints):
        raise ConfigError(f"sidecar {side.path}: initial_configuration has {len(side_q)} values "
                          f"for {len(side_joints)} joints ({', '.join(side_joints)})")
    posture = dict(zip(side_joints, side_q, strict=True)) if side_q is not None else {}
    preset = find_preset(os.fspath(spec))
    wanted = joints or side.robot.get("controlled_joints") or (
        preset.controlled_joints if preset else None) or movable
    for jname in wanted:
        if jname not in movable:
            raise JointError(jname, f"'{jname}' is not a movable joint of {name}.", movable)
    if len(set(wanted)) != len(wanted):
        raise ConfigError(f"controlled joints repeat a name: {list(wanted)}")
    return wanted, posture


def _check_posture(full: pin.Model, posture: Mapping[str, float], side: Sidecar) -> None:
    """The sidecar's initial configuration must lie in each joint's position range."""
    for jname, value in posture.items():
        joint = full.joints[full.getJointId(jname)]
        if joint.nq != 1:
            continue  # a continuous joint: any angle
        low = float(full.lowerPositionLimit[joint.idx_q])
        high = float(full.upperPositionLimit[joint.idx_q])
        if not low - 1e-9 <= value <= high + 1e-9:
            raise ConfigError(f"sidecar {side.path}: initial_configuration of joint '{jname}' "
                              f"is {value:g}, outside its range [{low:g}, {high:g}]; fix the "
                              "sidecar")


def _check_locked(locked: Mapping[str, float] | None, lock_names: list[str]
                  ) -> dict[str, float]:
    """The values given for locked joints, each checked to name a non-controlled joint."""
    locked = dict(locked or {})
    for jname in locked:
        if jname not in lock_names:
            raise JointError(jname, f"locked joint '{jname}' is not a non-controlled joint.",
                             lock_names)
    return locked


def _locked_posture(src: _Source, values: Mapping[str, float]) -> np.ndarray:
    """Configuration of the full model: the source's posture with ``values`` [rad or m] set."""
    q_full = np.array(src.q_ref if src.q_ref is not None else pin.neutral(src.model),
                      dtype=float)
    for jname, value in values.items():  # sidecar posture, then overrides
        joint = src.model.joints[src.model.getJointId(jname)]
        if joint.nq == 2:
            q_full[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q_full[joint.idx_q] = value
    return q_full


def _reduce(full: pin.Model, visual: pin.GeometryModel | None, lock_names: list[str],
            q_full: np.ndarray) -> tuple[pin.Model, pin.GeometryModel | None]:
    """The model (and visual model) with ``lock_names`` locked at ``q_full``."""
    lock_ids = [full.getJointId(j) for j in lock_names]
    if not lock_ids:
        return full, visual
    if visual is not None:
        return pin.buildReducedModel(full, visual, lock_ids, q_full)
    return pin.buildReducedModel(full, lock_ids, q_full), None


def _command_limits(model: pin.Model, names: Sequence[str], side: Sidecar,
                    torque_limits: Mapping[str, float] | float | None,
                    command_gain: Mapping[str, float] | float | None,
                    command_limits: Mapping[str, float] | float | None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:math:`K` (27) and :math:`u^{max}` (40): argument, else sidecar, else URDF."""
    tau_override = _as_map(torque_limits, names, "torque limit")
    k_override = _as_map(command_gain, names, "command gain")
    u_override = _as_map(command_limits, names, "command limit")
    gain = np.ones(len(names))
    u_max = np.empty(len(names))
    for i, jname in enumerate(names):
        entry = side.joints.get(jname, {})
        gain[i] = k_override.get(jname, entry.get("command_gain", 1.0))
        tau = tau_override.get(jname, entry.get("torque_limit", float(model.effortLimit[i])))
        u = u_override.get(jname, entry.get("command_limit"))
        if u is None:
            if not (math.isfinite(tau) and tau > 0):
                raise JointError(
                    jname,
                    f"joint '{jname}' has no usable effort limit (URDF <limit effort> is "
                    f"{tau:g}); give one with torque_limits={{'{jname}': VALUE}} "
                    f"or --torque-limit {jname}=VALUE",
                )
            u = tau / gain[i]
        u_max[i] = u
    return gain, u_max


def _friction(model: pin.Model, names: Sequence[str], side: Sidecar) -> Friction:
    """Viscous and Coulomb friction: the sidecar's, else URDF ``<dynamics>``."""
    visc = np.array(model.damping, dtype=float)
    f_pos = np.array(model.friction, dtype=float)
    f_neg = f_pos.copy()
    for i, jname in enumerate(names):
        entry = side.joints.get(jname, {})
        visc[i] = entry.get("viscous", visc[i])
        f_pos[i] = entry.get("coulomb_positive", f_pos[i])
        f_neg[i] = entry.get("coulomb_negative", entry.get("coulomb_positive", f_neg[i]))
    return Friction(visc, f_pos, f_neg)


def _armature(names: Sequence[str], side: Sidecar,
              armature: Mapping[str, float] | float | None) -> np.ndarray:
    """Armature per joint [kg·m² or kg]: the argument, else the sidecar's, else 0."""
    given = _as_map(armature, names, "armature", minimum=0.0)
    return np.array([given.get(j, side.joints.get(j, {}).get("armature", 0.0))
                     for j in names], dtype=float)


def _locked_values(full: pin.Model, lock_names: Sequence[str], q_full: np.ndarray
                   ) -> tuple[tuple[str, float], ...]:
    """The locked joints and their values [rad or m] (continuous: the angle)."""
    out = []
    for jname in lock_names:
        joint = full.joints[full.getJointId(jname)]
        value = (math.atan2(q_full[joint.idx_q + 1], q_full[joint.idx_q]) if joint.nq == 2
                 else q_full[joint.idx_q])
        out.append((jname, float(value)))
    return tuple(out)


def _initial_configuration(full: pin.Model, q_full: np.ndarray, names: Sequence[str],
                           q_initial: Sequence[float] | np.ndarray | None) -> np.ndarray:
    """``q_initial``, else the controlled joints' values in ``q_full`` (continuous: angles)."""
    if q_initial is None:
        idx = [full.joints[full.getJointId(j)] for j in names]
        q_initial = [
            math.atan2(q_full[j.idx_q + 1], q_full[j.idx_q]) if j.nq == 2 else q_full[j.idx_q]
            for j in idx
        ]
    if len(q_initial) != len(names):
        raise ConfigError(f"initial configuration needs {len(names)} values, got "
                          f"{len(q_initial)}")
    return np.array(q_initial, dtype=float)


def _joint_speed_and_counts(model: pin.Model, names: Sequence[str], side: Sidecar,
                            velocity_limits: Mapping[str, float] | float | None
                            ) -> tuple[float, ...] | None:
    """Write the velocity-limit overrides into ``model``; return the encoder counts.

    ``velocity_limits`` (per joint, or one for all) wins over the sidecar's
    ``velocity_limit``, which wins over URDF ``<limit velocity>`` [rad/s or m/s].
    """
    v_override = _as_map(velocity_limits, names, "velocity limit")
    limit = np.array(model.velocityLimit, dtype=float)
    counts = np.zeros(len(names))
    for i, jname in enumerate(names):
        entry = side.joints.get(jname, {})
        value = v_override.get(jname, entry.get("velocity_limit"))
        if value is not None:
            if not value > 0:
                raise JointError(jname, f"velocity limit of joint '{jname}' must be > 0")
            limit[model.joints[i + 1].idx_v] = value
        counts[i] = entry.get("encoder_counts", 0.0)
    model.velocityLimit = limit
    return tuple(float(x) for x in counts) if np.any(counts > 0) else None


def _torque_rate_limit(names: Sequence[str], side: Sidecar,
                       torque_rate_limits: Mapping[str, float] | float | None
                       ) -> np.ndarray | None:
    """:math:`|\\dot\\tau|^{max}` [N·m/s] per joint: argument, else sidecar, else none (inf)."""
    override = _as_map(torque_rate_limits, names, "torque rate limit")
    rate = np.array([override.get(j, side.joints.get(j, {}).get("torque_rate_limit", math.inf))
                     for j in names], dtype=float)
    return rate if np.any(np.isfinite(rate)) else None
