"""Closed-loop runs: real-time factors, memory, the observer, every shipped scenario."""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from tsctl import simulate
from tsctl.control import Controller, TimeScalingController
from tsctl.exceptions import SimulationDiverged
from tsctl.robot import Robot

from .cases import SCENARIOS, BenchRobot, Settings, load
from .timing import stats, time_in_rounds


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

def bench_observer(bench: BenchRobot, settings: Settings) -> dict[str, Any]:
    """The closed loop with and without the state observer (``--observer``, one period).

    Per step [ns]: the time-scaling controller's closed loop through an encoder chain with
    one period of delay, plain and behind :func:`tsctl.estimation.observed`, in rounds of
    one run each (:func:`time_in_rounds`), the median; ``added_ns`` is the difference.
    """
    from tsctl.estimation import ObserverOptions, observed
    from tsctl.simulation.sensing import Sensing

    # the workload of the cost: a 4096-count raw-differenced velocity is far noisier than a
    # Franka's, and through its 1000 N·m/s rate limit the noisy command diverges (as every
    # controller's does: docs/method.md, torque-rate limits); so no rate limit here
    robot, reference, plant = load(bench, torque_rate_limits=1e9)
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

    The scenario is built as ``tsctl run`` builds it (untimed); a controller whose run
    diverges (the classical one on the Panda under its torque-rate limit) is reported with
    the time it diverged, not timed. The runs are timed in
    ``settings.run_repeat`` rounds of one run of every scenario and controller
    (:func:`time_in_rounds`); the figure is the simulated time over the median wall
    time, and ``best_real_time_factor`` the same over the fastest run.
    """
    from tsctl.model_error import estimate_and_plant
    from tsctl.scenario import build_reference, from_toml, load_estimate, make_controller, resolve

    runs: dict[str, Callable[[], int]] = {}
    rates: dict[str, float] = {}
    diverged: dict[str, float] = {}
    for path in sorted(SCENARIOS.glob("*.toml")):
        scenario = from_toml(path)
        robot = load_estimate(scenario)
        resolved = resolve(scenario, robot)
        reference = build_reference(resolved, robot)
        estimate, plant = estimate_and_plant(robot, resolved.model_error)
        duration = min(resolved.duration, max(settings.duration, 0.05))
        for name in resolved.controllers:
            controller = make_controller(name, estimate, reference, resolved)
            label = f"{path.stem}/{name}"
            try:  # a whole run untimed: warm-up, and a controller that diverges is said
                _steps(controller, plant, duration, substeps=resolved.substeps)
            except SimulationDiverged as error:
                diverged[label] = error.time
                continue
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
    out.update({label: {"diverged_s": t} for label, t in diverged.items()})
    return out
