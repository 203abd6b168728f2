"""The benchmarks' command line: ``python -m benchmarks`` (or ``python scripts/bench.py``).

Benchmarks of the control step, the plant step and the closed loop. Not a test: it
reports numbers, never fails on a slow machine. Every figure is the median (with
quartiles, min and max) of several samples, each sample the mean of many calls timed
with :func:`time.perf_counter_ns` after a warm-up. In the same run it measures the
*floor*, the cost from Python of the Pinocchio calls a step cannot avoid: one RNEA plus
one CRBA of the estimated model for a controller step, one ABA for a plant step. Each
figure is also given as a ratio to its floor. ``--write-docs`` rewrites the generated
blocks of ``docs/performance.md`` of this checkout. See ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from tsctl.exceptions import ConfigError

from .adaptive import adaptive_report
from .cases import (
    FULL,
    LONG_CHAINS,
    QUICK,
    ROBOTS,
    TARGET_PARALLEL_EFFICIENCY,
    TARGET_REAL_TIME_FACTOR,
    TARGET_SCENARIO_REAL_TIME_FACTOR,
    TARGET_STEP_FLOOR_RATIO,
    TARGET_STEP_NS,
    TARGET_SWEEP_WALL_S,
    Settings,
)
from .report import (
    ADAPTIVE_BEGIN,
    ADAPTIVE_END,
    RESULTS_BEGIN,
    RESULTS_END,
    SWEEPS_BEGIN,
    SWEEPS_END,
    adaptive_block,
    format_adaptive,
    format_lookahead,
    format_report,
    results_block,
    splice_doc,
    sweeps_block,
    write_json,
)
from .runs import bench_observer, bench_run, bench_scenarios
from .steps import bench_robot, bench_viable, lookahead_report
from .timing import machine


def run(settings: Settings = FULL, long_chains: bool = True,
        progress: Callable[[str], None] | None = None, sweeps: bool = False) -> dict[str, Any]:
    """Every benchmark; the JSON-ready report.

    Keys: ``machine``, ``settings``, ``robots`` (label -> :func:`bench_robot`), ``runs``
    (label -> :func:`bench_run`, Panda and the 2-DOF arm), ``scenarios`` (every shipped
    scenario's closed loop, :func:`bench_scenarios`), with ``sweeps`` also ``sweep``
    (:func:`benchmarks.sweeps.bench_sweep`: a 200-run paper sweep on 1 and 2 workers)
    and ``sweep_1000`` (1,000 runs on 2 workers), ``targets``.
    """
    say = progress or (lambda _: None)
    report: dict[str, Any] = {"machine": machine(), "settings": settings.__dict__.copy(),
                              "robots": {}, "runs": {}}
    report["settings"]["durations"] = list(settings.durations)
    benches = ROBOTS + (LONG_CHAINS if long_chains else ())
    for bench in benches:
        say(f"steps: {bench.label}")
        report["robots"][bench.label] = bench_robot(bench, settings)
    for bench in ROBOTS:
        say(f"closed loop: {bench.label}")
        report["runs"][bench.label] = bench_run(bench, settings)
    say("viable set: panda")
    report["viable"] = bench_viable(settings)
    say("closed loop: the state observer")
    report["observer"] = {bench.label: bench_observer(bench, settings)
                          for bench in ROBOTS if bench.label in ("citedi_2dof", "panda")}
    say("closed loop: shipped scenarios")
    report["scenarios"] = bench_scenarios(settings)
    if sweeps:
        _bench_sweeps(report, settings, say)
    panda, panda_run = report["robots"]["panda"], report["runs"]["panda"]
    step = panda["time_scaling_step"]
    report["targets"] = {
        "panda_step_median_ns": {"value": step["median_ns"], "target": TARGET_STEP_NS,
                                 "met": step["median_ns"] <= TARGET_STEP_NS},
        "panda_step_floor_ratio": {"value": step["floor_ratio"],
                                   "target": TARGET_STEP_FLOOR_RATIO,
                                   "met": step["floor_ratio"] <= TARGET_STEP_FLOOR_RATIO},
        "panda_real_time_factor": {"value": panda_run["real_time_factor"],
                                   "target": TARGET_REAL_TIME_FACTOR,
                                   "met": panda_run["real_time_factor"]
                                   >= TARGET_REAL_TIME_FACTOR},
    }
    slowest = min(r["real_time_factor"] for r in report["scenarios"].values()
                  if "real_time_factor" in r)
    report["targets"]["scenario_real_time_factor_min"] = {
        "value": slowest, "target": TARGET_SCENARIO_REAL_TIME_FACTOR,
        "met": slowest >= TARGET_SCENARIO_REAL_TIME_FACTOR}
    if sweeps:
        wall = report["sweep_1000"]["by_workers"][2]["wall_s"]
        efficiency = report["sweep"]["parallel_efficiency"]
        report["targets"]["sweep_1000_wall_s"] = {"value": wall, "target": TARGET_SWEEP_WALL_S,
                                                  "met": wall <= TARGET_SWEEP_WALL_S}
        report["targets"]["sweep_parallel_efficiency"] = {
            "value": efficiency, "target": TARGET_PARALLEL_EFFICIENCY,
            "met": efficiency >= TARGET_PARALLEL_EFFICIENCY}
    try:
        report["machine"]["loadavg_end"] = list(os.getloadavg())
    except OSError:
        pass
    return report

def _bench_sweeps(report: dict[str, Any], settings: Settings,
                  say: Callable[[str], None]) -> None:
    """The sweep benchmarks (Dask): 200 runs on 1 and 2 workers, then 1,000 on 2.

    And 1,000 runs of ``lookahead --adapt`` on 2 workers (``sweep_adaptive_1000``).
    """
    from .sweeps import bench_sweep

    quick = settings is QUICK
    runs, target, duration = (8, 8, 0.2) if quick else (200, 1000, 10.0)
    say(f"sweep: {runs} paper runs on 1 and 2 workers")
    report["sweep"] = bench_sweep(runs, (1, 2), duration)
    say(f"sweep: {target} paper runs on 2 workers")
    report["sweep_1000"] = bench_sweep(target, (2,), duration)
    say(f"sweep: {target} adaptive paper runs (lookahead --adapt) on 2 workers")
    report["sweep_adaptive_1000"] = bench_sweep(target, (2,), duration, adaptive=True)

def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python scripts/bench.py [--quick] [--json FILE]``."""
    parser = argparse.ArgumentParser(description="Benchmark tsctl's control and plant steps.")
    parser.add_argument("--quick", action="store_true",
                        help="tiny repeat counts (a smoke run; numbers not meaningful)")
    parser.add_argument("--json", metavar="FILE", help="write the report as JSON to FILE")
    parser.add_argument("--no-long-chain", action="store_true",
                        help="skip the longer example-robot-data chains")
    parser.add_argument("--sweeps", action="store_true",
                        help="also the sweep benchmarks on Dask (about 3 min; tsctl[sweep])")
    parser.add_argument("--lookahead-only", action="store_true",
                        help="only the look-ahead benchmarks: Panda's step call by call and "
                        "one viable-set pass and refresh")
    parser.add_argument("--adaptive-only", action="store_true",
                        help="only the adaptive step benchmark: Panda's lookahead --adapt "
                        "step call by call, with the identifier's update amortised")
    parser.add_argument("--write-docs", action="store_true",
                        help="rewrite the generated blocks of docs/performance.md (the "
                        "results; with --sweeps the sweeps; with --adaptive-only its block)")
    args = parser.parse_args(argv)
    settings = QUICK if args.quick else FULL
    if args.adaptive_only:
        adaptive = adaptive_report(settings)
        print(format_adaptive(adaptive))
        if args.write_docs:
            try:
                splice_doc(adaptive_block(adaptive), ADAPTIVE_BEGIN, ADAPTIVE_END)
            except ConfigError as error:
                print(f"error: {error}", file=sys.stderr)
                return 2
        if args.json:
            write_json(args.json, adaptive)
        return 0
    if args.lookahead_only:
        look = lookahead_report(settings)
        print(format_lookahead(look))
        if args.json:
            write_json(args.json, look)
        return 0
    report = run(settings, long_chains=not args.no_long_chain,
                 progress=lambda msg: print(f"... {msg}", file=sys.stderr, flush=True),
                 sweeps=args.sweeps)
    print(format_report(report))
    if args.json:
        write_json(args.json, report)
    if args.write_docs:
        try:
            splice_doc(results_block(report), RESULTS_BEGIN, RESULTS_END)
            if args.sweeps:
                splice_doc(sweeps_block(report), SWEEPS_BEGIN, SWEEPS_END)
        except ConfigError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
