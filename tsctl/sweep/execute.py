"""Running a sweep on Dask: every run a task, every finished run a row on disk at once.

By default the runs go to an in-process :class:`dask.distributed.LocalCluster` with
one single-threaded worker process per core; ``scheduler`` sends them to an existing
cluster instead (``dask scheduler`` and ``dask worker``, see ``docs/sweeps.md``). The
client appends each row to the table as its run completes, in completion order, and
sorts the table by run index at the end. With ``resume`` the runs already in the table
are skipped. Ctrl-C or SIGTERM cancels the runs not yet done and raises
:class:`~tsctl.exceptions.SweepInterrupted`; the finished rows stay on disk.

Before the cluster starts, the client performs each controller's first run for a few
milliseconds, so that numba compiles the kernels once and writes its on-disk cache; each
worker then does the same before the runs are submitted, loading the compiled code from
that cache (on the same machine) rather than each compiling it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import os
import signal
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, MissingExtra, SweepInterrupted, Terminated, TsctlError
from ..result import Metrics
from ..run_size import check_memory
from ..scenario import Scenario
from ..scenario.folder import folder_lock
from .expand import base_scenario, expand
from .folder import claim
from .spec import Run, SweepSpec
from .table import TABLE_NAME, Table, columns, finished_ids
from .task import Task, one_line, run_one

WARM_UP_DURATION = 0.005  # [s] of each controller's first run, to compile the kernels
_FIRST = 64  # runs searched for each controller's first one
CONNECT_TIMEOUT = 10.0  # [s] to reach an existing scheduler and hear it answer
WORKER_TIMEOUT = 120.0  # [s] for the first worker of a scheduler, or the local cluster's
WORKERS_PER_CORE = 8  # local worker processes per core above which --workers is refused
WORKER_BYTES = 300e6  # [bytes] memory of one local worker process (Dask, numba, Pinocchio)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What :func:`execute` did: runs skipped (already in the table) and run, wall times.

    ``wall_s`` is the whole call; ``startup_s`` the part before the first run was
    submitted (expansion, warm-up, cluster start).
    """

    total: int
    skipped: int
    ran: int
    wall_s: float
    workers: int
    scheduler: str
    startup_s: float = 0.0


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_workers(workers: int | None, scheduler: str | None) -> None:
    """Raise :class:`~tsctl.exceptions.ConfigError` for a ``--workers`` this sweep cannot use.

    At least 1; for the local cluster only; at most :data:`WORKERS_PER_CORE` per core
    and as many processes as the memory available holds (:data:`WORKER_BYTES` each).
    """
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None:
        raise ConfigError("--workers applies to the local cluster only; a --scheduler has "
                          "its own workers (dask worker ADDRESS)")
    cores = default_workers()
    limit = WORKERS_PER_CORE * cores
    if workers > limit:
        raise ConfigError(f"--workers {workers} is more than {WORKERS_PER_CORE} worker "
                          f"processes per core of this machine ({cores} cores): give at "
                          f"most {limit}, or use a cluster (--scheduler)")
    check_memory(f"--workers {workers}: {workers} worker processes", workers * WORKER_BYTES,
                 "give fewer --workers")


def metric_names() -> tuple[str, ...]:
    """The metrics of ``metrics.json``, one table column each."""
    return tuple(f.name for f in dataclasses.fields(Metrics))


def execute(spec: SweepSpec, out: Path, *, scheduler: str | None = None,
            workers: int | None = None, resume: bool = False, save_runs: bool = False,
            progress: bool = False, source: Path | None = None) -> Outcome:
    """Run the sweep's runs missing from ``out/runs.csv``; the table ends sorted.

    ``out`` is locked meanwhile and must be empty, new, or this sweep's folder
    (:func:`tsctl.sweep.folder.claim`, which copies ``source``, the sweep file, there).
    """
    check_workers(workers, scheduler)
    base = base_scenario(spec)
    runs = expand(spec, base)
    with folder_lock(out):
        claim(out, spec, runs, source)
        return _execute(spec, out, runs, base, scheduler, workers, resume, save_runs, progress)


def _execute(spec: SweepSpec, out: Path, runs: list[Run], base: Scenario,
             scheduler: str | None, workers: int | None, resume: bool, save_runs: bool,
             progress: bool) -> Outcome:
    path = out / TABLE_NAME
    done = finished_ids(path)
    if done and not resume:
        raise ConfigError(f"{out} already holds a sweep table; pass --resume to complete "
                          "it, or choose another --out")
    known = {run.run_id for run in runs}
    stray = [run_id for run_id in done if run_id not in known]
    if stray:
        raise ConfigError(f"{path} holds {len(stray)} runs that this sweep does not define "
                          "(another sweep file wrote it); choose another --out")
    table = Table(path, columns(spec.axis_keys, metric_names()))
    todo = [run for run in runs if run.run_id not in done]
    npz = out / "runs" if save_runs else None
    if npz is not None:
        npz.mkdir(parents=True, exist_ok=True)
    task = Task(str(base.base_dir) if base.base_dir else None, spec.success,
                str(npz.resolve()) if npz is not None else None)
    start = time.perf_counter()
    count, ready = workers or default_workers(), start
    if todo:
        count, ready = _run_all(todo, task, table, scheduler, count, progress, len(runs),
                                len(done))
    table.sort()
    return Outcome(len(runs), len(done), len(todo), time.perf_counter() - start,
                   count, scheduler or "local", ready - start)


def _run_all(todo: Sequence[Run], task: Task, table: Table, scheduler: str | None,
             workers: int, progress: bool, total: int, done: int) -> tuple[int, float]:
    """Submit every run, append rows as they complete; workers used, time of submission."""
    distributed = _distributed()
    if scheduler is not None:
        probe_scheduler(scheduler)  # before anything waits on it
    warm_up(todo, task)
    with _client(distributed, scheduler, workers) as client, _sigterm_as_interrupt():
        _wait_for_workers(client, scheduler, workers)
        client.run(warm_up, todo[:_FIRST], task)  # each worker loads the compiled kernels
        ready = time.perf_counter()
        token = uuid.uuid4().hex[:8]
        futures = {client.submit(run_one, run, task, key=f"tsctl-{run.run_id}-{token}",
                                 pure=False): run for run in todo}
        bar = _bar(total, done, progress)
        try:
            for future in distributed.as_completed(futures):
                if future.cancelled():  # not by us: the scheduler went away, or cancelled it
                    raise _lost(future, scheduler, done, total, table)
                table.append(_row(future, futures[future]))
                done += 1
                if bar is not None:
                    bar.update()
        except KeyboardInterrupt as stop:  # Ctrl-C, or SIGTERM (Terminated)
            client.cancel(list(futures))
            raise SweepInterrupted(done, total, str(table.path),
                                   terminated=isinstance(stop, Terminated)) from None
        finally:
            if bar is not None:
                bar.close()
        return len(client.scheduler_info().get("workers", {})) or workers, ready


def _lost(future: Any, scheduler: str | None, done: int, total: int, table: Table
          ) -> TsctlError:
    """The error of a run cancelled by the cluster (no run's fault, so no row of it)."""
    try:
        future.result()
        why = "cancelled"
    except Exception as error:  # noqa: BLE001 - its reason, whatever the cluster says
        why = getattr(error, "reason", None) or one_line(error)
    where = f"the Dask scheduler at {scheduler}" if scheduler else "the local cluster"
    return TsctlError(f"{where} stopped the sweep ({why}); {done} of {total} runs are kept "
                      f"in {table.path}: finish it with --resume once the cluster is back")


def _row(future: Any, run: Run) -> dict[str, Any]:
    """The row a task returned, or an error row if the task itself failed (lost worker)."""
    try:
        row: dict[str, Any] = future.result()
        return row
    except Exception as error:  # noqa: BLE001 - the worker died; the run is an error row
        return {"run": run.index, "run_id": run.run_id, "point": run.point,
                "sample": run.sample, "controller": run.controller, "seed": run.seed,
                **dict(run.values), "status": "error", "success": False,
                "reason": f"{type(error).__name__}: {one_line(error)}"}


def warm_up(runs: Sequence[Run], task: Task) -> None:
    """Run each controller's first run for a few milliseconds here, compiling its kernels.

    In the client this compiles the kernels and writes numba's on-disk cache; on each
    worker (``Client.run``) it loads them from that cache before the runs start.
    """
    first: dict[str, Run] = {}
    for run in runs:
        first.setdefault(run.controller, run)
    for run in first.values():
        scenario = {**run.scenario, "run": {**run.scenario.get("run", {}),
                                            "duration": WARM_UP_DURATION}}
        run_one(dataclasses.replace(run, scenario=scenario), dataclasses.replace(
            task, npz_dir=None))


def _distributed() -> Any:
    try:
        import dask.distributed as distributed
    except ImportError:
        raise MissingExtra("dask.distributed", "sweep") from None
    return distributed


@contextlib.contextmanager
def _client(distributed: Any, scheduler: str | None, workers: int) -> Iterator[Any]:
    """A client of the scheduler at ``scheduler``, or of a new local cluster.

    The local scheduler sends every run to a worker at once (``worker-saturation``
    infinite): the runs are independent and alike, so queueing them on the workers
    saves a scheduler round trip between runs, and work stealing evens out the rest.
    """
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as error:
            raise TsctlError(f"cannot reach the Dask scheduler at {scheduler}: "
                             f"{one_line(error)}") from None
        with _quiet_dask(), client:  # quiet until the client has closed
            yield client
        return
    import dask

    with dask.config.set({"distributed.scheduler.worker-saturation": math.inf}):
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)
    with cluster, distributed.Client(cluster) as client:
        client.run(_ignore_interrupts)
        yield client


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Raise :class:`~tsctl.exceptions.TsctlError` unless ``address`` is a Dask scheduler.

    Connects with Dask's own protocol and asks the server who it is (``identity``),
    all within ``timeout`` [s]: an address that does not answer, answers in another
    protocol (an HTTP server) or sends what Dask cannot read is one line, never a hang
    or an allocation of what garbage reads as a frame length. Runs in a thread of its
    own, so that it works beside a running event loop too.
    """
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    async def ask() -> Any:
        from distributed.comm import connect

        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def run() -> Any:
        return asyncio.run(asyncio.wait_for(ask(), timeout))

    where = f"--scheduler {address}"
    with ThreadPoolExecutor(1) as pool:
        try:
            reply = pool.submit(run).result(timeout + 5.0)
        except (asyncio.TimeoutError, TimeoutError):
            raise TsctlError(f"{where} is not a Dask scheduler: no answer in Dask's protocol "
                             f"within {timeout:g} s (an HTTP server? give the scheduler's "
                             "tcp://HOST:PORT that `dask scheduler` prints)") from None
        except ValueError as error:  # a malformed address
            raise TsctlError(f"{where}: {one_line(error)}; give tcp://HOST:PORT") from None
        except OSError as error:
            raise TsctlError(f"cannot reach the Dask scheduler at {address}: "
                             f"{one_line(error)}") from None
        except Exception as error:  # noqa: BLE001 - what it sent is not Dask's protocol
            raise TsctlError(f"{where} is not a Dask scheduler: what it sent is not Dask's "
                             f"protocol ({type(error).__name__})") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise TsctlError(f"{where} is not a Dask scheduler: it answered as "
                         f"{reply.get('type') if isinstance(reply, dict) else 'something else'}"
                         "; give the scheduler's address")


def _wait_for_workers(client: Any, scheduler: str | None, workers: int) -> None:
    """Wait (at most :data:`WORKER_TIMEOUT`) for the local workers, or a cluster's first."""
    try:
        client.wait_for_workers(1 if scheduler else workers, timeout=WORKER_TIMEOUT)
    except TimeoutError:
        if scheduler is None:
            raise TsctlError(f"the local cluster did not start its {workers} workers within "
                             f"{WORKER_TIMEOUT:g} s; give fewer --workers") from None
        raise TsctlError(f"the Dask scheduler at {scheduler} has no worker (none joined "
                         f"within {WORKER_TIMEOUT:g} s): start one with `dask worker "
                         f"{scheduler}`") from None


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's own log lines off (a lost scheduler's reconnect errors): tsctl says it once.

    Dask configures its loggers with their own stderr handlers (``distributed``,
    ``distributed.client``, ...); each logger under ``distributed`` is silenced, and
    restored after.
    """
    loggers = [logging.getLogger(name) for name in
               ["distributed", *logging.root.manager.loggerDict]
               if name == "distributed" or name.startswith("distributed.")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


def _ignore_interrupts() -> None:
    """On a local worker: leave Ctrl-C to the client, which stops the cluster cleanly.

    Ctrl-C reaches every process of the terminal's process group, the local workers
    included; without this each would print a traceback as it dies.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into :class:`~tsctl.exceptions.Terminated` while the sweep runs.

    (Main thread only.) It is a KeyboardInterrupt, so the sweep stops as on Ctrl-C, and
    :class:`~tsctl.exceptions.SweepInterrupted` says which of the two stopped it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise Terminated

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _bar(total: int, done: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=done, unit="run", desc="sweep", leave=False)
