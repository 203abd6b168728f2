"""The shapes the viewer draws for a robot: its visual geometry, or simple shapes.

:func:`robot_parts` turns a :class:`~tsctl.robot.Robot` into a list of :class:`Part`,
each rigidly attached to one joint of ``robot.model``. It uses the robot's visual
geometry (URDF primitives and mesh files) when every mesh file resolves; otherwise it
warns (:class:`MissingMeshWarning`, naming the missing files) and draws the kinematic
chain as simple shapes: a sphere at each joint and a cylinder along each link.
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from ..exceptions import MissingMeshWarning
from ..robot import Robot

GREY = (0.75, 0.76, 0.78, 1.0)
JOINT_COLOR = (0.20, 0.20, 0.22, 1.0)


@dataclass(frozen=True)
class Part:
    """One rigid shape attached to a joint.

    Attributes
    ----------
    name:
        Unique name, used as the node name in the Meshcat scene.
    joint:
        Index of the parent joint in ``robot.model`` (0 is the fixed base).
    placement:
        (4, 4) pose of the shape in the parent joint frame [m].
    kind:
        ``"box"``, ``"cylinder"`` (along its z axis), ``"sphere"`` or ``"mesh"``.
    size:
        Box edge lengths, ``(radius, length)`` or ``(radius,)`` [m]; empty for meshes.
    mesh_path:
        Mesh file (``.dae``, ``.stl`` or ``.obj``) for ``kind == "mesh"``.
    scale:
        Mesh scale along x, y, z.
    color:
        RGBA in [0, 1]; for ``.dae`` files the file's own materials are used instead.
    """

    name: str
    joint: int
    placement: np.ndarray
    kind: str
    size: tuple[float, ...] = ()
    mesh_path: str = ""
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: tuple[float, float, float, float] = GREY


def robot_parts(robot: Robot) -> list[Part]:
    """Return the shapes that draw ``robot``: its visual geometry, else simple shapes.

    Warns with :class:`MissingMeshWarning` when the robot has no visual geometry or
    some of its mesh files are missing, naming them.
    """
    missing = missing_mesh_files(robot)
    parts = None if missing else _visual_parts(robot)
    if parts is None:
        why = f"mesh files not found: {', '.join(missing)}" if missing else (
            robot.visual_error or "no visual geometry")
        warnings.warn(f"{robot.name} is drawn with simple shapes ({why})",
                      MissingMeshWarning, stacklevel=3)
        parts = stick_parts(robot)
    return parts


def missing_mesh_files(robot: Robot) -> list[str]:
    """Mesh files referenced by the robot's visual geometry that do not resolve.

    Reads the ``<visual><mesh filename>`` entries of ``robot.urdf_path`` (all of them,
    where Pinocchio reports only the first) and checks the meshes Pinocchio loaded.
    """
    missing: list[str] = []
    if robot.urdf_path is not None and Path(robot.urdf_path).is_file():
        try:
            root = ET.parse(robot.urdf_path).getroot()
        except ET.ParseError:
            root = None
        for mesh in [] if root is None else root.iterfind(".//visual/geometry/mesh"):
            name = mesh.get("filename", "")
            if name and _resolve(name, Path(robot.urdf_path), robot.package_dirs) is None:
                missing.append(name)
    if robot.visual_model is not None:
        for obj in robot.visual_model.geometryObjects:
            path = obj.meshPath
            if _is_mesh_file(path) and not os.path.isfile(path) and path not in missing:
                missing.append(path)
    return list(dict.fromkeys(missing))


def _is_mesh_file(path: str) -> bool:
    return Path(path).suffix.lower() in {".dae", ".stl", ".obj"}


def _resolve(name: str, urdf: Path, package_dirs: tuple[str, ...]) -> Path | None:
    """Path of a URDF mesh ``filename``, or ``None`` when the file does not exist."""
    if name.startswith("file://"):
        candidates = [Path(name.removeprefix("file://"))]
    elif name.startswith("package://"):
        rel = name.removeprefix("package://")
        candidates = [Path(d) / rel for d in package_dirs]
        candidates += [Path(d) / rel.split("/", 1)[-1] for d in package_dirs]
    else:
        candidates = [Path(name) if os.path.isabs(name) else urdf.parent / name]
    return next((p for p in candidates if p.is_file()), None)


def _visual_parts(robot: Robot) -> list[Part] | None:
    """Parts from ``robot.visual_model``; ``None`` if a geometry is not drawable."""
    if robot.visual_model is None:
        return None
    import coal

    parts = []
    for obj in robot.visual_model.geometryObjects:
        geom, placement = obj.geometry, obj.placement.homogeneous
        color = tuple(float(c) for c in obj.meshColor)
        common = {"name": obj.name, "joint": int(obj.parentJoint), "placement": placement,
                  "color": color}
        if _is_mesh_file(obj.meshPath):
            scale = cast("tuple[float, float, float]", tuple(float(s) for s in obj.meshScale))
            parts.append(Part(kind="mesh", mesh_path=obj.meshPath, scale=scale, **common))
        elif isinstance(geom, coal.Box):
            parts.append(Part(kind="box", size=tuple(2.0 * geom.halfSide), **common))
        elif isinstance(geom, coal.Cylinder):
            parts.append(Part(kind="cylinder", size=(geom.radius, 2.0 * geom.halfLength),
                              **common))
        elif isinstance(geom, coal.Sphere):
            parts.append(Part(kind="sphere", size=(geom.radius,), **common))
        elif isinstance(geom, coal.Capsule):
            parts.append(Part(kind="cylinder", size=(geom.radius, 2.0 * geom.halfLength),
                              **common))
            for sign in (-1.0, 1.0):
                end = placement @ translation(np.array([0.0, 0.0, sign * geom.halfLength]))
                parts.append(Part(kind="sphere", size=(geom.radius,), **{
                    **common, "name": f"{obj.name}_cap{int(sign)}", "placement": end}))
        else:
            return None
    return parts


def stick_parts(robot: Robot) -> list[Part]:
    """Return simple shapes along the kinematic chain: joint spheres, link cylinders.

    A cylinder joins each joint to each of its child joints and the last joint to the
    tool frame; the radius is 4 % of the summed link lengths (at least 5 mm).
    """
    model = robot.model
    links: list[tuple[int, np.ndarray]] = []  # (parent joint, link end in its frame)
    for child in range(1, model.njoints):
        links.append((model.parents[child], model.jointPlacements[child].translation))
    tool = model.frames[model.getFrameId(robot.tool_frame)]
    links.append((tool.parentJoint, tool.placement.translation))
    reach = sum(float(np.linalg.norm(end)) for _, end in links)
    radius = max(0.005, 0.04 * reach)
    parts = [Part(f"joint{j}", j, np.eye(4), "sphere", (1.3 * radius,), color=JOINT_COLOR)
             for j in range(1, model.njoints)]
    for k, (joint, end) in enumerate(links):
        length = float(np.linalg.norm(end))
        if length < 1e-6:
            continue
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length)
        placement = translation(end / 2.0)
        placement[:3, :3] = rotation.toRotationMatrix()
        parts.append(Part(f"link{k}", int(joint), placement, "cylinder", (radius, length)))
    return parts


def translation(p: np.ndarray) -> np.ndarray:
    """The 4x4 homogeneous transform of a pure translation by ``p`` [m]."""
    return np.array(pin.SE3(np.eye(3), np.asarray(p, dtype=float)).homogeneous)
