"""Where numba keeps tsctl's compiled kernels: a user cache folder, never the sources.

tsctl's kernels are compiled with ``@njit(cache=True)``. By default numba writes the
cache (``*.nbi``, ``*.nbc``) into ``__pycache__`` beside the sources. For a regular
install that is ``site-packages/tsctl/``, and those files are not in pip's record: an
uninstall (``pip install -e .`` over ``pip install .``) leaves a ``site-packages/tsctl``
folder of cache files behind, which Python then imports as an empty namespace package
that shadows the editable install (``cannot import name '__version__' from 'tsctl'``).

:func:`use_user_cache` points numba at a folder of the user's instead, before numba
compiles anything (it runs when this module is imported, first thing in ``import tsctl``):

1. an existing ``NUMBA_CACHE_DIR`` is kept as it is;
2. else ``$XDG_CACHE_HOME/tsctl/numba/KEY`` (default ``~/.cache/tsctl/numba/KEY``)
   on Linux, ``~/Library/Caches/tsctl/numba/KEY`` on macOS,
   ``%LOCALAPPDATA%\\tsctl\\numba\\KEY`` on Windows (``KEY``: :func:`kernel_key`);
3. if that folder cannot be created or written, ``<tmp>/tsctl-<user>/numba/KEY``.

Numba stores each source folder's kernels under a sub-folder named after that source
folder, so two installs (a venv and an editable checkout) never share cache entries.

Numba checks a cached kernel against its own file only, while a kernel calling another
module's kernel compiles that one in: after a change of ``control/kernels.py`` alone the
cached look-ahead step (``control/lookahead_kernels.py``) would still run the old
tracking law. The folder of 2. and 3. is therefore one per version of the kernels' sources
(:func:`kernel_key`, a hash of every module of tsctl that compiles a kernel): a changed
kernel recompiles every kernel once. An ``NUMBA_CACHE_DIR`` of the user's is theirs to
clear.
"""

from __future__ import annotations

import getpass
import hashlib
import os
import sys
import tempfile
from pathlib import Path

ENV = "NUMBA_CACHE_DIR"


def user_cache_dir() -> Path:
    """The per-user cache folder of tsctl's numba kernels (see the module docstring)."""
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "tsctl" / "numba"


def kernel_key(package: Path | None = None) -> str:
    """A short hash of the sources of every module of ``package`` (tsctl) that uses numba.

    Parameters
    ----------
    package:
        The package folder; default: tsctl's own.
    """
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent if package is None else package
    for file in sorted(root.rglob("*.py")):
        source = file.read_bytes()
        if b"numba" in source:
            digest.update(file.relative_to(root).as_posix().encode() + b"\0" + source)
    return digest.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def _fallback_dir() -> Path:
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no user name (a container without passwd entry)
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"tsctl-{user}" / "numba"


def use_user_cache() -> str:
    """Set ``NUMBA_CACHE_DIR`` unless it is set already; return the folder in use.

    If numba was imported before tsctl, its configuration is updated too (numba reads
    ``config.CACHE_DIR`` each time it locates a cache).
    """
    folder = os.environ.get(ENV)
    if not folder:
        key = kernel_key()
        path = user_cache_dir() / key
        if not _writable(path):
            path = _fallback_dir() / key
        folder = str(path)
        os.environ[ENV] = folder
    numba = sys.modules.get("numba")
    if numba is not None:
        config = sys.modules.get("numba.core.config")
        if config is not None and not getattr(config, "CACHE_DIR", ""):
            config.CACHE_DIR = folder  # type: ignore[attr-defined]  # read when a kernel compiles
    return folder


use_user_cache()  # on import, before any kernel module imports numba
