r"""The Meshcat scene of one or more runs: robots, tool traces, camera, motion.

:func:`build_scene` draws each run's robot (side by side along +y, or overlaid with
all but the first as translucent ghosts), the tool frame's desired trace (forward
kinematics of :math:`q_d(\sigma)`, ``q_ref``) beside its actual trace (of ``q``), and
a marker on the desired tool point; it returns the :class:`Track` of every moving node
for live streaming (:mod:`tsctl.viewer`) or a Meshcat animation
(:mod:`tsctl.viewer.html`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..colors import GRAY, controller_colors
from ..result import Result
from ..robot import Robot
from .geometry import Part, robot_parts, translation
from .objects import line, part_object, sphere

DESIRED = (0.20, 0.85, 0.25)  # desired trace and marker colour
GHOST_OPACITY = 0.35
MAX_TRACE_POINTS = 2000


@dataclass(frozen=True)
class Track:
    """The motion of one scene node: poses at common frame times.

    Attributes
    ----------
    path:
        Node path below the visualizer root.
    poses:
        (F, 4, 4) node poses in its parent node's frame [m].
    """

    path: str
    poses: np.ndarray


@dataclass(frozen=True)
class Scene:
    """What :func:`build_scene` drew.

    Attributes
    ----------
    times:
        (F,) frame times [s] shared by every track.
    tracks:
        The moving nodes.
    labels:
        Node name of each run below ``tsctl/``, in the order given.
    colors:
        Actual-trace colour of each run (RGB in [0, 1]).
    ghost:
        Whether the runs are overlaid (all but the first translucent).
    """

    times: np.ndarray
    tracks: tuple[Track, ...]
    labels: tuple[str, ...]
    colors: tuple[tuple[float, float, float], ...]
    ghost: bool


def frame_times(results: Sequence[Result], fps: float) -> np.ndarray:
    """Frame times from 0 to the longest run's end at ``fps`` frames per second [s]."""
    end = max(float(r.t[-1] - r.t[0]) for r in results)
    count = max(1, int(math.floor(end * fps + 1e-9)) + 1)
    times = np.arange(count) / fps
    return times if times[-1] >= end - 1e-9 else np.append(times, end)


def _labels(results: Sequence[Result]) -> list[str]:
    labels: list[str] = []
    for k, res in enumerate(results):
        base = (res.controller or f"run{k}").replace("/", "-")
        labels.append(base if base not in labels else f"{base}-{k}")
    return labels


def _kinematics(robot: Robot, q: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Joint poses (K, njoints, 4, 4) and tool positions (K, 3) at configurations ``q``."""
    model, data = robot.model, robot.model.createData()
    joints = np.empty((len(q), model.njoints, 4, 4))
    tool = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, robot.pin_q(qk))
        joints[k] = [m.homogeneous for m in data.oMi]
        tool[k] = pin.updateFramePlacement(model, data, frame).translation
    return joints, tool


def _tool_trace(robot: Robot, q: np.ndarray, frame: int) -> np.ndarray:
    step = max(1, math.ceil(len(q) / MAX_TRACE_POINTS))
    idx = np.unique(np.append(np.arange(0, len(q), step), len(q) - 1))
    return _kinematics(robot, q[idx], frame)[1]


def build_scene(vis, results: Sequence[Result], robot: Robot, *, ghost: bool = False,
                fps: float = 30.0, share=None) -> Scene:
    """Draw ``results`` of ``robot`` into the meshcat visualizer ``vis``.

    Parameters
    ----------
    vis:
        A ``meshcat.Visualizer``; nodes go below ``vis["tsctl"]``.
    results:
        Runs of ``robot``; each gets a robot copy and its two traces.
    ghost:
        Overlay the runs, the first solid and the others translucent, instead of
        placing them side by side.
    fps:
        Frame rate of the returned tracks [1/s].
    share:
        Optional callback ``share(source_path, path, color, opacity)`` that copies
        the object drawn at ``source_path`` (the first copy's) instead of sending it
        again; returns ``False`` to have it sent.
    """
    frame = robot.model.getFrameId(robot.tool_frame)
    parts = robot_parts(robot)
    times = frame_times(results, fps)
    labels = _labels(results)
    tracks, points = [], []
    by_name = controller_colors([r.controller for r in results])  # as in the PNG figures
    colors = [by_name.get(r.controller, GRAY) for r in results]
    for k, res in enumerate(results):
        idx = np.clip(np.searchsorted(res.t - res.t[0], times - 1e-9), 0, len(res.t) - 1)
        joints, _ = _kinematics(robot, res.q[idx], frame)
        _, target = _kinematics(robot, res.q_ref[idx], frame)
        actual, desired = _tool_trace(robot, res.q, frame), _tool_trace(robot, res.q_ref, frame)
        points += [joints[:, :, :3, 3].reshape(-1, 3), actual, desired]
        root = f"tsctl/{labels[k]}"
        _draw_robot(vis, parts, root, labels[0], k, colors[k] if ghost and k else None, share)
        vis[f"{root}/desired"].set_object(line(desired, DESIRED))
        vis[f"{root}/actual"].set_object(line(actual, colors[k]))
        vis[f"{root}/target"].set_object(sphere(_marker_radius(parts), DESIRED))
        used = sorted({p.joint for p in parts} - {0})
        tracks += [Track(f"{root}/robot/j{j}", joints[:, j]) for j in used]
        poses = np.tile(np.eye(4), (len(times), 1, 1))
        poses[:, :3, 3] = target
        tracks.append(Track(f"{root}/target", poses))
    pts = np.concatenate(points)
    width = float(np.ptp(pts[:, 1])) + 0.25 * float(np.ptp(pts, axis=0).max()) + 0.05
    shifts = [0.0 if ghost else k * width for k in range(len(results))]
    for label, shift in zip(labels, shifts, strict=True):
        vis[f"tsctl/{label}"].set_transform(translation(np.array([0.0, shift, 0.0])))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    hi[1] += shifts[-1]
    _place_camera(vis, lo, hi)
    return Scene(times, tuple(tracks), tuple(labels), tuple(colors), ghost)


def _marker_radius(parts: Sequence[Part]) -> float:
    sizes = [p.size[0] for p in parts if p.kind in ("sphere", "cylinder")]
    return float(np.clip(0.6 * np.median(sizes) if sizes else 0.015, 0.008, 0.03))


def _draw_robot(vis, parts: Sequence[Part], root: str, first: str, k: int,
                ghost_color: tuple[float, ...] | None, share) -> None:
    opacity = GHOST_OPACITY if ghost_color is not None else 1.0
    for part in parts:
        path = f"{root}/robot/j{part.joint}/{part.name}"
        source = f"tsctl/{first}/robot/j{part.joint}/{part.name}"
        if not (k and share is not None and share(source, path, ghost_color, opacity)):
            vis[path].set_object(part_object(part, ghost_color, opacity))
        vis[path].set_transform(part.placement)


def _place_camera(vis, lo: np.ndarray, hi: np.ndarray) -> None:
    """Centre the box ``[lo, hi]`` at the origin and back the default camera off to fit it.

    Meshcat's orbit controls look at the world origin, so the scene (``tsctl``), the
    grid and the axes are shifted instead of the camera's target. The fit assumes
    Meshcat's 75 deg vertical field of view and a window at least 4:3 wide.
    """
    pad = 0.08 * float(np.max(hi - lo)) + 0.02
    lo, hi = lo - pad, hi + pad
    center, extent = (lo + hi) / 2.0, hi - lo
    flat = extent[2] < 0.3 * max(extent[0], extent[1])
    view = np.array([0.3, -0.12, 1.0]) if flat else np.array([1.0, -0.35, 0.45])
    view /= np.linalg.norm(view)
    right = np.cross(-view, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -view)
    tan_v = math.tan(math.radians(75.0) / 2.0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - center
    dist = max(float(np.max(corners @ view + np.abs(corners @ right) / (tan_v * 4 / 3))),
               float(np.max(corners @ view + np.abs(corners @ up) / tan_v)))
    eye = view * 1.05 * dist
    vis["tsctl"].set_transform(translation(-center))
    vis["/Axes"].set_transform(translation(-center))
    vis["/Grid"].set_transform(translation(np.array([0.0, 0.0, -center[2]])))
    # the camera node is y-up: world (x, y, z) is (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])
