"""The written HTML plays in a real browser: headless Chromium screenshots.

Chromium comes from Debian's ``chromium`` (``scripts/install_chromium.sh``). Without
it the tests are skipped, except where the ``CI`` environment variable is set: there a
missing browser is a failure. Set ``TSCTL_SCREENSHOTS=DIR`` to keep the screenshots.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import tsctl
from tsctl.paths import PointToPoint
from tsctl.timing import RestToRest

pytest.importorskip("meshcat")
from PIL import Image  # noqa: E402  (a meshcat dependency)
from test_viewer import paper_run  # noqa: E402

from tsctl import viewer  # noqa: E402
from tsctl.viewer import browser  # noqa: E402

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
SIZE = (800, 600)  # [px] window of the screenshots
CHANGED = 40  # a pixel differs when a colour channel moves by more than this (of 255)


def find_chromium() -> str:
    """Path of a Chromium binary; skip (fail under CI) when there is none."""
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("CI is set but no Chromium was found; run scripts/install_chromium.sh")
    pytest.skip("no Chromium binary (chromium, google-chrome) on PATH; install it with "
                "scripts/install_chromium.sh to run the browser tests")


@pytest.fixture(scope="module")
def chromium() -> str:
    return find_chromium()


def screenshot(chromium: str, html: Path, query: str, out: Path) -> np.ndarray:
    """Render ``html?query`` headless and return the RGB pixels, shape (H, W, 3)."""
    profile = out.parent / f"profile-{out.stem}"
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--no-first-run", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", f"--window-size={SIZE[0]},{SIZE[1]}",
           "--hide-scrollbars", "--virtual-time-budget=15000", f"--screenshot={out}",
           f"{html.resolve().as_uri()}?{query}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
    assert out.is_file(), f"chromium wrote no screenshot:\n{proc.stderr[-2000:]}"
    keep = os.environ.get("TSCTL_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(out, Path(keep) / out.name)
    return np.asarray(Image.open(out).convert("RGB"), dtype=int)


def page_status(chromium: str, html: Path, tmp: Path) -> tuple[str, str]:
    """``("ready" | "error" | "", error text)`` of the page after it has loaded."""
    return browser.page_status(html, chromium, SIZE)


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mask of pixels that differ between two screenshots."""
    return np.abs(a - b).max(axis=2) > CHANGED


def check_page(chromium: str, html: Path, times: tuple[float, float], tmp: Path,
               name: str, min_robot: float) -> None:
    status, errors = page_status(chromium, html, tmp)  # no script error, scene drawn
    assert status == "ready", f"{name}: {errors or 'the page never finished loading'}"
    early = screenshot(chromium, html, f"t={times[0]}", tmp / f"{name}-early.png")
    late = screenshot(chromium, html, f"t={times[1]}", tmp / f"{name}-late.png")
    bare = screenshot(chromium, html, f"t={times[1]}&hide=robot", tmp / f"{name}-bare.png")
    robot = changed(late, bare)
    # the robot covers enough pixels: those that vanish when only the robot is hidden
    assert robot.mean() > min_robot, f"{name}: robot covers {robot.mean():.4f} of the view"
    rows, cols = np.nonzero(robot)
    assert np.ptp(rows) > 0.1 * SIZE[1] and np.ptp(cols) > 0.1 * SIZE[0], name
    moved = changed(early, late)
    # the robot moves between the two times, and the legend stays put
    assert moved.mean() > 0.2 * robot.mean(), f"{name}: only {moved.mean():.4f} changed"
    assert not moved[:20, :120].any(), f"{name}: the legend moved"


@pytest.mark.slow
def test_paper_experiment_renders_and_moves(chromium: str, tmp_path: Path) -> None:
    """The paper's 2-DOF arm (URDF primitives) is drawn, twice, and moves in Chromium."""
    html = viewer.write_run_html(paper_run(tmp_path / "paper", 3.0), tmp_path / "paper.html")
    check_page(chromium, html, (0.3, 2.2), tmp_path, "paper", min_robot=0.002)


@pytest.mark.slow
def test_panda_meshes_render_and_move(chromium: str, tmp_path: Path) -> None:
    """The Panda's meshes are drawn and move in Chromium (side by side and as a ghost)."""
    robot = tsctl.load_robot("panda")
    goal = robot.q_initial + np.array([0.8, 0.4, -0.5, 0.6, 0.5, 0.6, 0.8])
    ref = tsctl.Reference(PointToPoint(robot.q_initial, goal), RestToRest(duration=1.0))
    plant = tsctl.make_plant(robot, tsctl.ModelError(mass_scale=1.2))
    results = [tsctl.simulate(ctl, plant, duration=1.6) for ctl in
               (tsctl.TimeScalingController(robot, ref), tsctl.ComputedTorque(robot, ref))]
    html = viewer.write_html(results, robot, tmp_path / "panda.html", fps=20.0)
    check_page(chromium, html, (0.0, 1.4), tmp_path, "panda", min_robot=0.03)
    ghost = viewer.write_html(results, robot, tmp_path / "ghost.html", fps=20.0, ghost=True)
    check_page(chromium, ghost, (0.0, 1.4), tmp_path, "ghost", min_robot=0.03)


def test_play_html_checks_the_page_and_fails_one_that_cannot_render(
        chromium: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """'play --html' says the page renders; for a page that throws it exits 1, file kept."""
    from tsctl.cli import main

    folder = tmp_path / "paper"
    assert main(["run", "--duration", "0.5", "--no-figures", "-q", "--out", str(folder)]) == 0
    monkeypatch.setenv(browser.ENV, chromium)
    assert main(["play", str(folder), "--html", str(tmp_path / "ok.html")]) == 0
    assert "renders in" in capsys.readouterr().out
    write = viewer.write_run_html

    def broken(*args, **kwargs):  # the real export, then a script error in the page
        path = write(*args, **kwargs)
        path.write_text(path.read_text().replace(
            "</body>", '<script>throw new Error("deliberate");</script></body>'))
        return path

    monkeypatch.setattr(viewer, "write_run_html", broken)
    page = tmp_path / "broken.html"
    assert main(["play", str(folder), "--html", str(page)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not render" in err[0] and "deliberate" in err[0], err
    assert page.is_file()
