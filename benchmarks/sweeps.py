"""Benchmarks of the sweep machinery: runs per second, parallel efficiency, overhead.

Not a test: it reports numbers. The sweep is the paper's experiment (10-s runs of the
2-DOF arm) with a random plant mass scale, uniform in [0.8, 1.6], under the classical
and the time-scaling controllers. For each worker count it reports the whole wall time,
the start-up (expansion, kernel warm-up, cluster start) and the rate of the runs after
it; parallel efficiency is rate(2 workers) / (2 rate(1 worker)). The per-run overhead
is the sweep's time per run on one worker minus a bare :func:`tsctl.simulate` call of
the same runs, split into what a worker spends around ``simulate`` (scenario parsing,
robot loading, reference checks, metrics: the median ``wall_s`` of the table against
the median bare call of its first runs) and the rest (Dask scheduling,
transfer, the table). On a shared machine the split is only as good as the load is
steady between the bare calls and the sweep.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from tsctl.model_error import estimate_and_plant
from tsctl.scenario import build_reference, from_dict, load_estimate, make_controller, resolve
from tsctl.simulate import simulate
from tsctl.sweep.execute import execute
from tsctl.sweep.expand import expand
from tsctl.sweep.parse import parse_sweep
from tsctl.sweep.spec import Run, SweepSpec
from tsctl.sweep.table import TABLE_NAME, read_rows

BARE_RUNS = 20  # runs timed as bare simulate calls (the first ones of the sweep)


def paper_sweep(runs: int, duration: float = 10.0, adaptive: bool = False) -> SweepSpec:
    """The benchmark's sweep: ``runs`` runs (half per controller) of ``duration`` s.

    ``adaptive``: ``runs`` runs of ``lookahead --adapt`` instead (the paper's experiment
    with its gains, the plant's mass scale at random).
    """
    if adaptive:
        return parse_sweep({"name": f"bench-adaptive-{runs}", "seed": 1,
                            "set": {"run.duration": duration, "run.adapt": True,
                                    "controller": "lookahead"},
                            "random": {"n": max(runs, 1),
                                       "model_error.mass_scale": {"uniform": [0.8, 1.6]}}})
    return parse_sweep({"name": f"bench-{runs}", "seed": 1,
                        "set": {"run.duration": duration},
                        "random": {"n": max(runs // 2, 1),
                                   "model_error.mass_scale": {"uniform": [0.8, 1.6]}}})


def bare_seconds(runs: list[Run]) -> float:
    """Median wall time [s] of :func:`tsctl.simulate` alone on these runs (built untimed)."""
    walls = []
    for run in runs:
        scenario = from_dict(run.scenario)
        robot = load_estimate(scenario)
        resolved = resolve(scenario, robot)
        reference = build_reference(resolved, robot)
        estimate, plant = estimate_and_plant(robot, resolved.model_error)
        controller = make_controller(run.controller, estimate, reference, resolved)
        start = time.perf_counter()
        simulate(controller, plant, duration=resolved.duration, substeps=resolved.substeps)
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def bench_sweep(runs: int = 200, workers: tuple[int, ...] = (1, 2),
                duration: float = 10.0, adaptive: bool = False) -> dict[str, Any]:
    """Sweep throughput on each worker count, parallel efficiency and per-run overhead."""
    spec = paper_sweep(runs, duration, adaptive)
    planned = expand(spec)
    bare_seconds(planned[:2])  # warm-up: compiled kernels loaded
    bare = bare_seconds(planned[:BARE_RUNS])
    out: dict[str, Any] = {"runs": len(planned), "duration_s": duration,
                           "bare_simulate_s": bare, "by_workers": {}}
    for count in workers:
        with tempfile.TemporaryDirectory() as folder:
            outcome = execute(spec, Path(folder), workers=count)
            walls = [float(r["wall_s"]) for r in read_rows(Path(folder) / TABLE_NAME)]
        running = outcome.wall_s - outcome.startup_s
        out["by_workers"][count] = {
            "wall_s": outcome.wall_s, "startup_s": outcome.startup_s,
            "runs_per_s": len(planned) / running, "runs_per_s_with_startup":
                len(planned) / outcome.wall_s,
            "worker_run_s": statistics.median(walls)}
    if 1 in out["by_workers"]:
        one = out["by_workers"][1]
        per_run = 1.0 / one["runs_per_s"]
        out["overhead_per_run_s"] = per_run - bare
        out["overhead_in_worker_s"] = one["worker_run_s"] - bare
        out["overhead_dask_table_s"] = per_run - one["worker_run_s"]
        if 2 in out["by_workers"]:
            out["parallel_efficiency"] = out["by_workers"][2]["runs_per_s"] / (
                2.0 * one["runs_per_s"])
    return out
