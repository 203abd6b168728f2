"""Meshcat scenes, the self-contained HTML and live playback (tsctl.viewer)."""

from __future__ import annotations

import base64
import gzip
import json
import re
import struct
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import tsctl
from tsctl.exceptions import ConfigError, MissingExtra, TsctlError
from tsctl.paths import Circle
from tsctl.timing import PaperTiming

pytest.importorskip("meshcat")
import meshcat  # noqa: E402
import umsgpack  # noqa: E402

from tsctl import viewer  # noqa: E402
from tsctl.viewer.geometry import MissingMeshWarning, missing_mesh_files, robot_parts  # noqa: E402
from tsctl.viewer.html import HtmlWindow  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1] / "tsctl" / "robot" / "shipped"


def paper_run(out: Path, duration: float = 2.0) -> Path:
    """Write both controllers' runs of the paper's experiment into ``out``."""
    robot = tsctl.load_robot("citedi_2dof")
    ref = tsctl.Reference(Circle(), PaperTiming())
    plant = tsctl.make_plant(robot, tsctl.ModelError(mass_scale=1.2))
    out.mkdir(parents=True, exist_ok=True)
    for ctl in (tsctl.ComputedTorque(robot, ref), tsctl.TimeScalingController(robot, ref)):
        res = tsctl.simulate(ctl, plant, duration=duration)
        res.save(out / f"{res.controller}.npz")
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return paper_run(tmp_path_factory.mktemp("paper"))


def records(html: str) -> list[dict]:
    """Decode the scene commands embedded in a page written by write_html."""
    data = gzip.decompress(base64.b64decode(re.search(r'atob\("([^"]+)"\)', html).group(1)))
    out, pos = [], 0
    while pos < len(data):
        kind, length = struct.unpack_from("<BI", data, pos)
        body = data[pos + 5:pos + 5 + length]
        out.append(umsgpack.unpackb(body) if kind == 0 else json.loads(body))
        pos += 5 + length
    return out


def tool_position(robot: tsctl.Robot, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.pin_q(q))
    return pin.updateFramePlacement(robot.model, data,
                                    robot.model.getFrameId(robot.tool_frame)).translation


def broken_urdf(tmp_path: Path) -> Path:
    """The paper's arm with two visuals replaced by mesh files that do not exist."""
    text = (ROBOTS / "citedi_2dof.urdf").read_text()
    text = text.replace('<box size="0.35 0.04 0.006"/>',
                        '<mesh filename="package://nowhere_description/meshes/link1.stl"/>')
    text = text.replace('<cylinder radius="0.015" length="0.02"/>',
                        '<mesh filename="meshes/tip.dae"/>')
    path = tmp_path / "broken_arm.urdf"
    path.write_text(text)
    return path


def test_html_is_self_contained_and_holds_both_runs(run_dir: Path, tmp_path: Path) -> None:
    """The page inlines Meshcat's viewer, loads nothing else, and animates both runs."""
    html_path = viewer.write_run_html(run_dir, tmp_path / "run.html", fps=20.0)
    html = html_path.read_text()
    assert "MeshCat.Viewer" in html and "<script src" not in html and "<link" not in html
    cmds = records(html)
    anims = [c for c in cmds if c.get("type") == "set_animation"]
    assert len(anims) == 1
    paths = {a["path"] for a in anims[0]["animations"]}
    for label in ("classical", "time-scaling"):
        assert f"/meshcat/tsctl/{label}/robot/j1" in paths, label
        assert f"/meshcat/tsctl/{label}/robot/j2" in paths, label
        assert f"/meshcat/tsctl/{label}/target" in paths, label
    keys = anims[0]["animations"][0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == pytest.approx(2.0 * 20.0, abs=2)


def test_fps_sets_keyframes_and_size(run_dir: Path, tmp_path: Path) -> None:
    """Halving the frame rate halves the keyframes and shrinks the file."""
    sizes, counts = [], []
    for fps in (10.0, 40.0):
        html = viewer.write_run_html(run_dir, tmp_path / f"{fps}.html", fps=fps).read_text()
        anim = next(c for c in records(html) if c.get("type") == "set_animation")
        counts.append(len(anim["animations"][0]["clip"]["tracks"][0]["keys"]))
        sizes.append(len(html))
    assert counts[1] == pytest.approx(4 * counts[0], rel=0.1)
    assert sizes[0] < sizes[1]


def test_desired_trace_is_forward_kinematics_of_q_ref(run_dir: Path, tmp_path: Path) -> None:
    """The desired line starts and ends at the tool position of q_ref, the actual at q's."""
    results, robot = viewer.load_run(run_dir, ["time-scaling"])
    html = viewer.write_html(results, robot, tmp_path / "ts.html").read_text()
    lines = {c["path"]: c for c in records(html) if c.get("type") == "set_object"
             and c["path"].split("/")[-1] in ("desired", "actual")}
    res = results[0]
    for name, q in (("desired", res.q_ref), ("actual", res.q)):
        geometry = lines[f"/meshcat/tsctl/time-scaling/{name}"]["object"]["geometries"][0]
        raw = geometry["data"]["attributes"]["position"]["array"].data
        points = np.frombuffer(raw, dtype=np.float32).reshape(-1, 3)
        np.testing.assert_allclose(points[0], tool_position(robot, q[0]), atol=1e-5)
        np.testing.assert_allclose(points[-1], tool_position(robot, q[-1]), atol=1e-5)
    assert not np.allclose(res.q_ref[-1], res.q[-1], atol=1e-4)


def test_side_by_side_and_ghost_layouts(run_dir: Path) -> None:
    """Side by side the second copy is shifted along y; as a ghost it overlays, translucent."""
    results, robot = viewer.load_run(run_dir)
    for ghost in (False, True):
        window = HtmlWindow()
        vis = meshcat.Visualizer(window=window)
        from tsctl.viewer.scene import build_scene

        scene = build_scene(vis, results, robot, ghost=ghost, share=window.share)
        assert scene.labels == ("time-scaling", "classical")
        page = window.html()
        cmds = records(page)
        shift = next(c for c in cmds if c.get("type") == "set_transform"
                     and c["path"] == "/meshcat/tsctl/classical")["matrix"][13]
        clones = [c for c in cmds if c.get("type") == "clone"]
        assert len(clones) == len(robot_parts(robot))
        if ghost:
            assert shift == 0.0 and all(c["opacity"] < 1 for c in clones)
        else:
            assert shift > 0.5 and all(c["opacity"] == 1 for c in clones)


def test_paper_arm_uses_its_urdf_primitives() -> None:
    """The 2-DOF arm is drawn from its URDF boxes and cylinders, without a warning."""
    robot = tsctl.load_robot("citedi_2dof")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parts = robot_parts(robot)
    assert sorted(p.kind for p in parts) == ["box", "box", "cylinder", "cylinder", "cylinder"]


def test_missing_meshes_warn_with_every_file_and_still_render(tmp_path: Path) -> None:
    """A URDF with unresolved meshes warns naming both files and plays with simple shapes."""
    robot = tsctl.load_robot(broken_urdf(tmp_path))
    assert set(missing_mesh_files(robot)) == {
        "package://nowhere_description/meshes/link1.stl", "meshes/tip.dae"}
    with pytest.warns(MissingMeshWarning, match=r"link1\.stl.*tip\.dae"):
        parts = robot_parts(robot)
    assert {p.kind for p in parts} == {"sphere", "cylinder"}
    res = tsctl.simulate(tsctl.ComputedTorque(robot, tsctl.Reference(Circle(), PaperTiming())),
                         duration=0.5)
    with pytest.warns(MissingMeshWarning):
        page = viewer.write_html([res], robot, tmp_path / "sticks.html").read_text()
    assert any(c.get("type") == "set_animation" for c in records(page))


def test_stick_figure_joins_the_joints() -> None:
    """Each link cylinder of the fallback runs from its joint to the next joint or tool."""
    from tsctl.viewer.geometry import stick_parts

    robot = tsctl.load_robot("citedi_2dof")
    model, data = robot.model, robot.model.createData()
    q = np.array([0.7, -1.1])
    pin.forwardKinematics(model, data, q)
    ends = [data.oMi[j].translation for j in range(model.njoints)]
    ends.append(tool_position(robot, q))
    for part in (p for p in stick_parts(robot) if p.kind == "cylinder"):
        pose = data.oMi[part.joint].homogeneous @ part.placement
        half = pose[:3, 2] * part.size[1] / 2
        a, b = pose[:3, 3] - half, pose[:3, 3] + half
        assert min(np.linalg.norm(a - e) for e in ends) < 1e-9, part.name
        assert min(np.linalg.norm(b - e) for e in ends) < 1e-9, part.name


def test_load_run_errors(run_dir: Path, tmp_path: Path) -> None:
    """An empty folder is a TsctlError; an absent controller a ConfigError naming those present."""
    with pytest.raises(TsctlError, match="no .npz result"):
        viewer.load_run(tmp_path)
    with pytest.raises(ConfigError, match="it has: classical, time-scaling"):
        viewer.load_run(run_dir, ["fancy"])


def test_an_existing_html_file_is_kept_unless_forced(run_dir: Path, tmp_path: Path) -> None:
    """write_run_html and write_html refuse an existing file, or a folder; force overwrites."""
    page = tmp_path / "run.html"
    page.write_text("mine")
    with pytest.raises(ConfigError, match="exists; pass --force"):
        viewer.write_run_html(run_dir, page, fps=5.0)
    results, robot = viewer.load_run(run_dir)
    with pytest.raises(ConfigError, match="exists; pass --force"):
        viewer.write_html(results, robot, page, fps=5.0)
    assert page.read_text() == "mine"
    with pytest.raises(ConfigError, match="is a folder"):
        viewer.write_run_html(run_dir, tmp_path, fps=5.0, force=True)
    viewer.write_run_html(run_dir, page, fps=5.0, force=True)
    assert "MeshCat.Viewer" in page.read_text()


def test_play_streams_to_the_final_pose(run_dir: Path) -> None:
    """Live playback at high speed ends with every node at its last recorded pose."""
    results, robot = viewer.load_run(run_dir)
    window = HtmlWindow()
    viewer.play(results, robot, speed=50.0, fps=20.0, wait=False,
                viewer=meshcat.Visualizer(window=window))
    cmds = records(window.html())
    final = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds
             if c.get("type") == "set_transform"}
    res = results[0]
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.pin_q(res.q[-1]))
    np.testing.assert_allclose(final["/meshcat/tsctl/time-scaling/robot/j2"],
                               data.oMi[2].homogeneous, atol=1e-5)


def test_play_run_prints_the_url(run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """play_run starts a Meshcat server, prints its URL and returns after the run."""
    viewer.play_run(run_dir, speed=20.0, controllers=["classical"])
    assert "http://127.0.0.1:" in capsys.readouterr().out


def test_bad_inputs(run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A non-positive speed or fps is a ConfigError; a missing meshcat names the extra."""
    results, robot = viewer.load_run(run_dir)
    with pytest.raises(ConfigError, match="speed"):
        viewer.play(results, robot, speed=0.0, viewer=meshcat.Visualizer(window=HtmlWindow()))
    with pytest.raises(ConfigError, match="fps"):
        viewer.write_html(results, robot, tmp_path / "x.html", fps=-1.0)
    with pytest.raises(ConfigError, match="joints"):
        viewer.write_html(results, tsctl.load_robot("panda"), tmp_path / "x.html")
    monkeypatch.setitem(__import__("sys").modules, "meshcat", None)
    with pytest.raises(MissingExtra, match=r"tsctl\[viewer\]"):
        viewer.write_html(results, robot, tmp_path / "x.html")
