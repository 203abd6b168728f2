"""The model update's runners: at once (simulation) or on a worker thread (a real-time loop)."""

import threading
import time

import pytest

from tsctl.identification.updater import InlineUpdater, ThreadedUpdater


def _wait_done(worker: ThreadedUpdater, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, result = worker.poll()
        if ready:
            return result
        time.sleep(1e-3)
    raise AssertionError("the job did not finish")


def test_inline_runs_the_job_at_once():
    """The inline runner has the result at once, and hands it over only once."""
    runner = InlineUpdater()
    runner.submit(lambda: 42)
    assert runner.poll() == (True, 42)
    assert runner.poll() == (False, None)


def test_the_worker_runs_its_idle_task_between_jobs_never_during_one():
    """The idle task runs while no job waits, and never while a job runs."""
    busy = threading.Event()
    overlaps = []

    def idle():
        overlaps.append(busy.is_set())

    def job():
        busy.set()
        time.sleep(0.02)
        busy.clear()
        return "done"

    worker = ThreadedUpdater(idle, interval=1e-3)
    try:
        time.sleep(0.02)
        before = worker.idle_runs
        assert before > 0
        worker.submit(job)
        assert _wait_done(worker) == "done"
        time.sleep(0.02)
        assert worker.idle_runs > before
    finally:
        worker.close()
    assert overlaps and not any(overlaps)


def test_an_idle_failure_reaches_the_loop_at_the_next_job():
    """An exception in the idle task is raised by the next job's poll, in the loop's thread."""
    failures = []

    def idle():
        if not failures:  # the first run fails, the next ones do not
            failures.append(1)
            raise ValueError("a catch-up failed")

    worker = ThreadedUpdater(idle, interval=1e-3)
    try:
        time.sleep(0.02)
        worker.submit(lambda: "never handed over")
        with pytest.raises(ValueError, match="a catch-up failed"):
            _wait_done(worker)
        runs = worker.idle_runs
        worker.submit(lambda: "next")  # the failure is reported once
        assert _wait_done(worker) == "next"
        time.sleep(0.02)
        assert worker.idle_runs > runs  # and the idle task runs again
    finally:
        worker.close()


def test_without_an_idle_task_the_worker_waits_for_jobs():
    """A worker without an idle task runs nothing between jobs."""
    worker = ThreadedUpdater()
    try:
        time.sleep(0.01)
        worker.submit(lambda: 7)
        assert _wait_done(worker) == 7
        assert worker.idle_runs == 0
    finally:
        worker.close()
