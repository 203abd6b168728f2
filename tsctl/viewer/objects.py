"""Meshcat objects for the viewer's shapes (:class:`~tsctl.viewer.geometry.Part`).

Needs the ``viewer`` extra (meshcat); :mod:`tsctl.viewer` imports this module lazily.
A part is drawn solid in its own colours (a ``.dae`` file keeps its materials), or as
a ghost: one translucent colour.
"""

from __future__ import annotations

import base64
import re
import warnings
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np

from ..exceptions import MissingMeshWarning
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


class _MeshFileObject(mg.Mesh):
    """A mesh file drawn with its own materials (meshcat ``_meshfile_object``).

    ``fmt`` is ``"dae"`` or ``"obj"``; ``mtl`` the text of an OBJ's material library;
    ``resources`` maps the file names the mesh or its materials refer to (textures) to
    ``data:`` URIs, so that a self-contained HTML page needs no other file.
    """

    def __init__(self, fmt: str, text: str, matrix: np.ndarray, mtl: str | None = None,
                 resources: dict[str, str] | None = None) -> None:
        mg.SceneElement.__init__(self)
        self.fmt, self.text, self.matrix = fmt, text, matrix
        self.mtl, self.resources = mtl, resources or {}

    def lower(self) -> dict[str, Any]:
        obj: dict[str, Any] = {
            "uuid": self.uuid,
            "type": "_meshfile_object",
            "format": self.fmt,
            "data": self.text,
            "resources": self.resources,
            "matrix": [float(x) for x in self.matrix.T.flatten()],
        }
        if self.mtl is not None:
            obj["mtl_library"] = self.mtl
        return {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [],
                "materials": [], "object": obj}


_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg",
         ".bmp": "image/bmp", ".gif": "image/gif", ".tga": "image/x-tga"}
_TEXTURE = re.compile(r"^\s*(?:map_\w+|bump|disp|decal|refl)\s+(?:-\S+\s+\S+\s+)*(\S.*?)\s*$",
                      re.M)


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _textures(names: list[str], folder: Path) -> dict[str, str]:
    """``data:`` URIs of the texture files ``names`` found in ``folder``, by name.

    A texture that is not there is left out with a :class:`MissingMeshWarning` (the
    page would otherwise fail to load it and draw the mesh untextured).
    """
    out, missing = {}, []
    for name in dict.fromkeys(names):
        path = folder / name
        if path.is_file():
            out[name] = _data_uri(path)
        else:
            missing.append(name)
    if missing:
        warnings.warn(f"textures not found in {folder}: {', '.join(missing)}; the meshes that "
                      "use them are drawn without", MissingMeshWarning, stacklevel=4)
    return out


def _obj_object(path: Path, matrix: np.ndarray) -> _MeshFileObject | None:
    """An OBJ with its material library and textures embedded, or ``None`` if it has none."""
    text = path.read_text(encoding="utf-8", errors="replace")
    libraries = re.findall(r"^\s*mtllib\s+(\S.*?)\s*$", text, re.M)
    mtl_paths = [path.parent / name for name in libraries if (path.parent / name).is_file()]
    if not mtl_paths:
        return None
    mtl = "\n".join(p.read_text(encoding="utf-8", errors="replace") for p in mtl_paths)
    return _MeshFileObject("obj", text, matrix, mtl=mtl,
                           resources=_textures(_TEXTURE.findall(mtl), path.parent))


def _dae_object(path: Path, matrix: np.ndarray) -> _MeshFileObject:
    """A Collada file with the images it refers to embedded."""
    text = path.read_text(encoding="utf-8", errors="replace")
    images = re.findall(r"<init_from>\s*([^<]+?)\s*</init_from>", text)
    return _MeshFileObject("dae", text, matrix,
                           resources=_textures([i for i in images if "." in i], path.parent))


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
    path = Path(part.mesh_path)
    suffix = path.suffix.lower()
    own = ghost_color is None and opacity >= 1.0  # drawn in the file's own materials
    if suffix == ".dae":
        if own:
            return _dae_object(path, scale)
        return _Mesh(mg.MeshGeometry(path.read_text(encoding="utf-8", errors="replace"),
                                     "dae"), mat, scale)
    if suffix == ".stl":
        return _Mesh(mg.MeshGeometry(path.read_bytes(), "stl"), mat, scale)
    textured = _obj_object(path, scale) if own else None  # with its .mtl and textures
    if textured is not None:
        return textured
    return _Mesh(mg.MeshGeometry(path.read_text(encoding="utf-8", errors="replace"), "obj"),
                 mat, scale)


def line(points: np.ndarray, color: tuple[float, ...]) -> mg.Line:
    """Make a polyline through ``points``, shape (N, 3) [m]."""
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    return mg.Line(geometry, mg.LineBasicMaterial(color=rgb_int(color)))


def sphere(radius: float, color: tuple[float, ...]) -> mg.Mesh:
    """Make a sphere of ``radius`` [m]."""
    return _Mesh(mg.Sphere(radius), material(color), np.eye(4))
