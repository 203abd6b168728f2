"""Meshcat objects for the viewer's shapes (:class:`~tsctl.viewer.geometry.Part`).

Needs the ``viewer`` extra (meshcat); :mod:`tsctl.viewer` imports this module lazily.
A part is drawn solid in its own colours (a ``.dae`` file keeps its materials), or as
a ghost: one translucent colour.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np

from .geometry import Part

# meshcat cylinders run along y, URDF cylinders along z: rotate +90 deg about x.
_Y_TO_Z = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0],
                    [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def rgb_int(rgb: tuple[float, ...]) -> int:
    """``0xRRGGBB`` of an RGB(A) colour with components in [0, 1]."""
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def material(color: tuple[float, ...], opacity: float = 1.0) -> mg.MeshPhongMaterial:
    """Make a Phong material; translucent (no depth write) when ``opacity < 1``."""
    extra: dict[str, Any] = {"depthWrite": False} if opacity < 1.0 else {}
    return mg.MeshPhongMaterial(color=rgb_int(color), opacity=float(opacity),
                                transparent=opacity < 1.0, **extra)


class _Mesh(mg.Mesh):
    """A meshcat mesh with an explicit intrinsic (4, 4) matrix (shape axes, scale)."""

    def __init__(self, geometry: mg.Geometry, mat: mg.Material, matrix: np.ndarray) -> None:
        super().__init__(geometry, mat)
        self.matrix = matrix

    def lower(self) -> dict[str, Any]:
        data = super().lower()
        data["object"]["matrix"] = [float(x) for x in self.matrix.T.flatten()]
        return data


class _DaeObject(mg.Mesh):
    """A Collada file drawn with its own materials (meshcat ``_meshfile_object``)."""

    def __init__(self, text: str, matrix: np.ndarray) -> None:
        mg.SceneElement.__init__(self)
        self.text = text
        self.matrix = matrix

    def lower(self) -> dict[str, Any]:
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "object": {
                "uuid": self.uuid,
                "type": "_meshfile_object",
                "format": "dae",
                "data": self.text,
                "resources": {},
                "matrix": [float(x) for x in self.matrix.T.flatten()],
            },
        }


def part_object(part: Part, ghost_color: tuple[float, ...] | None = None,
                opacity: float = 1.0) -> mg.Object:
    """Make the meshcat object of ``part``, in the part's frame.

    Parameters
    ----------
    part:
        The shape.
    ghost_color:
        If given, draw the part in this one colour (RGB in [0, 1]) instead of its own.
    opacity:
        Opacity in (0, 1]; below 1 the part is translucent.
    """
    color = ghost_color if ghost_color is not None else part.color
    mat = material(color, opacity)
    if part.kind == "box":
        return _Mesh(mg.Box(list(part.size)), mat, np.eye(4))
    if part.kind == "cylinder":
        radius, length = part.size
        return _Mesh(mg.Cylinder(length, radius), mat, _Y_TO_Z)
    if part.kind == "sphere":
        return _Mesh(mg.Sphere(part.size[0]), mat, np.eye(4))
    scale = np.diag([*part.scale, 1.0])
    suffix = Path(part.mesh_path).suffix.lower()
    if suffix == ".dae":
        text = Path(part.mesh_path).read_text(encoding="utf-8", errors="replace")
        if ghost_color is None and opacity >= 1.0:
            return _DaeObject(text, scale)
        return _Mesh(mg.MeshGeometry(text, "dae"), mat, scale)
    if suffix == ".stl":
        return _Mesh(mg.MeshGeometry(Path(part.mesh_path).read_bytes(), "stl"), mat, scale)
    return _Mesh(mg.MeshGeometry(Path(part.mesh_path).read_text(), "obj"), mat, scale)


def line(points: np.ndarray, color: tuple[float, ...]) -> mg.Line:
    """Make a polyline through ``points``, shape (N, 3) [m]."""
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return mg.Line(geometry, mg.LineBasicMaterial(color=rgb_int(color)))


def sphere(radius: float, color: tuple[float, ...]) -> mg.Mesh:
    """Make a sphere of ``radius`` [m]."""
    return _Mesh(mg.Sphere(radius), material(color), np.eye(4))
