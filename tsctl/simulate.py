"""The closed loop: controller and plant stepped at the control rate.

:func:`simulate` is a pure function of its inputs: it resets the controller, runs it
against a fresh :class:`~tsctl.simulation.Simulator` of the plant (or against the plant
engine given, reset to the start) and returns a :class:`~tsctl.Result`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._version import __version__
from .control import Controller
from .control.controller import Diagnostics
from .exceptions import ConfigError, ControllerDiverged, PositionLimitWarning, SimulationDiverged
from .planning.viable import time_optimum
from .reference import Reference
from .result import Result
from .robot import Robot
from .robot.units import joint_kinds
from .run_size import check_run_size
from .simulation import Simulator
from .simulation.engine import PlantEngine
from .simulation.kernels import below
from .simulation.sensing import Drive, Measurement, Sensing

DEFAULT_PERIODIC_DURATION = 10.0  # [s], as the paper's experiment
SETTLE_VELOCITY = 1e-2  # [rad/s] joint speed below which the arm is at rest
SETTLE_TIME = 0.1  # [s] time at rest, after sigma reached s_f, that ends a finite task


def simulate(
    controller: Controller,
    plant: Robot | PlantEngine | None = None,
    *,
    duration: float | None = None,
    q0: Sequence[float] | np.ndarray | None = None,
    v0: Sequence[float] | np.ndarray | None = None,
    substeps: int = 1,
    settle: tuple[float, float] = (SETTLE_VELOCITY, SETTLE_TIME),
    progress: bool = False,
    sensing: Sensing | None = None,
) -> Result:
    """Run ``controller`` against ``plant`` and record every control step.

    Parameters
    ----------
    controller:
        A controller; its estimated model, reference and rate define the run.
    plant:
        The true robot; default the controller's estimate (no model error).
        See :func:`tsctl.make_plant`. Or a plant engine
        (:class:`tsctl.simulation.engine.PlantEngine`, e.g. from
        :func:`tsctl.model_error.make_plant_engine`: MuJoCo on the plant's URDF or on an
        MJCF), reset to the start state; its rate must be the controller's, and its
        substeps are the run's.
    duration:
        Length of the run [s]. A periodic task runs exactly this long (default 10 s).
        A finite task stops once the timing law has ended, :math:`\\sigma` has reached
        :math:`s_f` and the arm has settled (``settle``); ``duration`` then caps it
        (default ``2 * t_f + 5`` s). The final error is left to the metrics: an arm
        held off the goal by static friction has settled too.
    q0, v0:
        Initial plant state; default :math:`q_d(s_0)` at rest.
    substeps:
        Plant integration steps per control period (a plant engine has its own: leave
        this at 1 or give the same).
    settle:
        ``(speed [rad/s], time [s])``: a finite task has settled once every joint
        speed has stayed below ``speed`` for ``time`` seconds after :math:`\\sigma`
        reached :math:`s_f`.
    progress:
        Show a progress bar.
    sensing:
        The measurement chain and command path (:class:`tsctl.simulation.Sensing`);
        ``None``: the controller reads the plant's exact :math:`q, \\dot q` and the
        plant receives the command as computed. The result keeps the plant's (true)
        signals in ``q``, ``v`` and what the controller saw in ``q_measured``,
        ``v_measured``; errors are computed on the true ones.
    """
    estimate = controller.estimate.robot
    sim, substeps = _engine(controller, plant, substeps)
    plant = sim.robot if sim is not None else plant if isinstance(plant, Robot) else estimate
    if plant.dof != estimate.dof:
        raise ConfigError(f"the plant has {plant.dof} joints, the controller's model "
                          f"{estimate.dof}")
    reference = controller.reference
    steps = _step_count(controller, duration, substeps, sensing)
    vel_tol, settle_time = settle
    if not (vel_tol > 0 and settle_time >= 0):
        raise ConfigError(f"settle tolerances must be > 0, got {settle}")
    q_start = reference.path.evaluate(reference.timing.s_start)[0] if q0 is None else q0
    if sim is None:
        sim = Simulator(plant, rate=controller.rate, substeps=substeps)
    sim.reset(q_start, np.zeros(plant.dof) if v0 is None else v0)
    controller.time_measurements(0 if sensing is None else int(sensing.delay), 0.5 / substeps)
    controller.reset()
    chain = _Chain(sensing, plant, controller.rate, steps, sim.q, sim.v)
    run = _Run(plant.dof, steps, controller.diagnostics.values.size, chain.measures,
               estimate.torque_rate_limit is not None and controller.rate_clipped is not None)
    try:
        m, finished = _loop(controller, sim, run, chain, steps,
                            (vel_tol, int(round(settle_time * controller.rate))), progress)
    finally:  # the last step's diagnostics, detached from the record (the loop wrote into it)
        d = controller.diagnostics
        d.values, d.q_ref, d.v_ref = d.values.copy(), d.q_ref.copy(), d.v_ref.copy()
    result = _result(controller, sim, run, m, finished, sensing)
    _warn_position_limits(result)
    return result


def _engine(controller: Controller, plant: object, substeps: int
            ) -> tuple[PlantEngine | None, int]:
    """The plant engine given (checked against the controller's rate) and the substeps."""
    if plant is None or isinstance(plant, Robot):
        return None, substeps
    if not isinstance(plant, PlantEngine):
        raise ConfigError(f"plant must be a Robot or a plant engine, got "
                          f"{type(plant).__name__}")
    if not math.isclose(plant.rate, controller.rate, rel_tol=1e-12):
        raise ConfigError(f"the plant engine steps at {plant.rate:g} Hz, the controller at "
                          f"{controller.rate:g} Hz; build the engine with the controller's "
                          "rate")
    if substeps not in (1, plant.substeps):
        raise ConfigError(f"the plant engine takes {plant.substeps} substeps per period; "
                          f"substeps={substeps} does not apply to it")
    return plant, plant.substeps


def _step_count(controller: Controller, duration: float | None, substeps: int = 1,
                sensing: Sensing | None = None) -> int:
    """Control steps of the run; ``duration`` defaults as :func:`simulate` documents.

    The run's size is checked (:func:`tsctl.run_size.check_run_size`) before anything
    is allocated: its steps, its plant substeps, the sensing chain's and the state
    observer's delays, its memory.
    """
    reference = controller.reference
    if duration is None:
        duration = (2.0 * reference.nominal_duration + 5.0) if reference.finite \
            else DEFAULT_PERIODIC_DURATION
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be a finite number > 0 s, got {duration!r}")
    steps = int(round(duration * controller.rate))
    if steps < 1:
        raise ConfigError(f"duration {duration} s is shorter than one control period")
    check_run_size(duration, controller.rate, controller.estimate.robot.dof,
                   controller.diagnostics.values.size, substeps=substeps,
                   delay=float(sensing.delay) if sensing is not None else 0.0,
                   observer_delay=controller.observer_delay)
    return steps


class _Chain:
    """The measurement and command objects of a run, ``None`` where sensing is off."""

    def __init__(self, sensing: Sensing | None, plant: Robot, rate: float, steps: int,
                 q0: np.ndarray, v0: np.ndarray) -> None:
        self.measure = self.drive = None
        if sensing is not None:
            if sensing.measures:
                self.measure = Measurement(sensing, plant, rate, steps, q0, v0)
            if sensing.drives:
                self.drive = Drive(sensing, plant, rate)
        self.measures = self.measure is not None


class _Run:
    """The arrays one run records, one row per control step."""

    SIGNALS = ("q", "v", "q_ref", "v_ref", "u", "u_applied")

    def __init__(self, n: int, steps: int, scalars: int, measured: bool,
                 rate_limited: bool = False) -> None:
        # q and v have a row more: the plant writes the state after the last step there
        self.rows = {name: np.empty((steps + 1 if name in ("q", "v") else steps, n))
                     for name in self.SIGNALS}
        self.measured = ({name: np.empty((steps, n)) for name in ("q_measured", "v_measured")}
                         if measured else {})
        self.S = np.empty((steps, scalars))  # the scalar diagnostics, one row per step
        # the joints whose command the step clipped to the torque-rate limit, if it has one
        self.clipped = np.zeros((steps, n)) if rate_limited else None


def _loop(controller: Controller, sim: PlantEngine, run: _Run, chain: _Chain, steps: int,
          settle: tuple[float, int], progress: bool) -> tuple[int, bool]:
    """Step controller and plant; return the number of steps recorded and ``finished``."""
    reference = controller.reference
    finite, s_end, t_nominal = reference.finite, reference.s_end, reference.nominal_duration
    dt = controller.dt
    Q, V, QR, VR, U, UA = (run.rows[k] for k in _Run.SIGNALS)
    none = np.empty((0, 0))  # not indexed: there is no measurement chain
    QM, VM = run.measured.get("q_measured", none), run.measured.get("v_measured", none)
    measure, drive = chain.measure, chain.drive
    d = controller.diagnostics  # after reset(): the object every step overwrites
    S = run.S
    c_index = d.SCALARS.index("c")
    vel_tol, settle_steps = settle
    at_rest = 0
    bar = _progress(steps, progress)
    Q[0], V[0] = sim.q, sim.v
    q, v = Q[0], V[0]
    sim.q, sim.v = q, v
    finished = False
    k = 0
    # bound once, called every step; both write into the rows of the record
    control, advance = controller.step_into, sim.step_into
    # an adaptive controller, and the state observer, read back the applied command
    read_back = controller.read_back if controller.reads_back else None
    # the rows of step k, and the plant's state after it (iterating makes the views fastest);
    # the diagnostics' scalars are written straight into the record's row of the step
    S[:] = d.values  # what a step does not write keeps its value after reset()
    carry = controller.reads_last_scalars  # then a row starts as the one before
    rows = zip(range(steps), U, QR, VR, UA, Q[1:], V[1:], S, strict=True)
    clipped, CL = controller.rate_clipped, run.clipped
    for k, u, q_ref, v_ref, u_applied, q_next, v_next, row in rows:
        t = k * dt
        if carry and k:
            row[:] = S[k - 1]
        d.values = row
        if measure is None:
            control(t, q, v, u, q_ref, v_ref)
        else:  # the controller sees the measured q and the estimated velocity
            q_m, v_m = measure(q)
            QM[k], VM[k] = q_m, v_m
            control(t, q_m, v_m, u, q_ref, v_ref)
        if CL is not None:
            CL[k] = clipped
        if not -C_BOUND < row[c_index] < C_BOUND:  # NaN fails too: caught where it happens
            raise ControllerDiverged(controller.name, t, _state_text(d))
        try:
            advance(u if drive is None else drive(u), q_next, v_next, u_applied)
        except SimulationDiverged as diverged:  # the controller's fault, if its u was
            raise _blame(controller, U[:k + 1], dt, diverged) from diverged
        if read_back is not None:  # with the measurement the step used
            read_back(t, q if measure is None else QM[k], v if measure is None else VM[k],
                      u_applied)
        q, v = q_next, v_next
        if bar is not None and k % 500 == 0:
            bar.update(min(500, steps - bar.n))
        if finite and row[0] >= s_end and t >= t_nominal:
            at_rest = at_rest + 1 if below(v, vel_tol) else 0
            if at_rest > settle_steps:
                finished = True
                break
    if bar is not None:
        bar.close()
    return k + 1, finished


def _result(controller: Controller, sim: PlantEngine, run: _Run, m: int, finished: bool,
            sensing: Sensing | None) -> Result:
    """The :class:`Result` of the first ``m`` recorded steps."""
    estimate, reference, rows = controller.estimate.robot, controller.reference, run.rows
    plant, substeps = sim.robot, sim.substeps
    limit = sim.command_limit  # saturated: the plant's actuator (or model) clipped it
    saturated = np.abs(rows["u"][:m]) > limit * (1.0 + 1e-9)
    rate_limited = None if run.clipped is None else run.clipped[:m] != 0.0
    if rate_limited is not None:  # or the step clipped it to the torque-rate limit
        saturated |= rate_limited
    names = controller.diagnostics.SCALARS
    S = run.S
    arrays: dict[str, Any] = {name: array[:m] for name, array in rows.items()}
    arrays.update({name: S[:m, i].copy() for i, name in enumerate(names) if name != "crossed"})
    arrays.update({name: array[:m] for name, array in run.measured.items()})
    arrays.update(_optimum(plant, reference, controller.velocity_limit))  # scalars, beside
    crossed = S[:m, names.index("crossed")] != 0.0
    lower, upper = plant.position_limits
    info = {"tsctl": __version__, "substeps": substeps, "plant": plant.name,
            "plant_model": sim.describe(),
            "robot_spec": estimate.spec, "tool_frame": estimate.tool_frame,
            "joint_kinds": list(joint_kinds(estimate.model))}  # rad or m (tsctl.robot.units)
    if sensing is not None:
        info["sensing"] = sensing.to_dict()
    info.update(controller.run_info())  # an observed controller's observer
    return Result(
        t=np.arange(m) * controller.dt,
        saturated=saturated,
        crossed=crossed,
        rate_limited=rate_limited,
        **arrays,
        controller=controller.name,
        robot=estimate.name,
        joint_names=estimate.joint_names,
        command_limit=tuple(float(x) for x in limit),
        command_unit=estimate.command_unit,
        velocity_limit=tuple(float(x) for x in plant.velocity_limit),
        position_limits=(tuple(float(x) for x in lower), tuple(float(x) for x in upper)),
        rate=controller.rate,
        s_start=reference.timing.s_start,
        s_end=reference.s_end,
        s_nominal_final=reference.timing.evaluate((m - 1) * controller.dt)[0],
        nominal_time=reference.nominal_duration,
        finished=finished,
        info=info,
        adaptation=controller.adaptation_record(),
    )


def _optimum(plant: Robot, reference: Reference,
             velocity_limit: np.ndarray | None) -> dict[str, float]:
    """The true plant's time-optimal traversal, for the metric ``optimum_ratio``.

    Under the plant's torque limits and the joint speed limits the controller keeps
    (:attr:`~tsctl.control.Controller.velocity_limit`; none for the classical one),
    so that the ratio compares the controller with the best it could do within its
    constraints.
    """
    speed, time = time_optimum(plant, reference.path, reference.timing.s_start,
                               reference.s_end, velocity_limit=velocity_limit)
    return {"optimum_mean_speed": speed, "optimum_time": time}


C_BOUND = 1e6  # [-] |c| beyond this is a diverged controller state (nominal c = 1)
U_BOUND = 1e6  # [-] |u| / u_max beyond this is a diverged command


def _state_text(d: Diagnostics) -> str:
    """The controller's scaling state, for the message of :class:`ControllerDiverged`."""
    return f"its time-scaling state c = {d.c:.3g} (ċ = {d.c_dot:.3g}, c̈ = {d.c_ddot:.3g})"


def _blame(controller: Controller, U: np.ndarray, dt: float,
           diverged: SimulationDiverged) -> SimulationDiverged:
    """The plant's divergence, or the controller's if its command went wrong first.

    A command that is NaN, inf or beyond ``U_BOUND`` times the limit is the
    controller's: the error names it and the first such step.
    """
    limit = controller.estimate.robot.command_limit
    bad = ~(np.abs(U) <= U_BOUND * limit)  # NaN counts as bad
    if not bad.any():
        return diverged
    k, i = (int(x) for x in np.argwhere(bad)[0])
    joint = controller.estimate.robot.joint_names[i]
    return ControllerDiverged(controller.name, k * dt, f"its command u = {U[k, i]:.3g} on "
                              f"joint '{joint}' (limit {limit[i]:.3g}); then {diverged}")


def _warn_position_limits(result: Result) -> None:
    """Warn, naming the joint, when a joint of the plant left its URDF range."""
    for text in result.position_limit_messages():
        warnings.warn(text, PositionLimitWarning, stacklevel=3)


def _progress(total: int, enabled: bool):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="step", leave=False)
