"""The adaptive look-ahead step (``--adapt``) on the Panda, as a 1 kHz loop sees it.

The states, and the commands the actuator applied, of a closed-loop run of
``lookahead --adapt`` on a torque-limited circle with an unknown 3 kg payload are
replayed in a loop paced at 1 kHz, with the model updates on their worker thread
(:meth:`tsctl.identification.Adaptation.threaded`), as a real-time loop runs them. Each
period is ``step_into(t, q, v, ...)`` then ``read_back(t, q, v, u_applied)``, timed as
one call, so the identifier's pushes and every update's landing fall where they fell in
the run. Reported: median, p99 and max of the calls; the floor (RNEA + CRBA at the same
states, call by call); each update's cost on the worker (wall and thread CPU time) and
the steps from its start to its landing; and, in the same session, an 8-s Panda
scenario run with and without ``--adapt`` (``run_scenario``, in process).

:func:`adaptive_report` runs the case twice, each in a fresh process with another
process busy on the other core (started here): in the default environment (numpy's
BLAS free to start its threads) and with ``OPENBLAS_NUM_THREADS=1``.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from tsctl import simulate
from tsctl.control import LookaheadController, TrackingGains
from tsctl.identification import Adaptation
from tsctl.model_error import ModelError, make_plant
from tsctl.paths import Circle
from tsctl.reference import Reference
from tsctl.robot import load_robot
from tsctl.timing import PaperTiming

from .cases import QUICK, SCENARIOS, Settings
from .steps import controller_floor
from .timing import machine, stats, tail, time_each_call

ENVIRONMENTS = {"default": {}, "OPENBLAS_NUM_THREADS=1": {"OPENBLAS_NUM_THREADS": "1"}}
PERIOD_NS = 1_000_000  # the loop's period [ns]
TARGETS = {"step_median_ns": 15_000, "step_p99_ns": 50_000, "median_floor_ratio": 7.0,
           "p99_floor_ratio": 25.0, "update_ns": 3_000_000, "landing_periods": 10,
           "scenario_ratio": 2.5}


@contextlib.contextmanager
def busy_core() -> Iterator[None]:
    """Another process spinning for as long as the block runs (the other core busy)."""
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.2)  # let it start spinning
        yield
    finally:
        spinner.kill()
        spinner.wait()


def _make(robot, reference, gains) -> LookaheadController:  # type: ignore[no-untyped-def]
    controller = LookaheadController(robot, reference, gains=gains)
    controller.adapt()
    return controller


def _instrument(adaptation: Adaptation, costs: list[tuple[int, int]],
                catch_ups: list[tuple[int, int, int]]) -> None:
    """Record each update's and each idle catch-up's wall and thread CPU time [ns].

    On the thread they run on (the worker); a catch-up also records its samples.
    """
    compute, catch_up = adaptation.compute, adaptation.catch_up

    def timed(*args: Any) -> Any:
        wall, cpu = time.perf_counter_ns(), time.thread_time_ns()
        out = compute(*args)
        costs.append((time.perf_counter_ns() - wall, time.thread_time_ns() - cpu))
        return out

    def timed_catch_up() -> int:
        wall, cpu = time.perf_counter_ns(), time.thread_time_ns()
        taken = catch_up()
        if taken:
            catch_ups.append((time.perf_counter_ns() - wall, time.thread_time_ns() - cpu,
                              taken))
        return taken

    adaptation.compute = timed  # type: ignore[method-assign]
    adaptation.catch_up = timed_catch_up  # type: ignore[method-assign]


def paced(call: Callable[[int], None], count: int) -> np.ndarray:
    """``call(k)`` once per period of a loop paced at 1 kHz; each call's time [ns].

    The loop sleeps to 150 µs before each period's start (releasing the GIL and the
    core), then spins to it, as a real-time loop that waits for its clock or its
    robot's packet.
    """
    calls = np.empty(count)
    clock = time.perf_counter_ns
    start = clock() + PERIOD_NS
    for k in range(count):
        due = start + k * PERIOD_NS
        spare = due - clock()
        if spare > 150_000:  # sleep (releasing the GIL to the worker), then spin
            time.sleep((spare - 150_000) * 1e-9)
        while clock() < due:
            pass
        begin = clock()
        call(k)
        calls[k] = clock() - begin
    return calls


def paced_replay(controller: LookaheadController, record: tuple[list, ...]
                 ) -> dict[str, Any]:
    """Replay ``record`` at 1 kHz with the updates on the worker; per-call times [ns]."""
    ts, qs, vs, ua = record
    u, q_ref, v_ref = np.empty((3, controller.dof))
    costs: list[tuple[int, int]] = []
    catch_ups: list[tuple[int, int, int]] = []
    adaptation = controller.adaptation
    controller.reset()
    _instrument(adaptation, costs, catch_ups)
    step, read_back = controller.step_into, controller.read_back

    def period(k: int) -> None:
        step(ts[k], qs[k], vs[k], u, q_ref, v_ref)
        read_back(ts[k], qs[k], vs[k], ua[k])

    with adaptation.threaded():
        calls = paced(period, len(ts))
    landed = adaptation.record()["t"].size
    return {"calls": calls, "costs": costs, "catch_ups": catch_ups, "late": adaptation.late,
            "skipped": adaptation.skipped, "landed": landed}


def _scenario_runs(rounds: int) -> dict[str, Any]:
    """An 8-s Panda lookahead scenario run, with and without ``--adapt`` (wall [s])."""
    from tsctl.scenario import from_toml, run_scenario

    base = from_toml(SCENARIOS / "panda-payload.toml").replace(controllers=("lookahead",))
    runs = {"plain": base, "adapt": base.replace(adapt=True)}
    walls: dict[str, list[float]] = {name: [] for name in runs}
    for scenario in runs.values():  # warm-up: compiled kernels loaded
        run_scenario(scenario.replace(duration=0.2))
    for _ in range(rounds):
        for name, scenario in runs.items():
            start = time.perf_counter()
            run_scenario(scenario)
            walls[name].append(time.perf_counter() - start)
    plain, adapt = (float(np.median(walls[k])) for k in ("plain", "adapt"))
    return {"plain_s": plain, "adapt_s": adapt, "ratio": adapt / plain,
            "duration_s": base.duration, "rounds": rounds}


PARTS = {  # where a model update's time goes: (label, owner, method)
    "samples": ("identifier", "catch_up"),
    "solve": ("estimator", "solve"),
    "physical mode": ("mode", "solve"),
    "viable set": ("controller", "prepare_model"),
}


def update_parts(controller: LookaheadController, plant: Any, duration: float
                 ) -> dict[str, Any]:
    """A simulated run's model updates, part by part [ns] (median and max per part).

    ``simulate`` runs each update inline, so ``samples`` is every sample of an update
    period taken at once (on the worker they are taken between updates); ``whole`` is
    the update, and ``rest`` the evidence, the estimate's preparation and the job's
    own Python.
    """
    adaptation = controller.adaptation
    owners = {"identifier": adaptation.identifier, "estimator": adaptation.identifier.estimator,
              "mode": adaptation.mode, "controller": controller}
    times: dict[str, list[int]] = {name: [] for name in [*PARTS, "whole"]}
    current: dict[str, int] = {}

    def timed(name: str, method: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter_ns()
            out = method(*args, **kwargs)
            current[name] = current.get(name, 0) + time.perf_counter_ns() - start
            return out
        return call

    for name, (owner, method) in PARTS.items():
        target = owners[owner]
        setattr(target, method, timed(name, getattr(target, method)))
    compute = adaptation.compute

    def whole(*args: Any) -> Any:
        current.clear()
        start = time.perf_counter_ns()
        out = compute(*args)
        times["whole"].append(time.perf_counter_ns() - start)
        for name in PARTS:
            times[name].append(current.get(name, 0))
        return out

    adaptation.compute = whole  # type: ignore[method-assign]
    simulate(controller, plant, duration=duration)
    parts = {name: np.array(values[5:], dtype=float) for name, values in times.items()}
    parts["rest"] = parts["whole"] - sum(parts[name] for name in PARTS)
    return {name: {"median_ns": float(np.median(v)), "max_ns": float(v.max())}
            for name, v in parts.items()}


def adaptive_case(quick: bool) -> dict[str, Any]:
    """The case in this process: the paced replay, the floor, the updates, the scenario."""
    robot = load_robot("panda")
    plant = make_plant(robot, ModelError(payload_mass=3.0))
    reference = Reference(Circle(center=robot.q_initial, radius=0.4, speed=12.0,
                                 joints=(0, 2)), PaperTiming())
    gains = TrackingGains(kp=400.0, kv=40.0)
    steps = 2000 if quick else 6000
    result = simulate(_make(robot, reference, gains), plant, duration=steps / 1000.0)
    record = (list(result.t), list(result.q), list(result.v), list(result.u_applied))
    replay = paced_replay(_make(robot, reference, gains), record)
    calls = replay["calls"][100:]  # after the first updates' one-off allocations
    pqs = [robot.pin_q(q) for q in record[1]]
    floor_call = controller_floor(robot, pqs, record[2])
    floor_calls = paced(floor_call, steps)[100:]  # the floor as the same loop sees it
    floor = tail(floor_calls)
    unpaced = time_each_call(floor_call, steps - 1)
    step = tail(calls)
    walls = [w for w, _ in replay["costs"]]
    cpus = [c for _, c in replay["costs"]]
    batches = replay["catch_ups"] or [(0, 0, 0)]
    latency = _make(robot, reference, gains).adaptation.options.latency
    out: dict[str, Any] = {
        "machine": machine(), "steps": steps, "step": step, "floor": floor,
        "floor_unpaced": unpaced,
        "median_floor_ratio": step["median_ns"] / floor["median_ns"],
        "p99_floor_ratio": step["p99_ns"] / floor["p99_ns"],
        "median_unpaced_ratio": step["median_ns"] / unpaced["median_ns"],
        "p99_unpaced_ratio": step["p99_ns"] / unpaced["p99_ns"],
        "update_wall": stats(walls), "update_cpu": stats(cpus),
        "update_wall_max_ns": float(max(walls)), "updates": len(walls),
        "catch_up_wall": stats([w for w, _, _ in batches]),
        "catch_up_cpu": stats([c for _, c, _ in batches]),
        "catch_up_samples": float(np.median([n for _, _, n in batches])),
        "catch_ups": len(replay["catch_ups"]),
        "latency": latency, "late_steps": replay["late"], "skipped": replay["skipped"],
        "landed": replay["landed"], "threads": threading.active_count()}
    out["update_parts"] = update_parts(_make(robot, reference, gains), plant, steps / 1000.0)
    out["landing_periods_max"] = latency + replay["late"]  # an upper bound
    out["scenario"] = _scenario_runs(1 if quick else 3)
    return out


def adaptive_report(settings: Settings) -> dict[str, Any]:
    """:func:`adaptive_case` in each of :data:`ENVIRONMENTS`, the other core busy."""
    quick = settings is QUICK
    report: dict[str, Any] = {"machine": machine(), "environments": {}, "targets": TARGETS}
    root = Path(__file__).resolve().parents[1]
    for label, extra in ENVIRONMENTS.items():
        with tempfile.TemporaryDirectory() as folder, busy_core():
            out = Path(folder) / "case.json"
            env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
            env.update(extra)
            subprocess.run([sys.executable, "-m", "benchmarks.adaptive", str(out)]
                           + (["--quick"] if quick else []), check=True, cwd=root, env=env)
            report["environments"][label] = json.loads(out.read_text())
    return report


def main(argv: list[str]) -> int:
    """``python -m benchmarks.adaptive OUT.json [--quick]``: one case, in this process."""
    case = adaptive_case("--quick" in argv)
    Path(argv[0]).write_text(json.dumps(case, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
