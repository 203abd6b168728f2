"""HTML export in a real browser: every mesh format URDFs use, and no script error.

The page marks itself ``<body data-tsctl="ready">`` once the scene is drawn, or
``data-tsctl="error"`` with the messages in ``#tsctl-errors`` on any script error,
rejected promise or ``console.error`` (``tsctl.viewer.html``). :func:`page_status`
reads that from Chromium's DOM: a page that throws fails these tests. The robot here
carries an STL, a Collada and an OBJ mesh with an MTL material and a PNG texture.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

import tsctl

pytest.importorskip("meshcat")
from PIL import Image  # noqa: E402  (a meshcat dependency)
from test_browser import changed, find_chromium, page_status, screenshot  # noqa: E402

from tsctl import viewer  # noqa: E402
from tsctl.paths import PointToPoint  # noqa: E402
from tsctl.timing import RestToRest  # noqa: E402

PANDA_FINGER = next(Path(tsctl.load_robot("panda").urdf_path).parents[1].glob(
    "meshes/visual/finger.dae"), None)


@pytest.fixture(scope="module")
def chromium() -> str:
    return find_chromium()


def stl_box(path: Path, size: float) -> None:
    """A binary STL of a cube of edge ``size`` [m]."""
    v = np.array([[x, y, z] for x in (0, size) for y in (0, size) for z in (0, size)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    data = b"tsctl test cube".ljust(80, b" ") + struct.pack("<I", len(faces))
    for f in faces:
        data += struct.pack("<12fH", 0, 0, 0, *v[f[0]], *v[f[1]], *v[f[2]], 0)
    path.write_bytes(data)


def textured_obj(folder: Path, size: float) -> Path:
    """An OBJ cube with ``cube.mtl`` naming the texture ``checker.png``."""
    Image.fromarray(np.kron([[0, 255], [255, 0]], np.ones((16, 16))).astype(np.uint8)
                    ).convert("RGB").save(folder / "checker.png")
    (folder / "cube.mtl").write_text("newmtl checker\nKd 1 1 1\nmap_Kd checker.png\n")
    s = size
    lines = ["mtllib cube.mtl", "usemtl checker"]
    lines += [f"v {x} {y} {z}" for x in (0, s) for y in (0, s) for z in (0, s)]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    for a, b, c, d in ((1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5),
                       (2, 6, 8, 4)):
        lines.append(f"f {a}/1 {b}/2 {c}/3 {d}/4")
    (folder / "cube.obj").write_text("\n".join(lines) + "\n")
    return folder / "cube.obj"


def mesh_arm(folder: Path) -> Path:
    """A 3-link arm whose links are drawn by an STL, a Collada and a textured OBJ mesh."""
    stl_box(folder / "box.stl", 0.15)
    obj = textured_obj(folder, 0.15)
    dae = PANDA_FINGER
    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
                'ixy="0" ixz="0" iyz="0"/></inertial>')
    links, joints = ['<link name="base"/>'], []
    for k, (name, mesh) in enumerate((("stl", "box.stl"), ("dae", str(dae)),
                                      ("obj", obj.name))):
        scale = ' scale="3 3 3"' if name == "dae" else ""
        links.append(f'<link name="{name}">{inertial}<visual><geometry><mesh filename='
                     f'"{mesh}"{scale}/></geometry></visual></link>')
        parent = "base" if k == 0 else ("stl", "dae")[k - 1]
        joints.append(f'<joint name="j{k}" type="revolute"><parent link="{parent}"/>'
                      f'<child link="{name}"/><origin xyz="0 0 {0.25 if k else 0}"/>'
                      '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" '
                      'velocity="5"/></joint>')
    path = folder / "mesh_arm.urdf"
    path.write_text('<?xml version="1.0"?>\n<robot name="mesh_arm">' + "".join(links + joints)
                    + "</robot>\n")
    return path


@pytest.mark.slow
@pytest.mark.skipif(PANDA_FINGER is None, reason="example-robot-data's panda meshes missing")
def test_stl_collada_and_textured_obj_render_without_errors(chromium: str,
                                                           tmp_path: Path) -> None:
    """All three mesh formats are drawn, move, and the page reports no script error."""
    robot = tsctl.load_robot(mesh_arm(tmp_path))
    assert {p.suffix for p in map(Path, (o.meshPath for o in
            robot.visual_model.geometryObjects))} == {".stl", ".dae", ".obj"}
    goal = robot.q_initial + np.array([1.0, -0.8, 0.9])
    ref = tsctl.Reference(PointToPoint(robot.q_initial, goal), RestToRest(duration=1.0))
    result = tsctl.simulate(tsctl.ComputedTorque(robot, ref), robot, duration=1.2)
    html = viewer.write_html([result], robot, tmp_path / "meshes.html", fps=20.0)
    from tsctl.viewer.geometry import robot_parts
    from tsctl.viewer.objects import part_object

    obj_part = next(p for p in robot_parts(robot) if p.mesh_path.endswith(".obj"))
    lowered = part_object(obj_part).lower()["object"]  # the OBJ with its MTL and texture
    assert lowered["mtl_library"].startswith("newmtl checker")
    assert lowered["resources"]["checker.png"].startswith("data:image/png;base64,")
    status, errors = page_status(chromium, html, tmp_path)
    assert status == "ready", errors
    late = screenshot(chromium, html, "t=1.1", tmp_path / "late.png")
    bare = screenshot(chromium, html, "t=1.1&hide=robot", tmp_path / "bare.png")
    assert changed(late, bare).mean() > 0.01


@pytest.mark.slow
def test_a_page_that_throws_fails_the_check(chromium: str, tmp_path: Path) -> None:
    """The check fails a page with a script error, so a broken export cannot pass."""
    from test_viewer import paper_run

    html = viewer.write_run_html(paper_run(tmp_path / "paper", 0.5), tmp_path / "ok.html")
    assert page_status(chromium, html, tmp_path)[0] == "ready"
    broken = tmp_path / "broken.html"
    broken.write_text(html.read_text().replace(
        "</body>", '<script>throw new Error("deliberate");</script></body>'))
    status, errors = page_status(chromium, broken, tmp_path)
    assert status == "error" and "deliberate" in errors
