"""Benchmarks of the control step, the plant step and the closed loop.

Not a test: it reports numbers, never fails on a slow machine. Every figure is the
median (with quartiles, min and max) of several samples, each sample the mean of many
calls timed with :func:`time.perf_counter_ns` after a warm-up. In the same run it
measures the *floor*, the cost from Python of the Pinocchio calls a step cannot avoid:
one RNEA plus one CRBA of the estimated model for a controller step, one ABA for a plant
step. Each figure is also given as a ratio to its floor.

Run ``python scripts/bench.py`` (``--quick`` for a smoke run, ``--json FILE`` for the
machine-readable report). See ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._version import __version__
from .control import (
    ComputedTorque,
    Controller,
    LookaheadController,
    TimeScalingController,
    TrackingGains,
)
from .exceptions import ConfigError
from .model_error import ModelError, make_plant
from .paths import Circle
from .planning import viable_kernels
from .planning.viable import ViableSet, model_parameters
from .reference import Reference
from .robot import Robot, load_robot
from .simulate import simulate
from .simulation import Simulator
from .timing import PaperTiming


@dataclass(frozen=True)
class BenchRobot:
    """A robot of the benchmark and the circle it tracks.

    Attributes
    ----------
    label:
        Name in the report.
    spec:
        Argument of :func:`tsctl.load_robot`.
    joints:
        Controlled joints (``None``: the preset's).
    circle_joints:
        Indices of the two joints that trace the circle.
    """

    label: str
    spec: str
    joints: tuple[str, ...] | None
    circle_joints: tuple[int, int]


ROBOTS: tuple[BenchRobot, ...] = (
    BenchRobot("citedi_2dof", "citedi_2dof", None, (0, 1)),
    BenchRobot("ur5", "ur5", None, (1, 3)),
    BenchRobot("panda", "panda", None, (1, 3)),
)
"""The robots of part 1: the paper's arm, UR5 and Panda."""

LONG_CHAINS: tuple[BenchRobot, ...] = (
    BenchRobot("tiago_arm_8dof", "tiago_no_hand",
               ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8)), (2, 4)),
)
"""Longer serial chains from example-robot-data, for the scaling with the joint count."""

TARGET_STEP_NS = 15_000  # [ns] Panda time-scaling step, median
TARGET_STEP_FLOOR_RATIO = 6.0  # Panda time-scaling step / (RNEA + CRBA)
TARGET_REAL_TIME_FACTOR = 50.0  # 10-s Panda closed-loop run
TARGET_SCENARIO_REAL_TIME_FACTOR = 100.0  # every shipped scenario's closed loop
TARGET_SWEEP_WALL_S = 90.0  # [s] a 1,000-run paper sweep of 10-s runs on this machine
TARGET_PARALLEL_EFFICIENCY = 0.8  # sweep rate on 2 workers / (2 x rate on 1)
SCENARIOS = Path(__file__).resolve().parents[1] / "docs" / "scenarios"
"""The shipped scenario files (``docs/scenarios/*.toml``) of the closed-loop benchmark."""


@dataclass(frozen=True)
class Settings:
    """Repetition counts of a benchmark run.

    Attributes
    ----------
    number:
        Calls per sample (the sample is their mean).
    repeat:
        Samples per figure.
    run_repeat:
        Whole closed-loop runs per figure.
    duration:
        Length of the timed closed-loop run [s].
    durations:
        Lengths of the runs of the duration-scaling table [s].
    """

    number: int = 2000
    repeat: int = 15
    run_repeat: int = 5
    duration: float = 10.0
    durations: tuple[float, ...] = (1.0, 2.5, 5.0, 10.0)


FULL = Settings()
QUICK = Settings(number=20, repeat=3, run_repeat=1, duration=0.05, durations=(0.02, 0.04))
VIABLE_POINTS = 500  # grid points of the viable-set benchmark (Panda)


def stats(samples_ns: Sequence[float]) -> dict[str, float]:
    """Median, quartiles, min and max of per-call times [ns]."""
    xs = sorted(float(x) for x in samples_ns)
    if len(xs) >= 2:
        q1, _, q3 = statistics.quantiles(xs, n=4, method="inclusive")
    else:
        q1 = q3 = xs[0]
    return {"median_ns": statistics.median(xs), "q1_ns": q1, "q3_ns": q3,
            "min_ns": xs[0], "max_ns": xs[-1], "samples": len(xs)}


def time_each_call(call: Callable[[int], None], count: int) -> dict[str, float]:
    """Time ``call(k)`` one by one, ``count`` times after one warm-up call; per-call [ns].

    Median, 99th percentile and max of the individual calls (the timer's own cost,
    tens of ns, included), for the tail a 1 kHz loop must fit.
    """
    call(0)
    times = np.empty(count)
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        clock = time.perf_counter_ns
        for k in range(count):
            start = clock()
            call(k)
            times[k] = clock() - start
    finally:
        if gc_was_enabled:
            gc.enable()
    return {"median_ns": float(np.median(times)), "p99_ns": float(np.percentile(times, 99)),
            "max_ns": float(times.max()), "calls": count}


def time_per_call(loop: Callable[[int], None], number: int, repeat: int,
                  setup: Callable[[], None] | None = None) -> dict[str, float]:
    """Time ``loop(number)`` ``repeat`` times; per-call statistics [ns].

    ``loop(n)`` runs the measured call ``n`` times; ``setup`` (untimed) runs before each
    sample. One warm-up sample is discarded. The garbage collector is off while timing.
    """
    samples = []
    gc_was_enabled = gc.isenabled()
    try:
        for k in range(repeat + 1):
            if setup is not None:
                setup()
            gc.disable()
            start = time.perf_counter_ns()
            loop(number)
            elapsed = time.perf_counter_ns() - start
            if gc_was_enabled:
                gc.enable()
            if k:  # sample 0 is the warm-up
                samples.append(elapsed / number)
    finally:
        if gc_was_enabled:
            gc.enable()
    return stats(samples)


def load(bench: BenchRobot) -> tuple[Robot, Reference, Robot]:
    """The estimate, its circle reference and the true plant (masses +20 %)."""
    robot = load_robot(bench.spec, joints=bench.joints) if bench.joints else load_robot(bench.spec)
    path = Circle(center=robot.q_initial, radius=0.3, speed=2.0, joints=bench.circle_joints)
    if bench.spec == "citedi_2dof":  # the paper's scenario, section 5.2.1
        path = Circle()
    reference = Reference(path, PaperTiming())
    return robot, reference, make_plant(robot, ModelError(mass_scale=1.2))


def _replay(make: Callable[[], Controller], plant: Robot, steps: int
            ) -> tuple[list[float], list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Times, states and commands of a closed-loop run, to replay in the benchmarks."""
    rate = make().rate
    result = simulate(make(), plant, duration=max(steps, 1) / rate)
    return (list(result.t), list(result.q), list(result.v), list(result.u))


def bench_robot(bench: BenchRobot, settings: Settings) -> dict[str, Any]:
    """Controller steps, plant step and their floors for one robot."""
    robot, reference, plant = load(bench)
    number, repeat = settings.number, settings.repeat
    ts, qs, vs, us = _replay(lambda: TimeScalingController(robot, reference), plant,
                             max(number, 2))
    n_states = len(ts)

    model, data = robot.model, robot.model.createData()
    pqs = [robot.pin_q(q) for q in qs]
    zero = np.zeros(robot.dof)

    def floor_controller(n: int) -> None:
        rnea, crba = pin.rnea, pin.crba
        for k in range(n):
            j = k % n_states
            rnea(model, data, pqs[j], vs[j], zero)
            crba(model, data, pqs[j])

    p_model, p_data = plant.model, plant.model.createData()
    p_pqs = [plant.pin_q(q) for q in qs]

    def floor_plant(n: int) -> None:
        aba = pin.aba
        for k in range(n):
            j = k % n_states
            aba(p_model, p_data, p_pqs[j], vs[j], us[j])

    out: dict[str, Any] = {"dof": robot.dof, "spec": robot.spec or bench.spec,
                           "joint_names": list(robot.joint_names)}
    # the steps write into preallocated arrays, as tsctl.simulate (and a real-time loop) calls
    # them: Controller.step_into, Simulator.step_into
    out_rows = np.empty((3, robot.dof))
    out["floor_controller"] = time_per_call(floor_controller, number, repeat)
    out["floor_plant"] = time_per_call(floor_plant, number, repeat)

    for key, cls in (("classical_step", ComputedTorque),
                     ("time_scaling_step", TimeScalingController),
                     ("lookahead_step", LookaheadController)):
        controller = cls(robot, reference)

        def controller_loop(n: int, step: Callable[..., None] = controller.step_into) -> None:
            u, q_ref, v_ref = out_rows
            for k in range(n):
                j = k % n_states
                step(ts[j], qs[j], vs[j], u, q_ref, v_ref)

        out[key] = time_per_call(controller_loop, number, repeat, setup=controller.reset)

    sim = Simulator(plant, rate=1000.0)
    states = np.empty((2, 2, robot.dof))  # the next state, alternating (not the current one)

    def plant_loop(n: int) -> None:
        step, u_applied = sim.step_into, out_rows[0]
        for k in range(n):
            q_next, v_next = states[k % 2]
            step(us[k % n_states], q_next, v_next, u_applied)

    out["plant_step"] = time_per_call(plant_loop, number, repeat,
                                      setup=lambda: sim.reset(qs[0], vs[0]))
    floor_c = out["floor_controller"]["median_ns"]
    floor_p = out["floor_plant"]["median_ns"]
    for key in ("classical_step", "time_scaling_step", "lookahead_step"):
        out[key]["floor_ratio"] = out[key]["median_ns"] / floor_c
    out["lookahead_calls"] = _lookahead_calls(robot, reference, ts, qs, vs, pqs,
                                              number * repeat)
    out["plant_step"]["floor_ratio"] = out["plant_step"]["median_ns"] / floor_p
    return out


def controller_floor(robot: Robot, pqs: list[np.ndarray], vs: list[np.ndarray]
                     ) -> Callable[[int], None]:
    """Call ``k`` of the controller floor: RNEA + CRBA of ``robot`` at replayed state ``k``.

    ``pqs``: Pinocchio configurations, ``vs``: velocities, cycled through.
    """
    model, data = robot.model, robot.model.createData()
    zero, count = np.zeros(robot.dof), len(pqs)

    def floor(k: int) -> None:
        j = k % count
        pin.rnea(model, data, pqs[j], vs[j], zero)
        pin.crba(model, data, pqs[j])

    return floor


def _lookahead_calls(robot: Robot, reference: Reference, ts: list[float],
                     qs: list[np.ndarray], vs: list[np.ndarray], pqs: list[np.ndarray],
                     count: int) -> dict[str, Any]:
    """The look-ahead step and its floor timed call by call: median, p99, max [ns]."""
    controller = LookaheadController(robot, reference)
    n_states = len(ts)
    u, q_ref, v_ref = np.empty((3, robot.dof))

    def step(k: int) -> None:
        j = k % n_states
        if j == 0:
            controller.reset()
        controller.step_into(ts[j], qs[j], vs[j], u, q_ref, v_ref)

    out: dict[str, Any] = {"step": time_each_call(step, count),
                           "floor": time_each_call(controller_floor(robot, pqs, vs), count)}
    out["floor_ratio"] = out["step"]["median_ns"] / out["floor"]["median_ns"]
    return out


def bench_viable(settings: Settings) -> dict[str, Any]:
    """One whole-path viable-set pass, and a refresh for new parameters (Panda, 500 points).

    ``pass``: the compiled periodic backward pass alone; ``refresh``:
    :meth:`tsctl.planning.ViableSet.refresh` (regressor product, friction rows, the pass);
    ``build``: the construction with its regressor calls, for comparison.
    """
    robot, reference, plant = load(next(b for b in ROBOTS if b.label == "panda"))
    start = time.perf_counter_ns()
    vs = ViableSet(robot, reference.path, reference.timing.s_start, points=VIABLE_POINTS)
    build_ns = time.perf_counter_ns() - start
    theta = model_parameters(plant)
    x, args = vs.x_max.copy(), vs._pass_args
    work = np.zeros((viable_kernels.WORK_ROWS, robot.dof + 1))
    number = max(settings.number // 20, 1)

    def one_pass(n: int) -> None:
        for _ in range(n):
            viable_kernels.periodic_pass(*args, x, work)  # type: ignore[call-arg]

    def refresh(n: int) -> None:
        for _ in range(n):
            vs.refresh(theta)

    return {"points": VIABLE_POINTS, "dof": robot.dof, "build_ns": build_ns,
            "pass": time_per_call(one_pass, number, settings.repeat),
            "refresh": time_per_call(refresh, number, settings.repeat)}


def result_nbytes(result: Any) -> int:
    """Bytes held by the recorded arrays of a :class:`~tsctl.Result`."""
    return int(sum(getattr(result, f).nbytes for f in result.__dataclass_fields__
                   if isinstance(getattr(result, f), np.ndarray)))


def bench_run(bench: BenchRobot, settings: Settings) -> dict[str, Any]:
    """Closed-loop runs: real-time factor, its floor ratio, and cost and memory vs length."""
    robot, reference, plant = load(bench)
    controller = TimeScalingController(robot, reference)
    simulate(controller, plant, duration=min(settings.duration, 0.5))  # warm-up
    walls = []
    result = None
    for _ in range(settings.run_repeat):
        start = time.perf_counter_ns()
        result = simulate(controller, plant, duration=settings.duration)
        walls.append(time.perf_counter_ns() - start)
    assert result is not None
    steps = len(result.t)
    wall = stats(walls)
    out: dict[str, Any] = {
        "duration_s": settings.duration,
        "steps": steps,
        "wall": wall,
        "real_time_factor": settings.duration / (wall["median_ns"] * 1e-9),
        "real_time_factor_worst": settings.duration / (wall["max_ns"] * 1e-9),
        "per_step_ns": wall["median_ns"] / steps,
        "result_bytes": result_nbytes(result),
        "result_bytes_per_step": result_nbytes(result) / steps,
    }
    scaling = []
    for duration in settings.durations:
        start = time.perf_counter_ns()
        res = simulate(controller, plant, duration=duration)
        elapsed = time.perf_counter_ns() - start
        scaling.append({"duration_s": duration, "steps": len(res.t), "wall_s": elapsed * 1e-9,
                        "per_step_ns": elapsed / len(res.t), "result_bytes": result_nbytes(res),
                        "result_bytes_per_step": result_nbytes(res) / len(res.t)})
    out["by_duration"] = scaling
    return out


def _steps(controller: Controller, plant: Robot, duration: float, **options: Any) -> int:
    """Run ``simulate`` once (a warm-up or a timed run); the steps it recorded."""
    return len(simulate(controller, plant, duration=duration, **options).t)


def time_in_rounds(runs: dict[str, Callable[[], int]], rounds: int
                   ) -> tuple[dict[str, list[int]], dict[str, int]]:
    """Wall time [ns] of each run of ``runs``, in ``rounds`` rounds of one run of each.

    So that a slow spell of the shared machine falls on all of them alike rather than on
    the repeats of one. Returns the wall times per label and the steps each run returns.
    """
    walls: dict[str, list[int]] = {label: [] for label in runs}
    steps: dict[str, int] = {}
    for _ in range(rounds):
        for label, run in runs.items():
            start = time.perf_counter_ns()
            steps[label] = run()
            walls[label].append(time.perf_counter_ns() - start)
    return walls, steps


def bench_observer(bench: BenchRobot, settings: Settings) -> dict[str, Any]:
    """The closed loop with and without the state observer (``--observer``, one period).

    Per step [ns]: the time-scaling controller's closed loop through an encoder chain with
    one period of delay, plain and behind :func:`tsctl.estimation.observed`, in rounds of
    one run each (:func:`time_in_rounds`), the median; ``added_ns`` is the difference.
    """
    from .estimation import ObserverOptions, observed
    from .simulation.sensing import Sensing

    robot, reference, plant = load(bench)
    sensing = Sensing(encoder_counts=(4096,) * robot.dof, delay=1)
    duration = min(settings.duration, 4.0)
    cases = {"plain": TimeScalingController(robot, reference),
             "observer": observed(TimeScalingController(robot, reference),
                                  ObserverOptions(delay=1))}
    for controller in cases.values():
        _steps(controller, plant, min(duration, 0.5), sensing=sensing)  # warm-up
    walls, steps = time_in_rounds({name: partial(_steps, controller, plant, duration,
                                                 sensing=sensing)
                                   for name, controller in cases.items()}, settings.run_repeat)
    out: dict[str, Any] = {name: stats(w)["median_ns"] / steps[name]
                           for name, w in walls.items()}
    out["added_ns"] = out["observer"] - out["plain"]
    out["duration_s"] = duration
    return out


def bench_scenarios(settings: Settings) -> dict[str, Any]:
    """Closed loop of every shipped scenario and controller: real-time factor of simulate.

    The scenario is built as ``tsctl run`` builds it (untimed). The runs are timed in
    ``settings.run_repeat`` rounds of one run of every scenario and controller
    (:func:`time_in_rounds`); the figure is the simulated time over the median wall
    time, and ``best_real_time_factor`` the same over the fastest run.
    """
    from .model_error import estimate_and_plant
    from .scenario import build_reference, from_toml, load_estimate, make_controller, resolve

    runs: dict[str, Callable[[], int]] = {}
    rates: dict[str, float] = {}
    for path in sorted(SCENARIOS.glob("*.toml")):
        scenario = from_toml(path)
        robot = load_estimate(scenario)
        resolved = resolve(scenario, robot)
        reference = build_reference(resolved, robot)
        estimate, plant = estimate_and_plant(robot, resolved.model_error)
        duration = min(resolved.duration, max(settings.duration, 0.05))
        for name in resolved.controllers:
            controller = make_controller(name, estimate, reference, resolved)
            _steps(controller, plant, min(duration, 0.5))  # warm-up
            label = f"{path.stem}/{name}"
            runs[label] = partial(_steps, controller, plant, duration,
                                  substeps=resolved.substeps)
            rates[label] = resolved.rate
    walls, steps = time_in_rounds(runs, settings.run_repeat)
    out: dict[str, Any] = {}
    for label in runs:
        wall = stats(walls[label])
        simulated = steps[label] / rates[label]
        out[label] = {
            "simulated_s": simulated, "steps": steps[label], "wall": wall,
            "real_time_factor": simulated / (wall["median_ns"] * 1e-9),
            "best_real_time_factor": simulated / (wall["min_ns"] * 1e-9),
            "per_step_ns": wall["median_ns"] / steps[label]}
    return out


def machine() -> dict[str, Any]:
    """The machine and versions the numbers were measured on."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "pinocchio": pin.__version__,
        "tsctl": __version__,
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
    }
    try:
        lscpu = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        lscpu = ""
    for line in lscpu.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("Model name", "CPU(s)", "Thread(s) per core", "Hypervisor vendor",
                           "L2 cache", "L3 cache", "CPU max MHz"):
            info[key.strip()] = value.strip()
    try:
        info["loadavg_start"] = list(os.getloadavg())
    except OSError:
        pass
    return info


def run(settings: Settings = FULL, long_chains: bool = True,
        progress: Callable[[str], None] | None = None, sweeps: bool = False) -> dict[str, Any]:
    """Every benchmark; the JSON-ready report.

    Keys: ``machine``, ``settings``, ``robots`` (label -> :func:`bench_robot`), ``runs``
    (label -> :func:`bench_run`, Panda and the 2-DOF arm), ``scenarios`` (every shipped
    scenario's closed loop, :func:`bench_scenarios`), with ``sweeps`` also ``sweep``
    (:func:`tsctl.sweep.bench.bench_sweep`: a 200-run paper sweep on 1 and 2 workers)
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
    slowest = min(r["real_time_factor"] for r in report["scenarios"].values())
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
    """The sweep benchmarks (Dask): 200 runs on 1 and 2 workers, then 1,000 on 2."""
    from .sweep.bench import bench_sweep

    quick = settings is QUICK
    runs, target, duration = (8, 8, 0.2) if quick else (200, 1000, 10.0)
    say(f"sweep: {runs} paper runs on 1 and 2 workers")
    report["sweep"] = bench_sweep(runs, (1, 2), duration)
    say(f"sweep: {target} paper runs on 2 workers")
    report["sweep_1000"] = bench_sweep(target, (2,), duration)


def lookahead_report(settings: Settings) -> dict[str, Any]:
    """The look-ahead benchmarks alone: Panda's step, call by call, and the viable set."""
    robot, reference, plant = load(next(b for b in ROBOTS if b.label == "panda"))
    count = settings.number * settings.repeat
    ts, qs, vs, _ = _replay(lambda: TimeScalingController(robot, reference), plant,
                            max(settings.number, 2))
    pqs = [robot.pin_q(q) for q in qs]
    return {"machine": machine(), "settings": settings.__dict__.copy(),
            "panda_lookahead_calls": _lookahead_calls(robot, reference, ts, qs, vs, pqs, count),
            "viable": bench_viable(settings)}


def adaptive_report(settings: Settings) -> dict[str, Any]:
    """The adaptive look-ahead step on the Panda (``--adapt``), call by call.

    The states, and the commands the actuator applied, of a closed-loop run of
    ``lookahead --adapt`` on a torque-limited circle with an unknown 3 kg payload are
    replayed: each call is ``step_into(t, q, v, ...)`` then ``read_back(t, q, v, u_applied)``, so
    the identifier's sample (every 5th call) and its model update with the viable-set
    refresh (every 50th) fall on the calls they fell on in the run. Reported: median,
    p99 and max of the calls, their mean (the cost amortised), the floor (RNEA + CRBA at
    the same states) and the update alone.
    """
    from .identification import AdaptationOptions

    robot = load_robot("panda")
    plant = make_plant(robot, ModelError(payload_mass=3.0))
    reference = Reference(Circle(center=robot.q_initial, radius=0.4, speed=12.0,
                                 joints=(0, 2)), PaperTiming())
    gains = TrackingGains(kp=400.0, kv=40.0)

    def make() -> LookaheadController:
        controller = LookaheadController(robot, reference, gains=gains)
        controller.adapt(AdaptationOptions())
        return controller

    steps = 2000 if settings is QUICK else 5000
    result = simulate(make(), plant, duration=steps / 1000.0)
    ts, qs, vs, ua = list(result.t), list(result.q), list(result.v), list(result.u_applied)
    controller, pqs = make(), [robot.pin_q(q) for q in qs]
    u, q_ref, v_ref = np.empty((3, robot.dof))

    def step(k: int) -> None:
        j = k % steps
        if j == 0:
            controller.reset()
        controller.step_into(ts[j], qs[j], vs[j], u, q_ref, v_ref)
        controller.read_back(ts[j], qs[j], vs[j], ua[j])

    def update(k: int) -> None:
        controller.adaptation.update(ts[-1])

    calls = time_each_call(step, steps - 1)
    out: dict[str, Any] = {"machine": machine(), "steps": steps, "step": calls,
                           "floor": time_each_call(controller_floor(robot, pqs, vs), steps - 1),
                           "update": time_each_call(update, 50)}
    clock = time.perf_counter_ns
    controller.reset()
    start = clock()
    for k in range(steps):
        step(k)
    out["mean_ns"] = (clock() - start) / steps
    out["floor_ratio"] = calls["median_ns"] / out["floor"]["median_ns"]
    return out


def format_adaptive(report: dict[str, Any]) -> str:
    """The adaptive step benchmark as text (µs)."""
    st, fl, up = report["step"], report["floor"], report["update"]
    return "\n".join([
        f"Panda lookahead --adapt step (step + read_back), {st['calls']} calls replayed one "
        f"by one: median {_us(st['median_ns'])} µs, p99 {_us(st['p99_ns'])} µs, max "
        f"{_us(st['max_ns'])} µs, mean (amortised) {_us(report['mean_ns'])} µs",
        f"floor RNEA+CRBA, same states: median {_us(fl['median_ns'])} µs, p99 "
        f"{_us(fl['p99_ns'])} µs; step / floor (medians) {report['floor_ratio']:.2f}",
        f"a whole model update at once (solve, physical mode, viable-set refresh; in the "
        f"loop it runs in parts over successive steps): median {_us(up['median_ns'])} µs, "
        f"p99 {_us(up['p99_ns'])} µs"])


ADAPTIVE_BEGIN, ADAPTIVE_END = "<!-- BEGIN adaptive-step -->", "<!-- END adaptive-step -->"


def adaptive_block(report: dict[str, Any]) -> str:
    """The adaptive step benchmark as the Markdown block of ``docs/performance.md``.

    Between its markers; the load average of the run is part of it (the machine may
    be shared).
    """
    st, fl, up = report["step"], report["floor"], report["update"]
    load = report["machine"].get("loadavg_start")
    load_text = (f"load average {load[0]:.2f} (1 min) at its start" if load
                 else "load unknown")
    return "\n".join([
        ADAPTIVE_BEGIN,
        "<!-- Generated by scripts/bench.py --adaptive-only --write-docs; do not edit. -->",
        "",
        f"One run, {st['calls']} calls, {load_text}, "
        f"{report['machine'].get('cpu_count', '?')} CPUs (shared with other work):",
        "",
        "| figure | median [µs] | p99 [µs] | max [µs] |",
        "|---|---:|---:|---:|",
        f"| Panda `lookahead --adapt` step + read-back | {_cell(st['median_ns'])} | "
        f"{_cell(st['p99_ns'])} | {_cell(st['max_ns'])} |",
        f"| its floor, RNEA + CRBA | {_cell(fl['median_ns'])} | {_cell(fl['p99_ns'])} | |",
        f"| a whole model update at once (for comparison) | {_cell(up['median_ns'])} | "
        f"{_cell(up['p99_ns'])} | |",
        f"| mean over all calls (amortised) | {_cell(report['mean_ns'])} | | |",
        "",
        ADAPTIVE_END])


RESULTS_BEGIN, RESULTS_END = "<!-- BEGIN results -->", "<!-- END results -->"
SWEEPS_BEGIN, SWEEPS_END = "<!-- BEGIN sweeps -->", "<!-- END sweeps -->"
_GENERATED = "<!-- Generated by scripts/bench.py --write-docs; do not edit. -->"


def _load_text(machine: dict[str, Any]) -> str:
    """The load averages (1 min) at the start and end of a run, for the generated blocks."""
    start, end = machine.get("loadavg_start"), machine.get("loadavg_end")
    if not start:
        return "load unknown"
    return f"load average {start[0]:.2f} at the start" + (
        f", {end[0]:.2f} at the end" if end else "")


def results_block(report: dict[str, Any]) -> str:
    """The step, closed-loop and shipped-scenario tables of ``docs/performance.md``."""
    m = report["machine"]
    lines = [RESULTS_BEGIN, _GENERATED, "",
             f"One run: {m.get('Model name', '?')}, {m.get('cpu_count', '?')} CPUs, Python "
             f"{m['python']}, numpy {m['numpy']}, Pinocchio {m['pinocchio']}, tsctl "
             f"{m['tsctl']}; {_load_text(m)}.", "",
             "Steps, µs: median [q1, q3]; floor and ratio (median / floor) from the same run.",
             "", "| robot | dof | step | median | q1 | q3 | floor | ratio |",
             "|---|---:|---|---:|---:|---:|---:|---:|"]
    for label, r in report["robots"].items():
        fc, fp = r["floor_controller"], r["floor_plant"]
        for name, x, floor, kind in (("classical", r["classical_step"], fc, "RNEA+CRBA"),
                                     ("time-scaling", r["time_scaling_step"], fc, ""),
                                     ("lookahead", r["lookahead_step"], fc, ""),
                                     ("plant", r["plant_step"], fp, "ABA")):
            floor_cell = _cell(floor["median_ns"]) + (f" ({kind})" if kind else "")
            lines.append(f"| {label} | {r['dof']} | {name} | {_cell(x['median_ns'])} | "
                         f"{_cell(x['q1_ns'])} | {_cell(x['q3_ns'])} | {floor_cell} | "
                         f"{x['median_ns'] / floor['median_ns']:.1f} |")
    lines += ["", "The look-ahead step timed call by call (each call its own `perf_counter_ns` "
              "pair), µs, against its floor timed the same way:", "",
              "| robot | median | p99 | max | floor median | floor p99 | ratio |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for label, r in report["robots"].items():
        c = r["lookahead_calls"]
        st, fl = c["step"], c["floor"]
        lines.append(f"| {label} | {_cell(st['median_ns'])} | {_cell(st['p99_ns'])} | "
                     f"{_cell(st['max_ns'])} | {_cell(fl['median_ns'])} | "
                     f"{_cell(fl['p99_ns'])} | {c['floor_ratio']:.1f} |")
    lines += ["", "Closed loop, time-scaling controller, plant on the default integrator "
              "(median of the runs):", "",
              "| robot | run | wall | × real time | µs / step | result | bytes / step |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    for label, r in report["runs"].items():
        lines.append(f"| {label} | {r['duration_s']:g} s | {r['wall']['median_ns'] * 1e-9:.3f} s"
                     f" | {r['real_time_factor']:.1f} | {r['per_step_ns'] / 1000:.1f} | "
                     f"{r['result_bytes'] / 1e6:.2f} MB | {r['result_bytes_per_step']:.0f} |")
    lines += ["", "Run cost with its duration (single runs), µs per step:", ""]
    for label, r in report["runs"].items():
        cells = ", ".join(f"{row['duration_s']:g} s {row['per_step_ns'] / 1000:.1f}"
                          for row in r["by_duration"])
        lines.append(f"- {label}: {cells}")
    runs = report["settings"]["run_repeat"]
    if "observer" in report:
        lines += ["", "The state observer (`--observer`, one period of delay): the time-scaling "
                  "closed loop through an encoder chain, µs per step:", "",
                  "| robot | without | with the observer | added |", "|---|---:|---:|---:|"]
        for label, r in report["observer"].items():
            lines.append(f"| {label} | {r['plain'] / 1000:.1f} | {r['observer'] / 1000:.1f} | "
                         f"{r['added_ns'] / 1000:.1f} |")
    lines += ["", f"Every shipped scenario's closed loop (`simulate`, {runs} rounds of one run "
              "of each; median, and the fastest run):", "",
              "| scenario / controller | simulated s | wall s | × real time | best × | "
              "µs / step |", "|---|---:|---:|---:|---:|---:|"]
    for label, r in report.get("scenarios", {}).items():
        best = r.get("best_real_time_factor", math.nan)
        lines.append(f"| {label} | {r['simulated_s']:.2f} | {r['wall']['median_ns'] * 1e-9:.3f}"
                     f" | {r['real_time_factor']:.1f} | {best:.1f} | "
                     f"{r['per_step_ns'] / 1000:.1f} |")
    lines += ["", "| target | measured | met? |", "|---|---:|---|"]
    names = {"panda_step_median_ns": ("Panda time-scaling `step` ≤ 15 µs median", "µs"),
             "panda_step_floor_ratio": ("Panda time-scaling `step` ≤ 6× floor", "×"),
             "panda_real_time_factor": ("10-s Panda run ≥ 50× real time", "×"),
             "scenario_real_time_factor_min": ("every shipped scenario ≥ 100× real time "
                                               "(the slowest)", "×"),
             "sweep_1000_wall_s": ("1,000-run paper sweep of 10-s runs < 90 s", "s"),
             "sweep_parallel_efficiency": ("parallel efficiency on 2 workers ≥ 0.8", "")}
    for key, x in report["targets"].items():
        text, unit = names.get(key, (key, ""))
        value = x["value"] / 1000 if unit == "µs" else x["value"]
        lines.append(f"| {text} | {value:.3g}{(' ' + unit) if unit in ('µs', 's') else unit} | "
                     f"{'met' if x['met'] else '**missed**'} |")
    return "\n".join(lines + ["", RESULTS_END])


def sweeps_block(report: dict[str, Any]) -> str:
    """The sweep tables of ``docs/performance.md`` (a run with ``--sweeps``)."""
    lines = [SWEEPS_BEGIN, _GENERATED, "", f"One run, {_load_text(report['machine'])}.", "",
             "| sweep | workers | wall | start-up | runs / s | parallel efficiency |",
             "|---|---:|---:|---:|---:|---:|"]
    for key in ("sweep", "sweep_1000"):
        r = report[key]
        for count, w in r["by_workers"].items():
            eff = (f"{r['parallel_efficiency']:.2f}" if "parallel_efficiency" in r
                   and str(count) == "2" else "")
            lines.append(f"| {r['runs']:,} runs | {count} | {w['wall_s']:.1f} s | "
                         f"{w['startup_s']:.1f} s | {w['runs_per_s']:.2f} | {eff} |")
    r = report["sweep"]
    lines += ["", f"Per-run overhead of the sweep machinery against a bare `simulate` of the "
              f"same runs ({r['bare_simulate_s'] * 1e3:.0f} ms): "
              f"{r['overhead_per_run_s'] * 1e3:.0f} ms, of which "
              f"{r['overhead_in_worker_s'] * 1e3:.0f} ms in the worker around `simulate` and "
              f"{r['overhead_dask_table_s'] * 1e3:.0f} ms for Dask and the table.", "",
              SWEEPS_END]
    return "\n".join(lines)


def format_lookahead(report: dict[str, Any]) -> str:
    """The look-ahead benchmarks as text (µs)."""
    c, v = report["panda_lookahead_calls"], report["viable"]
    st, fl = c["step"], c["floor"]
    return "\n".join([
        f"Panda lookahead step, {st['calls']} calls timed one by one: median "
        f"{_us(st['median_ns'])} µs, p99 {_us(st['p99_ns'])} µs, max {_us(st['max_ns'])} µs",
        f"floor RNEA+CRBA, same states: median {_us(fl['median_ns'])} µs, "
        f"p99 {_us(fl['p99_ns'])} µs; step / floor (medians) {c['floor_ratio']:.2f}",
        f"viable set, {v['dof']} joints, {v['points']} points: one pass "
        f"{_us(v['pass']['median_ns'])} µs [{_us(v['pass']['q1_ns'])}, "
        f"{_us(v['pass']['q3_ns'])}], refresh (product + pass) "
        f"{_us(v['refresh']['median_ns'])} µs [{_us(v['refresh']['q1_ns'])}, "
        f"{_us(v['refresh']['q3_ns'])}], build {v['build_ns'] / 1e6:.1f} ms"])


def _splice_doc(block: str, begin: str, end: str) -> None:
    """Replace the block between ``begin`` and ``end`` in ``docs/performance.md``.

    The repository's; a ConfigError outside a source checkout or without the markers.
    """
    path = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
    if not path.is_file():
        raise ConfigError(f"--write-docs needs a source checkout: {path} not found")
    doc = path.read_text(encoding="utf-8")
    head, found, rest = doc.partition(begin)
    if not found or end not in rest:
        raise ConfigError(f"{path} has no {begin} ... {end} block")
    path.write_text(head + block + rest.partition(end)[2], encoding="utf-8")
    print(f"wrote {path}")


def _cell(ns: float) -> str:
    """``ns`` in µs for a Markdown cell (no padding)."""
    return _us(ns).strip()


def _us(ns: float) -> str:
    return f"{ns / 1000.0:7.2f}"


def format_report(report: dict[str, Any]) -> str:
    """The report as plain-text tables (times in µs: median [q1, q3])."""
    lines = []
    m = report["machine"]
    lines.append(f"machine: {m.get('Model name', '?')}, {m.get('cpu_count')} CPUs, "
                 f"Python {m['python']}, numpy {m['numpy']}, pinocchio {m['pinocchio']}")
    s = report["settings"]
    lines.append(f"each figure: median of {s['repeat']} samples x {s['number']} calls "
                 "[quartiles]; ratio = median / floor")
    lines.append("")
    head = (f"{'robot':<15}{'dof':>4} {'step':<17}{'median µs':>10}{'q1':>9}{'q3':>9}"
            f"{'floor µs':>10}{'ratio':>7}")
    lines.append(head)
    lines.append("-" * len(head))
    for label, r in report["robots"].items():
        rows = (("floor RNEA+CRBA", r["floor_controller"], None),
                ("classical", r["classical_step"], r["floor_controller"]),
                ("time-scaling", r["time_scaling_step"], r["floor_controller"]),
                ("lookahead", r["lookahead_step"], r["floor_controller"]),
                ("floor ABA", r["floor_plant"], None),
                ("plant", r["plant_step"], r["floor_plant"]))
        for name, x, floor in rows:
            fl = f"{_us(floor['median_ns']):>10}{x['floor_ratio']:7.2f}" if floor else ""
            lines.append(f"{label:<15}{r['dof']:>4} {name:<17}{_us(x['median_ns']):>10}"
                         f"{_us(x['q1_ns']):>9}{_us(x['q3_ns']):>9}{fl}")
        lines.append("")
    lines.append("look-ahead step timed call by call: median / p99 / max µs (floor RNEA+CRBA)")
    for label, r in report["robots"].items():
        c = r["lookahead_calls"]
        st, fl = c["step"], c["floor"]
        lines.append(f"{label:<15}{r['dof']:>4} {_us(st['median_ns'])} /{_us(st['p99_ns'])} /"
                     f"{_us(st['max_ns'])}   floor {_us(fl['median_ns'])} /"
                     f"{_us(fl['p99_ns'])}   ratio {c['floor_ratio']:.2f}")
    if "viable" in report:
        v = report["viable"]
        lines.append(f"viable set, {v['dof']}-joint Panda, {v['points']} points: pass "
                     f"{_us(v['pass']['median_ns'])} µs [{_us(v['pass']['q1_ns'])},"
                     f"{_us(v['pass']['q3_ns'])}], refresh {_us(v['refresh']['median_ns'])} µs, "
                     f"build {v['build_ns'] / 1e6:.1f} ms")
    lines.append("")
    lines.append(f"{'closed loop':<15}{'s':>6}{'steps':>8}{'wall s':>9}{'× real time':>13}"
                 f"{'µs/step':>9}{'result MB':>11}{'B/step':>8}")
    for label, r in report["runs"].items():
        lines.append(f"{label:<15}{r['duration_s']:>6g}{r['steps']:>8}"
                     f"{r['wall']['median_ns'] * 1e-9:>9.3f}{r['real_time_factor']:>13.1f}"
                     f"{r['per_step_ns'] / 1000:>9.2f}{r['result_bytes'] / 1e6:>11.3f}"
                     f"{r['result_bytes_per_step']:>8.0f}")
        for row in r["by_duration"]:
            lines.append(f"{'':<15}{row['duration_s']:>6g}{row['steps']:>8}"
                         f"{row['wall_s']:>9.3f}{row['duration_s'] / row['wall_s']:>13.1f}"
                         f"{row['per_step_ns'] / 1000:>9.2f}{row['result_bytes'] / 1e6:>11.3f}"
                         f"{row['result_bytes_per_step']:>8.0f}")
    lines.append("")
    lines.append(f"{'shipped scenario / controller':<34}{'sim s':>7}{'wall s':>9}"
                 f"{'× real time':>13}{'best ×':>8}{'µs/step':>9}")
    for label, r in report.get("scenarios", {}).items():
        lines.append(f"{label:<34}{r['simulated_s']:>7.2f}{r['wall']['median_ns'] * 1e-9:>9.3f}"
                     f"{r['real_time_factor']:>13.1f}"
                     f"{r.get('best_real_time_factor', math.nan):>8.1f}"
                     f"{r['per_step_ns'] / 1000:>9.2f}")
    for key in ("sweep", "sweep_1000"):
        if key in report:
            lines.extend(_sweep_lines(report[key]))
    lines.append("")
    for key, x in report["targets"].items():
        lines.append(f"target {key}: {x['value']:.4g} vs {x['target']:g} -> "
                     f"{'met' if x['met'] else 'MISSED'}")
    return "\n".join(lines)


def _sweep_lines(r: dict[str, Any]) -> list[str]:
    lines = ["", f"sweep of {r['runs']} paper runs of {r['duration_s']:g} s (bare simulate "
             f"{r['bare_simulate_s'] * 1e3:.1f} ms/run)"]
    for count, w in r["by_workers"].items():
        lines.append(f"  {count} worker(s): wall {w['wall_s']:.1f} s (start-up "
                     f"{w['startup_s']:.1f} s), {w['runs_per_s']:.2f} runs/s after start-up, "
                     f"{w['runs_per_s_with_startup']:.2f} with it")
    if "overhead_per_run_s" in r:
        lines.append(f"  overhead per run vs bare simulate: {r['overhead_per_run_s'] * 1e3:.1f}"
                     f" ms ({r['overhead_in_worker_s'] * 1e3:.1f} in the worker around simulate,"
                     f" {r['overhead_dask_table_s'] * 1e3:.1f} Dask and table)")
    if "parallel_efficiency" in r:
        lines.append(f"  parallel efficiency on 2 workers: {r['parallel_efficiency']:.2f}")
    return lines


def _write_json(path: str, report: dict[str, Any]) -> None:
    """Write ``report`` as indented JSON to ``path``."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=2)
        f.write("\n")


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
                _splice_doc(adaptive_block(adaptive), ADAPTIVE_BEGIN, ADAPTIVE_END)
            except ConfigError as error:
                print(f"error: {error}", file=sys.stderr)
                return 2
        if args.json:
            _write_json(args.json, adaptive)
        return 0
    if args.lookahead_only:
        look = lookahead_report(settings)
        print(format_lookahead(look))
        if args.json:
            _write_json(args.json, look)
        return 0
    report = run(settings, long_chains=not args.no_long_chain,
                 progress=lambda msg: print(f"... {msg}", file=sys.stderr, flush=True),
                 sweeps=args.sweeps)
    print(format_report(report))
    if args.json:
        _write_json(args.json, report)
    if args.write_docs:
        try:
            _splice_doc(results_block(report), RESULTS_BEGIN, RESULTS_END)
            if args.sweeps:
                _splice_doc(sweeps_block(report), SWEEPS_BEGIN, SWEEPS_END)
        except ConfigError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    return 0
