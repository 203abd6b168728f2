"""The output folder of a run: which folder may be written, and publishing it whole.

A run is written into a hidden sibling folder (:func:`staging_folder`) and renamed to
its name at the end (:func:`publish`). An existing folder is replaced only with
``force``, and only if it is empty or a results folder of tsctl (:func:`results_folder`);
a file, a link or any other folder is kept and is an error. The check is made again
when the run ends, so a run never replaces a folder that appeared meanwhile (another
run into the same folder that finished first).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..exceptions import ConfigError, TsctlError


def results_folder(path: Path) -> bool:
    """Whether ``path`` is a results folder written by tsctl, which ``force`` may replace.

    That is a folder (not a link) holding tsctl's ``summary.json``, or a ``scenario.toml``
    with tsctl's header beside ``*.npz`` results.
    """
    if path.is_symlink() or not path.is_dir():
        return False
    try:
        data = json.loads((path / "summary.json").read_text(encoding="utf-8"))
        if isinstance(data, dict) and {"tsctl", "scenario", "controllers"} <= set(data):
            return True
    except (OSError, ValueError):
        pass
    try:
        with open(path / "scenario.toml", encoding="utf-8", errors="replace") as stream:
            header = stream.readline()
    except OSError:
        return False
    return header.startswith("# tsctl ") and any(path.glob("*.npz"))


def check_target(out: Path, force: bool) -> None:
    """Raise unless ``out`` may be written: absent, or (with ``force``) replaceable."""
    if not (out.exists() or out.is_symlink()):
        return
    if not force:
        raise ConfigError(f"output folder {out} exists; pass --force (force=True) to "
                          "replace it, or choose another folder")
    if out.is_dir() and not out.is_symlink() and not any(out.iterdir()):
        return
    if not results_folder(out):
        what = ("is a symbolic link, not" if out.is_symlink() else
                "is a file, not" if not out.is_dir() else "is not")
        raise ConfigError(f"output folder {out} {what} a tsctl results folder (no summary.json "
                          "of tsctl run), so --force does not replace it: choose another "
                          "folder, or remove it yourself")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def staging_folder(out: Path) -> Path:
    """Create the hidden folder ``.OUT.partial-*`` beside ``out``, with the umask's mode."""
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes it 0700
        return staging
    except OSError as error:
        raise TsctlError(f"cannot write output folder {out}: "
                         f"{error.strerror or error}") from error


def publish(staging: Path, out: Path, force: bool) -> None:
    """Rename ``staging`` to ``out``; only with ``force``, and only over a replaceable one."""
    old = None
    if force and (out.exists() or out.is_symlink()):
        check_target(out, force)
        old = staging.with_name(staging.name.replace(".partial-", ".old-"))
        os.rename(out, old)
    try:
        _place(staging, out)
    except BaseException:
        if old is not None and not (out.exists() or out.is_symlink()):
            os.rename(old, out)  # put back what --force was to replace
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _place(staging: Path, out: Path) -> None:
    appeared = ConfigError(f"output folder {out} appeared while this run was going (another "
                           "run into the same folder?); it was left alone and this run's "
                           "results were not kept: rerun with another --out")
    if out.exists() or out.is_symlink():
        raise appeared
    try:
        os.rename(staging, out)  # fails if a non-empty folder or a file took its place
    except OSError as error:
        if error.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
            raise appeared from error
        raise TsctlError(f"cannot write output folder {out}: "
                         f"{error.strerror or error}") from error
