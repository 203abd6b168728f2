"""The controller interface: one :meth:`Controller.step` per control period."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..paths import Path
from ..paths.kernels import PATH_KINDS, PYTHON
from ..reference import Reference, check_gravity_margin
from ..robot import Robot
from ..timing import Braked
from . import kernels as K
from .model import EstimatedModel


class _Scalar:
    """A float attribute stored at ``index`` of the object's array attribute ``array``.

    The compiled steps read and write such arrays in place; the attribute is the
    readable name of one entry.
    """

    def __init__(self, index: int, doc: str, array: str = "values") -> None:
        self.index, self.array, self.__doc__ = index, array, doc

    def __get__(self, obj: Any, owner: type | None = None) -> float:
        return float(getattr(obj, self.array)[self.index])

    def __set__(self, obj: Any, value: float) -> None:
        getattr(obj, self.array)[self.index] = value


class _Flag(_Scalar):
    """A bool attribute stored as 0.0 or 1.0 (see :class:`_Scalar`)."""

    def __get__(self, obj: Any, owner: type | None = None) -> bool:  # type: ignore[override]
        return bool(getattr(obj, self.array)[self.index])

    def __set__(self, obj: Any, value: bool) -> None:  # type: ignore[override]
        getattr(obj, self.array)[self.index] = 1.0 if value else 0.0


class Diagnostics:
    """What a controller computed at its last step (overwritten every step).

    Attributes mirror the recorded signals of :class:`tsctl.Result`: ``q_ref``,
    ``v_ref`` (arrays), ``sigma``, ``sigma_dot``, ``c``, ``c_dot``, ``c_ddot``,
    ``c_ddot_min``, ``c_ddot_max``, ``r`` (floats) and ``crossed`` (bool), each the
    value used to compute the last command. ``q_ref`` and ``v_ref`` are the arrays the
    last step wrote (new ones from :meth:`Controller.step`). The scalars live in one float
    array, :attr:`values`, in the order of :attr:`SCALARS`, which the compiled step
    overwrites in place (:mod:`tsctl.control.kernels`): copy it (``values.copy()``) to
    keep a step's scalars. During a run :func:`tsctl.simulate` makes :attr:`values` the
    row of its record for each step (a row starts as :attr:`values` after ``reset()``),
    so a step's scalars are recorded where they are written; afterwards :attr:`values`
    holds the last step's.
    """

    SCALARS = ("sigma", "sigma_dot", "c", "c_dot", "c_ddot", "c_ddot_min", "c_ddot_max", "r",
               "crossed")
    """Names of the entries of :attr:`values`, in order."""

    __slots__ = ("q_ref", "v_ref", "values")

    sigma = _Scalar(K.SIGMA, "σ = c s (11)")
    sigma_dot = _Scalar(K.SIGMA_DOT, "σ̇")
    c = _Scalar(K.DIAG_C, "c (22)")
    c_dot = _Scalar(K.DIAG_C_DOT, "ċ (23)")
    c_ddot = _Scalar(K.C_DDOT, "c̈ (26)")
    c_ddot_min = _Scalar(K.C_DDOT_MIN, "c̈min (21)")
    c_ddot_max = _Scalar(K.C_DDOT_MAX, "c̈max (20)")
    r = _Scalar(K.DIAG_R, "r (25)")
    crossed = _Flag(K.CROSSED, "Whether the bounds crossed, or the ceiling c <= 1 cut c̈")

    def __init__(self, n: int) -> None:
        self.q_ref = np.zeros(n)
        self.v_ref = np.zeros(n)
        self.values = np.array([0.0, 0.0, 1.0, 0.0, 0.0, -np.inf, np.inf, 1.0, 0.0])


def check_shapes(q: np.ndarray, v: np.ndarray, n: int) -> None:
    """Raise :class:`~tsctl.ConfigError` unless ``q`` and ``v`` are (n,) numpy arrays.

    ``n``: the robot's joint count. A cheap guard in front of the compiled steps, which
    would otherwise fail with a numba typing error or a Pinocchio size error; the steps
    check finiteness themselves (:data:`~tsctl.control.kernels.BAD_MEASUREMENT`).
    """
    if not (isinstance(q, np.ndarray) and isinstance(v, np.ndarray)
            and q.shape == v.shape == (n,)):
        raise ConfigError(f"q and v must be 1-D numpy arrays of the robot's {n} joints, got "
                          f"shapes {np.shape(q)} and {np.shape(v)}")


def not_finite(q: np.ndarray, v: np.ndarray) -> ConfigError:
    """The error of a measurement with a NaN or inf entry."""
    return ConfigError(f"q and v must be finite, got q = {q.tolist()} and v = {v.tolist()}")


def check_measurement(q: np.ndarray, v: np.ndarray, n: int) -> None:
    """Raise :class:`~tsctl.ConfigError` unless ``q`` and ``v`` are finite (n,) arrays."""
    check_shapes(q, v, n)
    if not K.all_finite(q, v):
        raise not_finite(q, v)


def path_kernel(path: Path) -> tuple[int, np.ndarray]:
    """``(kind, data)`` of ``path`` for the compiled steps (:mod:`tsctl.paths.kernels`)."""
    kind = path.kernel_kind
    if kind not in PATH_KINDS:
        raise ConfigError(f"{type(path).__name__} has kernel_kind {kind!r}, not one of "
                          f"tsctl.paths.kernels' kinds {PATH_KINDS}; leave it to the path class")
    if kind == PYTHON:
        return kind, np.empty(0)
    return kind, np.ascontiguousarray(path.kernel_data, dtype=float)


def path_into(path: Path, s: float, q_ref: np.ndarray, work: np.ndarray) -> None:
    """Evaluate a :data:`~tsctl.paths.kernels.PYTHON` path at ``s`` for a compiled step.

    :math:`q_d` into ``q_ref``, :math:`q_d', q_d''` into the rows
    :data:`~tsctl.control.kernels.DQD`, :data:`~tsctl.control.kernels.DDQD` of ``work``.
    """
    q_ref[:], work[K.DQD], work[K.DDQD] = path.evaluate(s)


class Controller(ABC):
    """A tracking controller sampled at a fixed period.

    Parameters
    ----------
    robot:
        The estimated model (see :mod:`tsctl.model_error` for the plant's).
    reference:
        Path and timing law to follow.
    rate:
        Control rate [Hz]; the period :math:`\\Delta t = 1/\\text{rate}` is fixed.
    """

    name: str = "controller"

    c = _Scalar(K.C, "Time-scaling factor c (22); 1 for a controller without time-scaling.",
                "state")
    c_dot = _Scalar(K.C_DOT, "ċ (23).", "state")
    r = _Scalar(K.R, "Estimator state r (25).", "state")

    adaptation: Any = None
    """The :class:`tsctl.identification.Adaptation` updating :attr:`estimate`, if any."""

    velocity_limit: np.ndarray | None = None
    """Joint speed limits :math:`v^{max}` (n,) [rad/s or m/s] the controller keeps, or
    ``None`` (it keeps none: the classical controller). :func:`tsctl.simulate` computes
    the run's optimum (``optimum_ratio``) under the same limits."""

    def __init__(self, robot: Robot, reference: Reference, rate: float = 1000.0) -> None:
        if not (np.isfinite(rate) and rate > 0):
            raise ConfigError(f"control rate must be a finite number > 0 Hz, got {rate}")
        reference.check_robot(robot)
        # the reference is read once: timing law, path and how the compiled steps evaluate it
        self._path_kind, self._path_data = path_kernel(reference.path)
        self._timing, self._path = reference.timing, reference.path
        self._s_end, self._t_end = reference.s_end, reference.timing.t_end  # s_f, its time
        check_gravity_margin(robot, reference)  # (3): warns, naming joint and s
        self.estimate = EstimatedModel(robot)
        self.dof = robot.dof  # joints of q and v (check_measurement)
        self.reference = reference
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.reset()

    def reset(self) -> None:
        """Return the controller's state to :math:`c = 1, \\dot c = 0, r = 1` (22)-(25).

        Then an adaptation starts again from the controller's own model
        (:meth:`tsctl.identification.Adaptation.reset`). Subclasses reset their own state
        in :meth:`_reset_state`. A reference braked by :meth:`brake` gets its timing law
        back.
        """
        unbraked = self.__dict__.pop("_unbraked", None)
        if unbraked is not None:
            self._timing, self._t_end = unbraked
        self._reset_state()
        if self.adaptation is not None:
            self.adaptation.reset()

    def _reset_state(self) -> None:
        """The controller's own state at the start of a run (before the adaptation's)."""
        self.state = np.array([1.0, 0.0, 1.0])  # c, ċ, r; the compiled step advances it
        self.diagnostics = Diagnostics(self.estimate.robot.dof)

    def adapt(self, options: Any = None) -> None:
        """Identify the plant online and update :attr:`estimate` from it (``--adapt``).

        From now on :meth:`read_back` feeds the identifier; :func:`tsctl.simulate` calls it.

        Parameters
        ----------
        options:
            A :class:`tsctl.identification.AdaptationOptions`; ``None``: its defaults.
        """
        from ..identification import Adaptation

        self.adaptation = Adaptation(self.estimate, self.dt, options, self)

    def model_snapshot(self) -> Any:
        """What :meth:`prepare_model` needs of the controller's state, read in the loop.

        Taken when a model update starts (``None`` here: nothing).
        """
        return None

    def prepare_model(self, theta: np.ndarray, margin: float, snapshot: Any = None,
                      own_joints: np.ndarray | None = None) -> Any:
        """The controller's work for new model parameters, off the control path.

        Called inside a model update (on the worker thread of a real-time loop). It must
        not change anything a step reads: what it returns is given to :meth:`adopt_model`
        at the update's landing. Nothing here (the model is read afresh every step).

        Parameters
        ----------
        theta:
            The parameters the model will have (the layout of
            :func:`tsctl.planning.model_parameters`).
        margin:
            The evidence-driven margin μ [-] (:mod:`tsctl.identification.margin`).
        snapshot:
            The :meth:`model_snapshot` of the update's start.
        own_joints:
            (n,) bool: the joints whose rows the model keeps from the estimate as given
            (:meth:`tsctl.control.EstimatedModel.prepare_parameters`; ``None``: none).
        """
        return None

    def adopt_model(self, prepared: Any) -> None:
        """Swap in what :meth:`prepare_model` returned, at a step boundary (no-op here).

        Parameters
        ----------
        prepared:
            The return value of :meth:`prepare_model`.
        """
        return None

    def model_updated(self, theta: np.ndarray, margin: float) -> None:
        """:meth:`prepare_model` and :meth:`adopt_model` at once, with the current state.

        Parameters
        ----------
        theta, margin:
            As for :meth:`prepare_model`.
        """
        self.adopt_model(self.prepare_model(theta, margin, self.model_snapshot()))

    def read_back(self, t: float, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> None:
        """Give an adaptive controller the command applied after the step at ``t``.

        Parameters
        ----------
        t:
            Time [s] of the step.
        q, v:
            The measurement that step used (n,) [rad or m, rad/s or m/s].
        u_applied:
            What the actuator delivered over the period (n,) [command unit], read back
            from the D/A.
        """
        if self.adaptation is not None:
            self.adaptation.observe(t, q, v, u_applied)

    def brake(self, t: float, duration: float) -> None:
        """Bring the reference to rest on its path: the stop of a run (:mod:`tsctl.hardware`).

        From time ``t`` on, the timing law is :class:`tsctl.timing.Braked`: its path
        speed :math:`\\dot s` goes smoothly to 0 within ``duration``, and the task no
        longer ends at :math:`s_f` (a finite path stops where the braked law stops, with
        no homing towards :math:`s_f`). Each controller follows the braked law with its
        own law and limits: the time-scaling and look-ahead controllers keep
        :math:`\\ddot c` or :math:`\\ddot\\sigma` within the torque bounds, so that
        :math:`\\dot\\sigma \\to 0` within the limits; the classical one tracks the
        braked reference as it tracks any. :meth:`reset` undoes it.

        Parameters
        ----------
        t:
            Time [s] the braking starts.
        duration:
            Time [s] within which the path speed reaches 0.
        """
        if "_unbraked" not in self.__dict__:
            self._unbraked = (self._timing, self._t_end)
        self._timing = Braked(self._timing, t, duration)
        self._t_end = math.inf  # the braked task has no end to home to

    @property
    def braking(self) -> bool:
        """Whether :meth:`brake` was called since the last :meth:`reset`."""
        return "_unbraked" in self.__dict__

    @property
    def reads_back(self) -> bool:
        """Whether :meth:`read_back` does anything: an adaptive controller's does.

        :func:`tsctl.simulate` calls :meth:`read_back` after each step when it does.
        """
        return self.adaptation is not None

    def time_measurements(self, delay: int, lead: float) -> None:
        """How the measured state is timed, for the identifier of :meth:`adapt` (if any).

        Parameters
        ----------
        delay:
            The measurement's delay [control periods]: the sensing chain's.
        lead:
            How far the plant's velocity over a period is ahead of the period's middle
            [periods]: 0.5 / substeps for :class:`tsctl.simulation.Simulator`
            (:meth:`tsctl.identification.Identifier.set_timing`).
        """
        if self.adaptation is not None:
            self.adaptation.identifier.set_timing(delay, lead)

    @property
    def observer_delay(self) -> int:
        """The delay [control periods] a state observer predicts across: 0 without one."""
        return 0

    def run_info(self) -> dict[str, Any]:
        """The controller's own entries of ``Result.info`` (an observer's settings)."""
        return {}

    def adaptation_record(self) -> dict[str, np.ndarray]:
        """The identification's record of the run (``Result.adaptation``): {} without it."""
        return {} if self.adaptation is None else self.adaptation.record()

    @property
    def rate_clipped(self) -> np.ndarray | None:
        """Per joint, 1.0 where the last step clipped its command to the torque-rate limit.

        ``None``: the controller keeps no torque-rate limit (the compiled controllers do,
        :meth:`tsctl.control.gains.TrackingGainRows.rate_clipped`).
        """
        return None

    def set_last_command(self, u: np.ndarray) -> None:
        """The last command as it reached the arm, for a torque-rate limit (none here).

        Parameters
        ----------
        u:
            The command (n,) [command unit].
        """
        return None

    @property
    def reads_last_scalars(self) -> bool:
        """Whether a step may read the last step's scalars from ``diagnostics.values``.

        True for a controller run through its own :meth:`step` (its :meth:`step_into` is
        :meth:`Controller.step_into`): :func:`tsctl.simulate` then starts each record row
        as the one before. The compiled steps write every scalar.
        """
        return type(self).step_into is Controller.step_into

    @property
    def finished(self) -> bool:
        """Whether the reference has reached the end :math:`s_f` of a finite path."""
        return self.diagnostics.sigma >= self._s_end

    def _hold_into(self, q: np.ndarray, v: np.ndarray, s_end: float, gains: np.ndarray,
                   work: np.ndarray, u: np.ndarray, q_ref: np.ndarray,
                   v_ref: np.ndarray) -> None:
        """Computed torque on :math:`q_d(s_f)` at rest, the end of a finite path, into ``u``.

        :func:`tsctl.control.kernels.tracking_command` with :math:`\\dot\\sigma = \\gamma
        = 0`; writes ``q_ref``, ``v_ref`` and makes them the diagnostics' ``q_ref``,
        ``v_ref``. ``gains``: rows :math:`K_p, K_v`; ``work``: the controller's work rows
        (:data:`tsctl.control.kernels.WORK_ROWS` + n).
        """
        check_measurement(q, v, self.dof)
        m = self.estimate
        qd, dqd, ddqd = self._path.evaluate(s_end)
        nle, M = m.dynamics_terms(q, v)
        q_ref[:] = qd
        K.tracking_command(q, v, q_ref, dqd, ddqd, 0.0, 0.0, nle, M, gains, m.kernel_model, u,
                           v_ref, work)
        self.diagnostics.q_ref, self.diagnostics.v_ref = q_ref, v_ref

    @abstractmethod
    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` [command unit] for time ``t`` and measured ``q``, ``v``.

        Parameters
        ----------
        t:
            Time [s].
        q, v:
            Measured joint positions and velocities (n,) [rad or m, rad/s or m/s].
        """

    def step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                  q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """:meth:`step`, writing :math:`u, q_r, \\dot q_r` to the (n,) arrays given.

        :func:`tsctl.simulate` calls this with the rows of its record, so that nothing is
        allocated or copied per step. The shipped controllers compute into the arrays
        directly (then ``diagnostics.q_ref`` and ``v_ref`` are these arrays); this
        default, for a controller that implements :meth:`step` only, copies its result.

        Parameters
        ----------
        t, q, v:
            As for :meth:`step`.
        u, q_ref, v_ref:
            (n,) outputs: the command [command unit], :math:`q_r` [rad or m] and
            :math:`\\dot q_r` [rad/s or m/s].
        """
        command = self.step(t, q, v)
        try:
            u[:] = command
        except (TypeError, ValueError):
            raise ConfigError(f"the {self.name} controller's command must be {u.shape[0]} "
                              f"numbers, got {command!r}") from None
        q_ref[:], v_ref[:] = self.diagnostics.q_ref, self.diagnostics.v_ref


class CompiledController(Controller):
    """A controller whose step computes into given arrays.

    Subclasses implement ``_step_into(t, q, v, u, q_ref, v_ref)``; it is their
    :meth:`step_into`, and :meth:`step` is it on new arrays, so each call of
    :meth:`step` returns a new ``u`` and the diagnostics new ``q_ref``, ``v_ref``.
    Along a subclass's method resolution order (mixins included), whichever of
    :meth:`step`, :meth:`step_into` and ``_step_into`` is redefined nearest to it decides
    what :func:`tsctl.simulate` runs: a redefined :meth:`step` is run through
    :meth:`Controller.step_into` (which calls it and copies its result), a redefined
    :meth:`step_into` as it is; and :meth:`step` calls the nearest ``step_into`` or
    ``_step_into`` that is not the copying one.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        mro, own = cls.__mro__, "step_into" in cls.__dict__

        def nearest(name: str, skip: set[type]) -> int:
            return next((i for i, k in enumerate(mro) if name in k.__dict__ and k not in skip),
                        len(mro))

        written = nearest("step_into", _CHOSEN | {Controller})
        impl = nearest("_step_into", set())
        if written < impl:
            work = mro[written].__dict__["step_into"]
        else:
            work = mro[impl].__dict__["_step_into"] if impl < len(mro) else \
                CompiledController._step_into
        cls._compiled_into = work  # type: ignore[method-assign]
        if not own:
            step_redefined = nearest("step", {CompiledController, Controller}) < min(written, impl)
            cls.step_into = Controller.step_into if step_redefined else work  # type: ignore
            _CHOSEN.add(cls)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` [command unit] for time ``t`` and measured ``q``, ``v``.

        Parameters
        ----------
        t:
            Time [s].
        q, v:
            Measured joint positions and velocities (n,) [rad or m, rad/s or m/s].
        """
        n = self.dof
        u, q_ref, v_ref = np.empty(n), np.empty(n), np.empty(n)
        self._compiled_into(t, q, v, u, q_ref, v_ref)
        return u

    def _compiled_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                       q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """The step's work into given arrays (set per subclass; see the class)."""
        self._step_into(t, q, v, u, q_ref, v_ref)

    def _step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                   q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """The step, writing :math:`u, q_r, \\dot q_r` to the (n,) arrays given."""
        raise NotImplementedError(f"{type(self).__name__} implements neither _step_into "
                                  "nor step_into")


_CHOSEN: set[type] = set()  # classes whose step_into was set by CompiledController
