"""The 1 kHz torque loop: any tsctl controller on a libfranka arm, :func:`run_on_robot`.

Each period, as :func:`tsctl.simulate` steps a simulated plant:

1. ``readOnce`` gives the measured :math:`q, \\dot q` and the command the arm applied
   over the last period (``tau_J_d``, one period late), plus the gravity
   :math:`g` it added: the controller's :meth:`~tsctl.control.Controller.read_back`
   gets :math:`K^{-1}(\\tau_{J,d} + g)` of the previous step (``--adapt``, the observer);
2. the controller's ``step_into`` computes :math:`u` into the record's rows;
3. :func:`~tsctl.hardware.kernels.shape_command` makes the arm's command: within the
   torque limits, the gravity the arm adds taken out, the change within the torque-rate
   limit (a clip counts as a saturation);
4. ``writeOnce`` sends it.

The stop. A stop request (Ctrl-C or SIGTERM, too many missed periods, the end of the
run's duration) brakes the reference on its path (:meth:`~tsctl.control.Controller.brake`):
the timing law comes to rest within ``stop_time`` and the controller decelerates along
the path within its limits; once the arm rests, the last command ends the motion
(``motion_finished``) and the arm holds its pose. A second Ctrl-C, a diverged controller,
or an arm still moving ``rest_timeout`` after the braked law ended, end the motion at
once (the robot's own stop). A ``ControlException`` (the robot's reflex) or a lost
connection have already stopped the arm. In every case the steps recorded so far are
returned, and ``info["stop"]`` of the result says what happened.
"""

from __future__ import annotations

import gc
import math
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..control import Controller
from ..exceptions import ConfigError, TsctlError
from ..result import Result
from ..simulation.kernels import below
from .franka import FrankaArm
from .kernels import first_outside, shape_command
from .limits import ArmLimits
from .record import Record, build_result

GRAVITY_SOURCES = ("robot", "estimate")
"""Which gravity is taken out of the command: ``robot`` (default), libfranka's
``Model.gravity``, the model the arm adds, so that the arm applies exactly the
controller's torque; ``estimate``, :math:`\\hat g(q)` of the controller's model, so that
the arm applies the controller's torque plus the difference of the two models."""

SETTLE_VELOCITY = 1e-2  # [rad/s] joint speed below which the arm is at rest
SETTLE_TIME = 0.1  # [s] time at rest that ends a finite task or a stop
C_BOUND = 1e6  # [-] |c| beyond this is a diverged controller state (as tsctl.simulate)
WINDOW = 1000  # [periods] the window of the missed-period count (1 s at 1 kHz)


@dataclass(frozen=True)
class LoopOptions:
    """Settings of :func:`run_on_robot`.

    Attributes
    ----------
    gravity:
        :data:`GRAVITY_SOURCES`.
    stop_time:
        [s] a stop brings the path speed to 0 within this time (:class:`tsctl.timing.Braked`).
    missed_limit:
        Periods the robot may report lost within the last second (1000 periods) before
        the run is stopped on its path; a real arm aborts by itself on its own limit
        (``communication_constraints_violation``).
    rest_timeout:
        [s] after the braked timing law ends, the arm must rest (``settle``) within
        this time, else the motion ends at once.
    settle:
        ``(speed [rad/s], time [s])``: the arm rests once every joint speed stayed below
        ``speed`` for ``time``.
    """

    gravity: str = "robot"
    stop_time: float = 0.5
    missed_limit: int = 20
    rest_timeout: float = 2.0
    settle: tuple[float, float] = (SETTLE_VELOCITY, SETTLE_TIME)

    def __post_init__(self) -> None:
        if self.gravity not in GRAVITY_SOURCES:
            raise ConfigError(f"gravity must be one of {', '.join(GRAVITY_SOURCES)}, got "
                              f"{self.gravity!r}")
        for name in ("stop_time", "rest_timeout"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a finite number > 0 s, got {value!r}")
        if not (isinstance(self.missed_limit, int) and self.missed_limit >= 0):
            raise ConfigError(f"missed_limit must be an integer >= 0, got {self.missed_limit!r}")


class _Stop:
    """Why and how the run ends: set once, by the first cause."""

    def __init__(self) -> None:
        self.kind: str | None = None  # RunStopped kinds, or "end" (the duration), "done"
        self.how, self.time, self.message = "path", math.nan, ""
        self.now = False  # end the motion at the next period (the robot's own stop)

    def request(self, kind: str, time: float, message: str, now: bool = False) -> None:
        if self.kind is None or self.kind in ("end", "done"):
            self.kind, self.time, self.message = kind, time, message
        if now:
            self.now, self.how = True, "robot"


@contextmanager
def _signals(stop: _Stop, clock: list[float]) -> Iterator[None]:
    """Ctrl-C and SIGTERM request a path stop; a second one the robot's stop (main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        again = stop.kind == "interrupted"
        name = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C"
        stop.request("interrupted", clock[0], f"interrupted ({name})", now=again)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def adaptation_worker(controller: Controller) -> Iterator[None]:
    """The identification's worker thread, started before the loop and stopped after it.

    An adaptive controller (``--adapt``) computes each model update off the control
    thread and swaps it in at a step boundary
    (:meth:`tsctl.identification.Adaptation.threaded`); the loop only pushes the samples
    (its ``read_back``) and lands the updates that are done. An update not done by its
    landing step waits a step at a time (``Adaptation.late``, reported in
    ``info["adaptation_late"]``), never the loop. pylibfranka holds the GIL while it
    waits for a state, so the worker's Python parts run only while the loop computes:
    updates land late rather than the loop missing periods.
    """
    adaptation = controller.adaptation
    if adaptation is None:
        yield
        return
    with adaptation.threaded():
        yield


def run_on_robot(controller: Controller, arm: FrankaArm, *, duration: float | None = None,
                 options: LoopOptions | None = None, limits: ArmLimits | None = None,
                 optimum: bool = True) -> Result:
    """Run ``controller`` on ``arm`` at the arm's 1 kHz; return every step recorded.

    Parameters
    ----------
    controller:
        Any tsctl controller at 1000 Hz; its model's limits must be the arm's or lower
        (:func:`tsctl.hardware.check_scenario`), and the arm must rest at the path's
        start (:func:`tsctl.hardware.check_start`): the caller checks both first.
    arm:
        A connected :class:`~tsctl.hardware.FrankaArm`.
    duration:
        Length of the run [s], as in :func:`tsctl.simulate` (a periodic task runs this
        long, then stops on its path; a finite one ends once done, this is its cap).
    options:
        :class:`LoopOptions`.
    limits:
        The arm's joint ranges and speed limits (:data:`tsctl.hardware.ARMS`), watched
        every period: a measured joint outside its range or faster than its limit ends
        the motion at once (the robot's own stop). Default: the model's.
    optimum:
        Store the path's time-optimal traversal for ``optimum_ratio``, as
        :func:`tsctl.simulate` does (``False`` for a move that needs none, the approach).

    Returns
    -------
    Result
        As :func:`tsctl.simulate`'s, with the measured :math:`q, \\dot q` as ``q`` and
        ``v``, the loop's signals in :attr:`~tsctl.Result.hardware`, the loop
        statistics in ``info["loop"]`` and how it ended in ``info["stop"]``.
    """
    options = options or LoopOptions()
    if abs(controller.rate - 1000.0) > 1e-9:
        raise ConfigError(f"a libfranka arm runs at 1000 Hz; the controller's rate is "
                          f"{controller.rate:g} Hz: set run.rate = 1000")
    loop = _Loop(controller, arm, options, duration, limits)
    loop.warm_up()
    with adaptation_worker(controller), _signals(loop.stop, loop.clock):
        enabled = gc.isenabled()
        gc.disable()  # no collection pause inside the loop; everything is preallocated
        try:
            m = loop.run()
        finally:
            if enabled:
                gc.enable()
    return build_result(controller, loop.record, m, loop.finished, loop.info(), optimum)


class _Loop:
    """The state of one run on the robot (see the module docstring)."""

    def __init__(self, controller: Controller, arm: FrankaArm, options: LoopOptions,
                 duration: float | None, limits: ArmLimits | None) -> None:
        self.controller, self.arm, self.options = controller, arm, options
        reference = controller.reference
        if duration is None:
            duration = (2.0 * reference.nominal_duration + 5.0) if reference.finite else 10.0
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"duration must be a finite number > 0 s, got {duration!r}")
        self.duration = float(duration)
        robot = controller.estimate.robot
        spare = options.stop_time + options.rest_timeout + options.settle[1] + 0.5
        self.record = Record(robot.dof, int(round((self.duration + spare) * controller.rate)),
                             controller.diagnostics.values.size)
        self.gain = np.array(robot.command_gain, dtype=float)
        self.tau_max = np.array(robot.torque_limit, dtype=float)
        rate = robot.torque_rate_limit
        self.step_max = np.full(robot.dof, np.inf) if rate is None else rate * controller.dt
        # the controller keeps the rate limit itself, around the command the arm last got
        self._last_u = None if rate is None else np.empty(robot.dof)
        self.stop, self.clock, self.finished = _Stop(), [0.0], False
        self.settle_steps = int(round(options.settle[1] * controller.rate))
        self.brake_end = math.inf  # when the braked law comes to rest [s]
        self._pin = (robot.model, robot.model.createData())
        self.start_state: Any = None
        self._at_rest, self._last_now = 0, 0.0
        self._read_back = controller.read_back if controller.reads_back else None
        self._c_index = controller.diagnostics.SCALARS.index("c")
        if limits is None:
            lower, upper = robot.position_limits
            v_max = np.where(robot.velocity_limit > 0, robot.velocity_limit, np.inf)
            self.guard = (lower, upper, np.array(v_max, dtype=float))
        else:
            self.guard = (np.array(limits.lower, dtype=float),
                          np.array(limits.upper, dtype=float),
                          np.array(limits.velocity, dtype=float))

    def gravity_into(self, state: Any, out: np.ndarray, q: np.ndarray) -> None:
        """The gravity taken out of the command (:data:`GRAVITY_SOURCES`) into ``out``."""
        if self.options.gravity == "robot":
            out[:] = self.arm.gravity(state)
        else:
            model, data = self._pin
            out[:] = pin.computeGeneralizedGravity(model, data, q)

    def warm_up(self) -> None:
        """Compile every step before the first command: a 1 kHz loop cannot wait for numba."""
        c, r, n = self.controller, self.record, self.controller.dof
        state = self.arm.read()
        self.start_state = state
        q, v = np.array(state.q, dtype=float), np.array(state.dq, dtype=float)
        c.time_measurements(0, 0.5)  # the identifier's sample times, as tsctl.simulate's
        c.reset()
        c.step_into(0.0, q, v, r.u[0], r.q_ref[0], r.v_ref[0])
        if c.reads_back:
            c.read_back(0.0, q, v, r.u[0])
        c.reset()
        below(v, self.options.settle[0])
        first_outside(q, v, *self.guard)
        self.gravity_into(state, r.gravity[0], q)
        shape_command(r.u[0], self.gain, self.tau_max, r.gravity[0], np.zeros(n),
                      self.step_max, r.tau_sent[0], r.saturated[0], r.rate_limited[0])

    def run(self) -> int:
        """Run the loop; return the number of steps recorded."""
        arm = self.arm
        control = arm.start_torque_control()
        network: type[BaseException] = arm.errors["network"]
        failure: tuple[str, str] | None = None
        try:
            return self._cycles(control)
        except network as error:
            failure = ("network", f"the connection to the robot at {arm.host} was lost "
                       f"({error})")
        except RuntimeError as error:  # ControlException and the others: the arm stopped
            failure = ("control", f"the robot stopped the motion ({error})")
        finally:
            del control  # an unfinished motion is cancelled (libfranka's cancelMotion)
        kind, message = failure
        if kind == "control":
            message += self._motion_errors()
        self.stop.request(kind, self.clock[0], message, now=True)
        return self.record.steps

    def _motion_errors(self) -> str:
        """The robot's last motion errors, if it answers within its timeout."""
        try:
            errors = self.arm.robot.read_once().last_motion_errors
        except (RuntimeError, AttributeError):
            return ""
        return f"; its errors: {errors}" if errors else ""

    def _cycles(self, control: Any) -> int:
        """The periods, until the motion ends; return the number of steps recorded."""
        r, c, stop = self.record, self.controller, self.stop
        d, dt, perf = c.diagnostics, c.dt, time.perf_counter
        r.scalars[:] = d.values  # what a step does not write keeps its value after reset()
        carry = c.reads_last_scalars  # then a row starts as the one before
        self._last_now = perf()
        last = np.zeros(c.dof)  # the arm's last command: tau_J_d of the first state
        for k in range(r.rows):
            state, period = control.readOnce()
            now = perf()
            if not k:
                last[:] = state.tau_J_d
            t = k * dt
            self.clock[0] = t
            self._measure(k, state, period, now)
            r.steps = k + 1
            if carry and k:
                r.scalars[k] = r.scalars[k - 1]
            d.values = r.scalars[k]
            self._check(k, t, r.v[k])
            if not stop.now:
                self._command(k, t, last)
            if stop.now:  # the robot's own stop: the last command again, and the motion ends
                self._repeat(k, last)
                control.writeOnce(self.arm.torques(last, finished=True))
                return k + 1
            done = self._done(k, t)
            control.writeOnce(self.arm.torques(r.tau_sent[k], finished=done))
            last[:] = r.tau_sent[k]
            r.compute[k] = perf() - now
            if done:
                return k + 1
        return r.rows

    def _measure(self, k: int, state: Any, period: Any, now: float) -> None:
        """Record the state of step ``k``; read the last step's applied command back."""
        r, c = self.record, self.controller
        q = r.q[k]
        q[:], r.v[k] = state.q, state.dq
        r.tau_measured[k] = state.tau_J
        r.time[k], r.period[k] = state.time.to_sec(), now - self._last_now
        self._last_now = now
        if k:
            r.missed[k] = max(0, round(period.to_sec() * c.rate) - 1)
        self.gravity_into(state, r.gravity[k], q)
        if k:  # tau_J_d is the command of the last period, as the arm applied it
            np.add(state.tau_J_d, r.gravity[k - 1], out=r.u_applied[k - 1])
            r.u_applied[k - 1] /= self.gain
            if self._read_back is not None:
                self._read_back((k - 1) * c.dt, r.q[k - 1], r.v[k - 1], r.u_applied[k - 1])

    def _command(self, k: int, t: float, last: np.ndarray) -> None:
        """The controller's step and the arm's command of step ``k`` (or a stop request)."""
        r, c, stop = self.record, self.controller, self.stop
        if self._last_u is not None:  # the rate band around what the arm got, in u's terms
            np.add(last, r.gravity[k], out=self._last_u)
            self._last_u /= self.gain
            c.set_last_command(self._last_u)
        try:
            c.step_into(t, r.q[k], r.v[k], r.u[k], r.q_ref[k], r.v_ref[k])
        except TsctlError as error:
            stop.request("diverged", t, f"the {c.name} controller failed: {error}", now=True)
            return
        finite = shape_command(r.u[k], self.gain, self.tau_max, r.gravity[k], last,
                               self.step_max, r.tau_sent[k], r.saturated[k], r.rate_limited[k])
        scale = r.scalars[k, self._c_index]
        if not (finite and -C_BOUND < scale < C_BOUND):  # NaN fails too
            stop.request("diverged", t, f"the {c.name} controller diverged at t = {t:.4f} s: "
                         f"its command {np.round(r.u[k], 4).tolist()}, c = {scale:.3g}",
                         now=True)

    def _repeat(self, k: int, last: np.ndarray) -> None:
        """Step ``k`` of the robot's stop: the last command held, the reference as it was."""
        r = self.record
        r.tau_sent[k] = last
        r.saturated[k] = r.rate_limited[k] = False
        if k:
            r.u[k], r.q_ref[k], r.v_ref[k] = r.u[k - 1], r.q_ref[k - 1], r.v_ref[k - 1]
        else:
            r.u[k] = (last + r.gravity[k]) / self.gain
            r.q_ref[k], r.v_ref[k] = r.q[k], 0.0

    def _check(self, k: int, t: float, v: np.ndarray) -> None:
        """Start braking on a request, at the end of the duration, or on missed periods."""
        c, stop, r, o = self.controller, self.stop, self.record, self.options
        missed = int(r.missed[max(0, k - WINDOW + 1):k + 1].sum()) if r.missed[k] else 0
        if missed > o.missed_limit:
            stop.request("deadline", t, f"the robot reported {missed} missed periods within "
                         f"the last second (limit {o.missed_limit})")
        if stop.kind is None and t >= self.duration - o.stop_time:
            stop.kind, stop.time = "end", t  # the run's duration: a planned stop
        if stop.kind is not None and not c.braking and not stop.now:
            c.brake(t, o.stop_time)
            self.brake_end = t + o.stop_time
        if c.braking and t > self.brake_end + o.rest_timeout:
            stop.request(stop.kind or "end", t, stop.message, now=True)
            stop.message = (stop.message + "; " if stop.message else "") + \
                f"the arm did not come to rest within {o.rest_timeout:g} s of the stop"
        self._at_rest = self._at_rest + 1 if below(v, o.settle[0]) else 0
        i = first_outside(r.q[k], v, *self.guard)
        if i >= 0:
            name = c.estimate.robot.joint_names[i]
            stop.request("limit", t, f"joint '{name}' left the arm's limits (q = "
                         f"{r.q[k, i]:.4g} rad, qdot = {v[i]:.3g} rad/s)", now=True)

    def _done(self, k: int, t: float) -> bool:
        """Whether this step's command ends the motion: the task done, or the stop at rest."""
        c, r = self.controller, self.record
        reference = c.reference
        resting = self._at_rest > self.settle_steps
        if c.braking:
            return t >= self.brake_end and resting
        if reference.finite and r.scalars[k, 0] >= reference.s_end \
                and t >= reference.nominal_duration and resting:
            self.finished = True
            self.stop.kind = "done"
            return True
        return False

    def info(self) -> dict[str, Any]:
        """The run's stop and settings, for ``Result.info``."""
        s = self.stop
        how = "robot" if s.now else "path" if self.controller.braking else "none"
        stop = {"kind": s.kind or "cap", "how": how,
                "time": None if math.isnan(s.time) else s.time, "message": s.message}
        adaptation = self.controller.adaptation
        late = {} if adaptation is None else {"adaptation_late": int(adaptation.late)}
        return {"stop": stop, **late, "gravity": self.options.gravity, "host": self.arm.host,
                "libfranka": self.arm.version, "options": {
                    "stop_time": self.options.stop_time, "missed_limit": self.options.missed_limit,
                    "rest_timeout": self.options.rest_timeout}}
