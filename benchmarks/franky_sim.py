"""franky-sim, the MuJoCo FR3 behind libfranka's protocol, as a subprocess on 127.0.0.1.

:class:`Server` starts ``franky-sim -s mujoco --hostname 127.0.0.1`` (headless), waits
for the line that says it accepts clients, and stops by its PID (SIGINT, then SIGKILL).
The ports of franky-sim (1337, 1338) are fixed, so one server runs per loopback address:
:func:`machine_lock` keeps the tests and benchmarks of every process on this machine to
one server at a time. Everything talks to 127.0.0.1 only. Used by ``tests/test_hardware.py``
and :mod:`benchmarks.robot_loop`.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

HOST = "127.0.0.1"
PORT = 1337  # libfranka's command port, fixed in franky-sim and libfranka
READY = "Connect to the server using"
LOCK = Path(tempfile.gettempdir()) / "tsctl-franky-sim.lock"
START_TIMEOUT = 60.0  # [s] mujoco and pinocchio imports on a loaded machine
SERVER = ("import sys; from franky_sim.run_server import main; sys.argv[0] = 'franky-sim'; "
          "main()")


def port_open(host: str = HOST, port: int = PORT) -> bool:
    """Whether something accepts TCP connections on ``host:port``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.settimeout(0.5)
        return sock.connect_ex((host, port)) == 0


@contextlib.contextmanager
def machine_lock() -> Iterator[None]:
    """Hold the lock of the franky-sim servers of this machine (one server per address)."""
    with open(LOCK, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _die_with_parent() -> None:  # Linux: the server gets SIGTERM if its parent dies
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class Server:
    """A running franky-sim: ``proc`` (its PID is ``proc.pid``) and the lines it printed."""

    def __init__(self) -> None:
        started = time.monotonic()
        self.proc = subprocess.Popen(
            [sys.executable, "-c", SERVER, "-s", "mujoco", "--hostname", HOST],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1,
            env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True,
            preexec_fn=_die_with_parent)
        self.lines: list[str] = []
        ready = threading.Event()

        def pump() -> None:  # keep reading, so the server never blocks on a full pipe
            assert self.proc.stdout is not None
            for line in self.proc.stdout:
                self.lines.append(line.rstrip())
                if READY in line:
                    ready.set()

        threading.Thread(target=pump, daemon=True).start()
        while not ready.wait(0.05):
            if self.proc.poll() is not None or time.monotonic() - started > START_TIMEOUT:
                self.stop()
                raise RuntimeError("franky-sim did not start:\n" + "\n".join(self.lines))
        self.ready_after = time.monotonic() - started

    def kill(self) -> None:
        """SIGKILL: the server dies at once, as a robot whose network goes away."""
        os.kill(self.proc.pid, signal.SIGKILL)

    def stop(self) -> None:
        """Stop the server by its PID: SIGINT (its clean shutdown), then SIGKILL."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(5.0)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
