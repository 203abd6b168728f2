"""Where a model update runs: at once (simulation) or on a worker thread (a real-time loop).

The adaptation (:class:`tsctl.identification.Adaptation`) splits its work in two. The
control loop, every step, pushes the measurement and the applied command
(:meth:`~tsctl.identification.Identifier.push`, a copy) and, every ``update_period``,
submits a job; everything else (the samples' regressors, the information update, the
solve, the physical mode, the evidence, the controller's viable-set refresh) is the
job, a pure function of what was pushed up to the job's step. Its result, the new
model, is swapped in at a step boundary (:meth:`Adaptation.land`), never half-made.

An updater runs the jobs:

- :class:`InlineUpdater` (the default, and :func:`tsctl.simulate`'s): runs the job when
  it is submitted; the adaptation holds the result until its landing step
  ``k + latency``, so that a simulated run is deterministic and uses each model exactly
  when the threaded loop would.
- :class:`ThreadedUpdater`: runs the jobs on one daemon worker thread, for a real-time
  loop (:meth:`Adaptation.threaded`). Between jobs it runs an idle task every
  ``interval`` seconds: the adaptation's takes the regression samples due so far, so that
  a job finds at most the last few left. The job's arithmetic is compiled with ``nogil``
  (:mod:`.kernels`, :mod:`tsctl.planning.viable_kernels`), so it runs in parallel with
  the loop; only Pinocchio's regressor calls and the job's own Python hold the GIL, a
  few microseconds at a time (the loop sets a short switch interval, see
  :func:`realtime_thread_settings`).
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

SWITCH_INTERVAL = 5e-5  # [s] the interpreter's thread switch interval during a real-time loop


class InlineUpdater:
    """Runs each job when it is submitted (deterministic; the result is ready at once)."""

    threaded = False

    def submit(self, job: Callable[[], Any]) -> None:
        """Run ``job`` now and keep its result."""
        self._result = job()
        self._ready = True

    def poll(self) -> tuple[bool, Any]:
        """``(ready, result)`` of the job submitted last (the result is taken)."""
        ready, result = getattr(self, "_ready", False), getattr(self, "_result", None)
        self._ready, self._result = False, None
        return ready, result

    def close(self) -> None:
        """Nothing to stop."""


class ThreadedUpdater:
    """Runs the jobs on a worker thread, one at a time, in the order submitted.

    :meth:`submit` never blocks; :meth:`poll` tells whether the job submitted last is
    done. An exception in a job (or in an idle task since the last job) is kept and
    raised by the next :meth:`poll`, in the loop's thread.

    Parameters
    ----------
    idle:
        A task the worker runs between jobs, never during one (``None``: none).
    interval:
        Time [s] between idle tasks while no job is waiting.
    """

    threaded = True

    def __init__(self, idle: Callable[[], Any] | None = None, interval: float = 0.01) -> None:
        self._idle, self._interval = idle, float(interval)
        self.idle_runs = 0  # idle tasks run so far
        self._wake = threading.Condition()
        self._job: Callable[[], Any] | None = None
        self._done = False
        self._result: Any = None
        self._error: BaseException | None = None
        self._closing = False
        self._thread = threading.Thread(target=self._run, name="tsctl-model-update",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        idle_error: BaseException | None = None
        while True:
            with self._wake:
                if self._job is None and not self._closing:
                    self._wake.wait(self._interval if self._idle is not None else None)
                if self._closing:
                    return
                job = self._job
            if job is None:  # no job within the interval: the idle task
                if self._idle is not None and idle_error is None:
                    try:
                        self._idle()
                    except BaseException as failure:  # noqa: BLE001  (to the next job's poll)
                        idle_error = failure
                    self.idle_runs += 1
                continue
            try:
                if idle_error is not None:
                    raise idle_error
                result, error = job(), None
            except BaseException as failure:  # noqa: BLE001  (handed to the loop's thread)
                result, error = None, failure
            idle_error = None
            with self._wake:
                self._result, self._error, self._done, self._job = result, error, True, None
                self._wake.notify_all()

    def submit(self, job: Callable[[], Any]) -> None:
        """Hand ``job`` to the worker (the last one must have been polled done)."""
        with self._wake:
            if self._job is not None:
                raise RuntimeError("a model update is still running")
            self._job, self._done = job, False
            self._wake.notify_all()

    def poll(self) -> tuple[bool, Any]:
        """``(done, result)`` of the job submitted last, without waiting."""
        if not self._done:
            return False, None
        with self._wake:
            self._done = False
            result, error, self._result, self._error = self._result, self._error, None, None
        if error is not None:
            raise error
        return True, result

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the job submitted last is done (tests, a loop's shutdown)."""
        with self._wake:
            return self._wake.wait_for(lambda: self._job is None, timeout)

    def close(self) -> None:
        """Stop the worker once its job (if any) is done."""
        with self._wake:
            self._closing = True
            self._wake.notify_all()
        self._thread.join(timeout=5.0)


@contextlib.contextmanager
def realtime_thread_settings() -> Iterator[None]:
    """Settings of a real-time loop beside a worker thread, restored on exit.

    - The interpreter's switch interval is :data:`SWITCH_INTERVAL` instead of 5 ms:
      when the loop's thread wakes up, a worker holding the GIL in Python code yields
      within that time, not 5 ms later.
    - numpy's and scipy's BLAS pools are limited to one thread (threadpoolctl, when
      installed): a BLAS call anywhere in the process (a user's callback, a plot) then
      never waits on a busy core. tsctl's own loop makes no BLAS call.
    """
    previous = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL)
    limits: Any = contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: tsctl's step itself makes no BLAS call
        pass
    else:
        limits = threadpool_limits(limits=1, user_api="blas")
    try:
        with limits:
            yield
    finally:
        sys.setswitchinterval(previous)
