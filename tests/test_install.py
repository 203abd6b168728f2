"""A non-editable install, as ``pip install .`` makes it: the wheel, the main job, the page.

The wheel is built from this checkout and installed into a fresh folder; the main job
(``tsctl run``, the paper's experiment) and the HTML export (``tsctl play --html``) then
run from it, outside the checkout, with a fresh numba cache. The wheel carries the
package and its shipped robots, and no benchmark or script.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LOCAL = (".git", ".venv", "runs", "build", "dist", "*.egg-info", "__pycache__", "*_cache")
"""What a checkout holds that is not its source."""

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of a copy of this checkout (the build writes into its source folder)."""
    source, out = tmp_path_factory.mktemp("source") / "tsctl", tmp_path_factory.mktemp("wheel")
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(*LOCAL))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out),
                    str(source)], check=True, cwd=out)
    found = sorted(out.glob("tsctl-*.whl"))
    assert len(found) == 1, found
    return found[0]


@pytest.fixture(scope="module")
def site(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel installed into a folder of its own (its dependencies are this venv's)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), str(wheel)], check=True)
    return target


def test_the_wheel_carries_the_package_and_no_benchmark(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    top = {name.split("/")[0] for name in names}
    assert {n for n in top if not n.endswith(".dist-info")} == {"tsctl"}, top
    assert not [n for n in names if "bench" in n.lower()], "benchmark code in the wheel"
    assert {"tsctl/robot/shipped/citedi_2dof.urdf", "tsctl/robot/shipped/fr3.urdf"} <= set(names)
    assert "tsctl/py.typed" in names


def test_the_installed_copy_runs_the_main_job_and_the_html_export(site: Path,
                                                                   tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    env.update(HOME=str(tmp_path / "home"), PYTHONPATH=str(site), MPLBACKEND="Agg")

    def tsctl(*argv: str) -> subprocess.CompletedProcess[str]:
        done = subprocess.run([sys.executable, "-m", "tsctl", *argv], env=env,
                              cwd=tmp_path, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        return done

    where = subprocess.run([sys.executable, "-c", "import tsctl; print(tsctl.__file__)"],
                           env=env, cwd=tmp_path, capture_output=True, text=True, check=True)
    assert Path(where.stdout.strip()).is_relative_to(site)
    tsctl("run", "--out", "paper", "-q")
    assert {"summary.json", "classical.npz", "time-scaling.npz"} <= \
        {p.name for p in (tmp_path / "paper").iterdir()}
    assert (tmp_path / "paper" / "figures").is_dir()
    tsctl("play", "paper", "--html", "paper.html", "--no-page-check", "-q")
    page = (tmp_path / "paper.html").read_text(encoding="utf-8")
    assert "<html" in page.lower() and len(page) > 10_000
    assert not list(site.rglob("*.nbi")), "numba cache beside the installed sources"
