"""The control and plant steps against their Pinocchio floor, and the viable set."""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from tsctl.control import ComputedTorque, LookaheadController, TimeScalingController
from tsctl.planning import viable_kernels
from tsctl.planning.viable import ViableSet, model_parameters
from tsctl.reference import Reference
from tsctl.robot import Robot
from tsctl.simulation import Simulator

from .cases import ROBOTS, VIABLE_POINTS, BenchRobot, Settings, load, replay
from .timing import machine, time_each_call, time_per_call


def bench_robot(bench: BenchRobot, settings: Settings) -> dict[str, Any]:
    """Controller steps, plant step and their floors for one robot."""
    robot, reference, plant = load(bench)
    number, repeat = settings.number, settings.repeat
    ts, qs, vs, us = replay(lambda: TimeScalingController(robot, reference), plant,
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
    out.update(bench_mujoco_plant(plant, qs, vs, us, settings))
    return out


def bench_mujoco_plant(plant: Robot, qs: list[np.ndarray], vs: list[np.ndarray],
                       us: list[np.ndarray], settings: Settings) -> dict[str, Any]:
    """The MuJoCo engine's step (the plant's URDF, ``urdf_plant``) and its floor, one mj_step.

    Empty where MuJoCo is not installed (the extra ``tsctl[mujoco]``). The step is
    :meth:`~tsctl.simulation.mujoco_engine.MujocoPlant.step_into` on the replayed commands;
    the floor is ``mujoco.mj_step`` alone on the same model and data with the torque held.
    """
    if importlib.util.find_spec("mujoco") is None:
        return {}
    import mujoco

    from tsctl.exceptions import PlantModelError
    from tsctl.simulation.mujoco_engine import urdf_plant

    try:
        engine = urdf_plant(plant, rate=1000.0)
    except PlantModelError as error:  # a URDF MuJoCo refuses (e.g. a degenerate inertia)
        return {"mujoco_refused": str(error).rsplit(": ", 1)[-1]}
    n_states, number, repeat = len(us), settings.number, settings.repeat
    states = np.empty((2, 2, plant.dof))
    u_applied = np.empty(plant.dof)
    model, data = engine.model, engine.data

    def floor(n: int) -> None:
        step = mujoco.mj_step
        for _ in range(n):
            step(model, data)

    def plant_loop(n: int) -> None:
        step = engine.step_into
        for k in range(n):
            q_next, v_next = states[k % 2]
            step(us[k % n_states], q_next, v_next, u_applied)

    def reset() -> None:
        engine.reset(qs[0], vs[0])

    out = {"floor_mujoco": time_per_call(floor, number, repeat, setup=reset),
           "mujoco_plant_step": time_per_call(plant_loop, number, repeat, setup=reset)}
    out["mujoco_plant_step"]["floor_ratio"] = (out["mujoco_plant_step"]["median_ns"]
                                               / out["floor_mujoco"]["median_ns"])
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

def lookahead_report(settings: Settings) -> dict[str, Any]:
    """The look-ahead benchmarks alone: Panda's step, call by call, and the viable set."""
    robot, reference, plant = load(next(b for b in ROBOTS if b.label == "panda"))
    count = settings.number * settings.repeat
    ts, qs, vs, _ = replay(lambda: TimeScalingController(robot, reference), plant,
                            max(settings.number, 2))
    pqs = [robot.pin_q(q) for q in qs]
    return {"machine": machine(), "settings": settings.__dict__.copy(),
            "panda_lookahead_calls": _lookahead_calls(robot, reference, ts, qs, vs, pqs, count),
            "viable": bench_viable(settings)}
