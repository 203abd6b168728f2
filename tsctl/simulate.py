"""The closed loop: controller and plant stepped at the control rate.

:func:`simulate` is a pure function of its inputs: it resets the controller, runs it
against a fresh :class:`~tsctl.simulation.Simulator` of the plant and returns a
:class:`~tsctl.Result`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from . import __version__
from .control import Controller
from .exceptions import ConfigError
from .result import Result
from .robot import Robot
from .simulation import Simulator

DEFAULT_PERIODIC_DURATION = 10.0  # [s], as the paper's experiment
SETTLE_VELOCITY = 1e-2  # [rad/s] joint speed below which the arm is at rest
SETTLE_TIME = 0.1  # [s] time at rest, after sigma reached s_f, that ends a finite task


def simulate(
    controller: Controller,
    plant: Robot | None = None,
    *,
    duration: float | None = None,
    q0: Sequence[float] | np.ndarray | None = None,
    v0: Sequence[float] | np.ndarray | None = None,
    substeps: int = 1,
    settle: tuple[float, float] = (SETTLE_VELOCITY, SETTLE_TIME),
    progress: bool = False,
) -> Result:
    """Run ``controller`` against ``plant`` and record every control step.

    Parameters
    ----------
    controller:
        A controller; its estimated model, reference and rate define the run.
    plant:
        The true robot; default the controller's estimate (no model error).
        See :func:`tsctl.make_plant`.
    duration:
        Length of the run [s]. A periodic task runs exactly this long (default 10 s).
        A finite task stops once the timing law has ended, :math:`\\sigma` has reached
        :math:`s_f` and the arm has settled (``settle``); ``duration`` then caps it
        (default ``2 * t_f + 5`` s). The final error is left to the metrics: an arm
        held off the goal by static friction has settled too.
    q0, v0:
        Initial plant state; default :math:`q_d(s_0)` at rest.
    substeps:
        Plant integration steps per control period.
    settle:
        ``(speed [rad/s], time [s])``: a finite task has settled once every joint
        speed has stayed below ``speed`` for ``time`` seconds after :math:`\\sigma`
        reached :math:`s_f`.
    progress:
        Show a progress bar.
    """
    estimate = controller.estimate.robot
    plant = plant or estimate
    if plant.dof != estimate.dof:
        raise ConfigError(f"the plant has {plant.dof} joints, the controller's model "
                          f"{estimate.dof}")
    reference = controller.reference
    finite = reference.finite
    if duration is None:
        duration = (2.0 * reference.nominal_duration + 5.0) if finite \
            else DEFAULT_PERIODIC_DURATION
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration must be a finite number > 0 s, got {duration!r}")
    rate, dt = controller.rate, controller.dt
    steps = int(round(duration * rate))
    if steps < 1:
        raise ConfigError(f"duration {duration} s is shorter than one control period")
    q_start = reference.path.evaluate(reference.timing.s_start)[0] if q0 is None else q0
    sim = Simulator(plant, rate=rate, substeps=substeps)
    sim.reset(q_start, np.zeros(plant.dof) if v0 is None else v0)
    controller.reset()

    n = plant.dof
    rows = {name: np.empty((steps, n)) for name in ("q", "v", "q_ref", "v_ref", "u",
                                                     "u_applied")}
    Q, V, QR, VR, U, UA = (rows[k] for k in ("q", "v", "q_ref", "v_ref", "u", "u_applied"))
    d = controller.diagnostics  # after reset(): the object every step overwrites
    S = np.empty((steps, d.values.size))  # the scalar diagnostics, one row per step
    row = d.values
    vel_tol, settle_time = settle
    if not (vel_tol > 0 and settle_time >= 0):
        raise ConfigError(f"settle tolerances must be > 0, got {settle}")
    settle_steps = int(round(settle_time * rate))
    at_rest = 0
    bar = _progress(steps, progress)
    q, v = sim.q, sim.v
    finished = False
    k = 0
    control, advance = controller.step, sim.step  # bound once, called every step
    for k in range(steps):
        t = k * dt
        u = control(t, q, v)
        Q[k], V[k], U[k] = q, v, u
        QR[k], VR[k], S[k] = d.q_ref, d.v_ref, row
        q, v = advance(u)
        UA[k] = sim.u_applied
        if bar is not None and k % 500 == 0:
            bar.update(min(500, steps - bar.n))
        if finite and row[0] >= reference.s_end and t >= reference.nominal_duration:
            at_rest = at_rest + 1 if np.max(np.abs(v)) < vel_tol else 0
            if at_rest > settle_steps:
                finished = True
                break
    if bar is not None:
        bar.close()
    m = k + 1
    limit = plant.command_limit  # saturated: the plant's actuator clipped the command
    saturated = np.abs(rows["u"][:m]) > limit * (1.0 + 1e-9)
    names = d.SCALARS
    scalars = {name: S[:m, i].copy() for i, name in enumerate(names) if name != "crossed"}
    crossed = S[:m, names.index("crossed")] != 0.0
    return Result(
        t=np.arange(m) * dt,
        **{name: array[:m] for name, array in rows.items()},
        saturated=saturated,
        **{name: array[:m] for name, array in scalars.items()},
        crossed=crossed,
        controller=controller.name,
        robot=estimate.name,
        joint_names=estimate.joint_names,
        command_limit=tuple(float(x) for x in plant.command_limit),
        command_unit=estimate.command_unit,
        rate=rate,
        s_start=reference.timing.s_start,
        s_end=reference.s_end,
        s_nominal_final=reference.timing.evaluate((m - 1) * dt)[0],
        nominal_time=reference.nominal_duration,
        finished=finished,
        info={"tsctl": __version__, "substeps": substeps, "plant": plant.name,
              "robot_spec": estimate.spec, "tool_frame": estimate.tool_frame},
    )


def _progress(total: int, enabled: bool):  # type: ignore[no-untyped-def]
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="step", leave=False)
