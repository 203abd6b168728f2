"""What a new user meets first: the install, the robots by name, replays, failures.

Each test here reproduces one finding of a new user's trial run (issue 16) and failed
before its fix.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import tsctl

SOURCES = Path(tsctl.__file__).parent
KERNEL_CALL = ("from tsctl.control.scaling_bounds import select_scaling_acceleration as f; "
               "f(0.0, -1.0, 1.0)")


@pytest.fixture(scope="module")
def installed_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tsctl copied into a fresh ``site`` folder, as ``pip install .`` would place it."""
    site = tmp_path_factory.mktemp("site")
    shutil.copytree(SOURCES, site / "tsctl", ignore=shutil.ignore_patterns("__pycache__"))
    return site


def run_kernel(site: Path, home: Path, **env: str) -> None:
    """Import the copy and compile one cached kernel, with ``HOME=home`` and ``env``."""
    clean = {k: v for k, v in os.environ.items()
             if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    clean.update(HOME=str(home), PYTHONPATH=str(site), **env)
    subprocess.run([sys.executable, "-c", KERNEL_CALL], env=clean, check=True,
                   cwd=home.parent)


def cache_files(folder: Path) -> list[Path]:
    return list(folder.rglob("*.nbi")) if folder.exists() else []


@pytest.mark.parametrize("setting", ["default", "xdg", "numba"])
def test_numba_cache_never_beside_the_installed_sources(installed_copy: Path, tmp_path: Path,
                                                        setting: str) -> None:
    """Item 1: the kernel cache goes to the user's cache folder, not ``site-packages/tsctl``.

    Cache files beside an installed copy survive ``pip uninstall`` and turn the folder
    into a namespace package that shadows a later editable install.
    """
    home = tmp_path / "home"
    home.mkdir()
    env = {"default": {}, "xdg": {"XDG_CACHE_HOME": str(tmp_path / "xdg")},
           "numba": {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}}[setting]
    expected = {"default": home / ".cache" / "tsctl" / "numba",
                "xdg": tmp_path / "xdg" / "tsctl" / "numba", "numba": tmp_path / "mine"}[setting]
    run_kernel(installed_copy, home, **env)
    assert cache_files(installed_copy) == []
    assert cache_files(expected), f"no numba cache under {expected}"
