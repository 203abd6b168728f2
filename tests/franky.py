"""franky-sim for the tests: :func:`franky_server`, skipped with the reason where it cannot run.

The server itself is :class:`benchmarks.franky_sim.Server` (a subprocess on 127.0.0.1,
stopped by its PID); here it is started for a block and stopped afterwards, also when
the test fails, under the machine's lock of franky-sim servers.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import pytest

from benchmarks.franky_sim import HOST, PORT, Server, machine_lock, port_open

__all__ = ["HOST", "franky_server", "machine_lock", "need_franka", "port_open"]


def need_franka() -> None:
    """Skip, saying why, unless pylibfranka and franky-sim import (``tsctl[franka]``)."""
    for module, how in (("pylibfranka", "pip install 'tsctl[franka]'"),
                        ("franky_sim", "pip install franky-sim")):
        try:
            __import__(module)
        except Exception as error:  # not installed, or a wheel that does not load here
            pytest.skip(f"{module} is not usable here ({type(error).__name__}: {error}); "
                        f"install it with {how} to run the tests against franky-sim")


@contextlib.contextmanager
def franky_server() -> Iterator[Server]:
    """A franky-sim on 127.0.0.1 for the block, stopped afterwards whatever happens."""
    need_franka()
    with machine_lock():
        if port_open():
            pytest.skip(f"another process serves {HOST}:{PORT} (a franky-sim not started by "
                        "these tests?); it is left alone")
        server = Server()
        try:
            yield server
        finally:
            server.stop()
