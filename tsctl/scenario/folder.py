"""The folders tsctl writes: what each is, who writes it now, and publishing a run whole.

Every folder tsctl writes says what it is in :data:`MARKER` (``tsctl-folder.json``):
its ``kind`` (``run``: a results folder of ``tsctl run``; ``sweep``: the folder of
``tsctl sweep``, with the sweep's identity), the tsctl version and the time it was
started (:func:`write_marker`, :func:`folder_kind`). A folder of an earlier tsctl,
without the marker, is recognised by its files.

While a command writes a folder it holds the folder's lock (:func:`folder_lock`), a
file ``.OUT.lock`` beside ``OUT`` locked with ``flock`` and naming its owner's PID, so
two writers never share one folder; the lock of a killed writer is released with its
process, and the next writer takes it over.

A run is written into a hidden sibling folder (:func:`staging_folder`) and renamed to
its name at the end (:func:`publish`). An existing folder is replaced only with
``force``, and only if it is empty or a results folder of tsctl run
(:func:`results_folder`); a sweep folder, a file, a link or any other folder is kept and
is an error. The check is made again when the run ends, so a run never replaces a
folder that appeared meanwhile.

Given a folder where it wants a file, a command says which file to give:
:func:`scenario_file` for ``tsctl run``, :func:`play_target` for ``tsctl play``.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import socket
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .._version import __version__
from ..exceptions import ConfigError, TsctlError

MARKER = "tsctl-folder.json"
"""The file naming what a folder tsctl writes is (:func:`write_marker`)."""
KINDS = {"run": "a results folder of tsctl run", "sweep": "a sweep folder of tsctl sweep"}
"""The kinds of folder tsctl writes, and how messages name them."""
FOREIGN = "foreign"
"""The kind :func:`folder_kind` gives a folder whose marker is not tsctl's."""


def write_marker(folder: Path, kind: str, **fields: Any) -> Path:
    """Write ``folder/tsctl-folder.json``: ``kind``, the tsctl version, the start, ``fields``."""
    data = {"kind": kind, "tsctl": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **fields}
    path = folder / MARKER
    temporary = folder / f".{MARKER}.writing"
    temporary.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    os.replace(temporary, path)
    return path


def read_marker(folder: Path) -> dict[str, Any] | None:
    """The marker of ``folder`` (``None`` if it has none); a bad one is a ConfigError."""
    path = folder / MARKER
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise ConfigError(f"{path} is not tsctl's folder marker ({error}); that folder is "
                          "not one tsctl can use: choose another folder") from None
    if not (isinstance(data, dict) and isinstance(data.get("kind"), str)):
        raise ConfigError(f"{path} is not tsctl's folder marker (no kind); choose another "
                          "folder")
    return data


def folder_kind(path: Path) -> str | None:
    """``"run"``, ``"sweep"``, :data:`FOREIGN` or ``None`` (no folder of tsctl).

    The marker's kind; for a folder of an earlier tsctl without one, ``sweep`` if it holds
    a sweep's ``runs.csv`` or ``summary.json``, ``run`` if it holds tsctl's
    ``summary.json`` of a run, or its ``scenario.toml`` (tsctl's header) beside ``*.npz``.
    """
    if path.is_symlink() or not path.is_dir():
        return None
    try:
        marker = read_marker(path)
    except ConfigError:
        return FOREIGN
    if marker is not None:
        return marker["kind"] if marker["kind"] in KINDS else FOREIGN
    try:
        data = json.loads((path / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        data = None
    if (path / "runs.csv").exists() or (isinstance(data, dict) and "table" in data):
        return "sweep"
    if isinstance(data, dict) and {"tsctl", "scenario", "controllers"} <= set(data):
        return "run"
    try:
        with open(path / "scenario.toml", encoding="utf-8", errors="replace") as stream:
            header = stream.readline()
    except OSError:
        return None
    return "run" if header.startswith("# tsctl ") and any(path.glob("*.npz")) else None


def enclosing_folder(path: Path) -> Path | None:
    """The nearest folder above ``path`` that tsctl wrote (it holds a marker), if any."""
    for parent in Path(path).absolute().parents:
        if (parent / MARKER).is_file():
            return parent
    return None


def check_not_nested(out: Path) -> None:
    """Raise unless ``out`` is outside every folder tsctl wrote (none holds another)."""
    outer = enclosing_folder(out)
    if outer is not None:
        what = KINDS.get(folder_kind(outer) or "", "a folder of tsctl")
        raise ConfigError(f"--out {out} is inside {outer}, {what}: a folder of tsctl is never "
                          "written into another; choose another --out")


def _inner_folder(path: Path) -> Path | None:
    """A folder of tsctl, or a writer's lock, anywhere below ``path``."""
    for found in path.rglob(MARKER):
        if found.parent != path:
            return found.parent
    return next(iter(path.rglob(".*.lock")), None)


def results_folder(path: Path) -> bool:
    """Whether ``path`` is a results folder of tsctl run, which ``force`` may replace."""
    return folder_kind(path) == "run"


def lock_path(out: Path) -> Path:
    """The lock file of folder ``out``: ``.OUT.lock`` beside it."""
    out = out.absolute()
    return out.parent / f".{out.name}.lock"


_HELD: dict[Path, list[int]] = {}  # lock file -> [descriptor, depth]: re-entrant in a process


@contextlib.contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Hold the lock of folder ``out`` for the block (re-entrant within this process).

    Raises :class:`~tsctl.exceptions.ConfigError` naming the owner if another live
    process holds it. A lock left by a process that is gone is taken over.
    """
    path = lock_path(out)
    held = _HELD.get(path)
    if held is not None:
        held[1] += 1
        try:
            yield
        finally:
            held[1] -= 1
        return
    fd = _acquire(path, out)
    _HELD[path] = [fd, 1]
    try:
        yield
    finally:
        del _HELD[path]
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)  # removed while still held: a newcomer makes a new one
        os.close(fd)


def _busy(out: Path, owner: str) -> ConfigError:
    return ConfigError(f"{out} is being written by another tsctl process ({owner or 'owner '}"
                       "unknown); wait for it to end, or choose another --out")


def _acquire(path: Path, out: Path) -> int:
    """Create and lock ``path``, write this process into it; return its descriptor."""
    try:
        import fcntl
    except ImportError:  # not POSIX: an exclusive file, stale when its PID is gone
        fcntl = None  # type: ignore[assignment]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise TsctlError(f"cannot write output folder {out}: {error.strerror or error}"
                         ) from error
    owner = f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%H:%M:%S')}"
    for _ in range(20):
        if fcntl is None:
            fd = _exclusive(path, out)
        else:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                text = os.read(fd, 200).decode(errors="replace").strip()
                os.close(fd)
                raise _busy(out, text) from None
            except OSError:  # a file system without flock
                os.close(fd)
                fd = _exclusive(path, out)
            else:
                try:  # the owner before may have removed it between our open and flock
                    same = os.fstat(fd).st_ino == os.stat(path).st_ino
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
        os.ftruncate(fd, 0)
        os.write(fd, f"{owner}\n".encode())
        return fd
    raise _busy(out, "")


def _exclusive(path: Path, out: Path) -> int:
    """The lock as a file created exclusively; one whose PID is gone (this host) is stale."""
    for _ in range(20):
        try:
            return os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            text = path.read_text(errors="replace").strip() if path.exists() else ""
            words = text.split()
            pid = int(words[1]) if len(words) > 3 and words[1].isdigit() else 0
            here = len(words) > 3 and words[3] == socket.gethostname()
            if pid and here and not _alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(path)
                continue
            raise _busy(out, text) from None
    raise _busy(out, "")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def check_target(out: Path, force: bool) -> None:
    """Raise unless ``out`` may be written: absent, or (with ``force``) replaceable.

    Never inside another folder of tsctl; never over one that holds another.
    """
    check_not_nested(out)
    if not (out.exists() or out.is_symlink()):
        return
    if folder_kind(out) == "sweep":
        raise ConfigError(f"output folder {out} is a sweep folder (written by tsctl sweep), "
                          "not a results folder of tsctl run: --force never replaces it; "
                          "choose another folder")
    if not force:
        raise ConfigError(f"output folder {out} exists; pass --force (force=True) to "
                          "replace it, or choose another folder")
    if out.is_dir() and not out.is_symlink() and not any(out.iterdir()):
        return
    inner = _inner_folder(out) if results_folder(out) else None
    if inner is not None:
        raise ConfigError(f"output folder {out} holds another folder of tsctl ({inner}), so "
                          "--force does not replace it: move that out first, or choose "
                          "another folder")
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


def scenario_file(path: Path) -> Path:
    """``path``, the scenario file of ``tsctl run``; a folder of tsctl says what to give."""
    if path.is_dir() and (path / "scenario.toml").is_file():
        raise ConfigError(f"scenario file {path} is a folder, not a file: to rerun the run "
                          f"it holds, give tsctl run {path / 'scenario.toml'} --out NEW_FOLDER")
    if path.is_dir() and (path / "sweep.toml").is_file():
        raise ConfigError(f"scenario file {path} is a folder, not a file: it is a sweep's; to "
                          f"complete it: tsctl sweep {path / 'sweep.toml'} --out {path} "
                          "--resume")
    return path


def play_target(path: Path) -> Path:
    """What ``tsctl play`` replays: a results folder of tsctl run, or one ``.npz`` file.

    A sweep folder is no results folder: the one-line error says how to replay a run.
    """
    if path.is_file() and path.suffix == ".npz":
        return path
    if folder_kind(path) == "sweep":
        saved = sorted((path / "runs").glob("*.npz"))
        example = saved[0] if saved else path / "runs" / "RUN_ID.npz"
        how = "" if saved else " (a sweep keeps them with --save-runs)"
        raise ConfigError(f"{path} is a sweep folder, not a run's results folder: replay one "
                          f"of its saved runs with tsctl play {example}{how}; the run ids are "
                          f"in {path / 'runs.csv'}")
    if path.is_file():
        raise ConfigError(f"{path} is a file, not a results folder: give the folder tsctl run "
                          "wrote, or one result file (.npz)")
    if not (path / "summary.json").is_file():
        saved = sorted(path.glob("*.npz")) if path.is_dir() else []
        hint = f"; give one of its result files, e.g. tsctl play {saved[0]}" if saved else ""
        raise ConfigError(f"{path} is not a results folder of tsctl run (no summary.json)"
                          f"{hint}")
    return path
