"""Adaptation: the identifier beside a controller, updating its estimated model.

A controller with an :class:`Adaptation` (``controller.adapt()``) owns its identifier.
After each step the loop gives it the command the actuator applied (as a real
controller reads back its D/A output) with the measurement of that step
(:meth:`Adaptation.observe`): a copy into a ring buffer, the only work on the control
path. Every ``update_period`` seconds a model update starts, off the control path
(:mod:`.updater`): the samples taken since the last one (:meth:`.Identifier.catch_up`),
the posterior's physical mode (:mod:`.constrained`), the evidence
(:meth:`.MarginRule.trusted`, :mod:`.margin`) and, when the model or the margin
changed, the controller's own preparation (a look-ahead controller's viable set,
:meth:`tsctl.control.Controller.prepare_model`). The update that starts at step k lands
at step ``k + latency`` (:attr:`AdaptationOptions.latency`): the estimate's
:class:`~tsctl.control.EstimatedModel` and the controller swap in what was prepared
(M̂, Ĉq̇ + ĝ, the friction, and so β1, β2 (18)-(19) follow the identified model from the
next step on). In a simulation the update runs when it starts and waits for its
landing step, so that every run is deterministic and uses each model when a real-time
loop, whose update runs on a worker thread (:meth:`Adaptation.threaded`), would.
:attr:`margin` is the evidence-driven margin (:mod:`.margin`) a look-ahead plan uses;
:meth:`record` returns the history of the landed updates.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from .checks import number
from .constrained import ConstrainedMode
from .identifier import IdentificationOptions, Identifier
from .margin import MarginRule
from .parameters import (
    BODY,
    armature_parameters,
    dynamic_parameters,
    friction_from,
    friction_parameters,
)
from .updater import InlineUpdater, ThreadedUpdater, realtime_thread_settings

MARGIN_STEP = 0.005  # smallest change of the margin passed on to the controller
DEFAULT_LATENCY = 8  # [periods] from a model update's start to its landing (performance.md)
SAMPLE_BATCH = 2  # [sample periods] between the worker's catch-ups of the samples


@dataclass(frozen=True)
class AdaptationOptions:
    """How a controller adapts its model.

    Parameters
    ----------
    update_period:
        Time between model updates [s].
    latency:
        Control periods from an update's start to its landing, the step after which the
        new model is used (a whole number, less than the update period's steps). The
        default, 8 ms at 1 kHz, covers the slowest whole update of the Panda's model
        with its viable set measured on a worker thread beside the loop with the other
        core busy, and its median about three times over (``docs/performance.md``).
    identification:
        The identifier's settings (:class:`tsctl.identification.IdentificationOptions`).
    margin:
        The margin rule (:class:`tsctl.identification.MarginRule`).
    """

    update_period: float = 0.05
    latency: int = DEFAULT_LATENCY
    identification: IdentificationOptions = field(default_factory=IdentificationOptions)
    margin: MarginRule = field(default_factory=MarginRule)

    def __post_init__(self) -> None:
        number("update_period [s]", self.update_period, 0.0, low_open=True)
        number("adaptation latency [periods]", self.latency, 0.0, integer=True)
        if not isinstance(self.identification, IdentificationOptions):
            raise ConfigError(f"identification must be an IdentificationOptions, got "
                              f"{type(self.identification).__name__}")
        if not isinstance(self.margin, MarginRule):
            raise ConfigError(f"margin must be a MarginRule, got {type(self.margin).__name__}")


def own_joints(residual: np.ndarray, prior: np.ndarray, recent: np.ndarray,
               last: np.ndarray) -> np.ndarray:
    """The joints whose torque the estimate's own parameters predict better (n,) bool.

    ``residual``, ``prior``: the RMS residual per joint [N·m] of the identified and of
    the estimate's own parameters on the same recent rows; ``recent``: the joints with
    recent rows; a joint without keeps its ``last`` choice (at first: the identified
    model, as for every joint before this rule). An adopted model keeps these
    joints' rows of the estimate (:meth:`tsctl.control.EstimatedModel.prepare_parameters`):
    without it, a model identified with a heavy payload on a UR10's wrist axis put
    gravity, Coriolis and viscous torques on its wrist 3 (6e-4 kg·m²) that the plant does
    not have and its rate-capped feedback could not hold: the wrist spun past 50 rad/s.
    """
    return np.where(recent, prior < residual, last)


@dataclass
class _Update:
    """What one model update computed, to be swapped in at its landing step."""

    land: int  # the observe() count at which it lands
    theta: np.ndarray  # [θ; θ_f] in use after it
    estimate: Any  # EstimatedModel.prepare_parameters(...) or None (the model stays)
    controller: Any  # the controller's prepare_model(...) or None (not told)
    told: bool
    margin: float
    trusted: bool
    residual: np.ndarray
    std: np.ndarray


@dataclass
class _Evidence:
    """The update's own state, carried from one update to the next (the worker's side)."""

    margin: float
    trusted: bool = False
    applied: np.ndarray | None = None  # the identified x in the model, if any
    notified: float | None = None  # μ the controller was last told by an update
    own: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # own_joints


class Adaptation:
    r"""The identifier of a controller's estimate and its update schedule.

    Parameters
    ----------
    estimate:
        The controller's :class:`~tsctl.control.EstimatedModel`; it gets its own model
        copy (:meth:`~tsctl.control.EstimatedModel.own_model`).
    dt:
        Control period [s].
    options:
        See :class:`AdaptationOptions`.
    controller:
        The controller whose plan follows the model (``None``: none):
        ``prepare_model(x, margin, snapshot)`` runs inside the update, whenever the
        model or the margin changed and from the first trusted model on (a viable set
        must follow the model the controller uses: a stale set makes the look-ahead
        bound conflict with the torque bounds), and ``adopt_model(prepared)`` at its
        landing; ``model_snapshot()`` is read in the loop when the update starts; with
        :math:`x = [\theta; \theta_a; F_v; f_c^+; f_c^-]` the parameters in the model (the layout
        of :func:`tsctl.planning.viable.model_parameters`) and the margin μ. At
        :meth:`reset` the controller is told its own model and the low margin.
    """

    def __init__(self, estimate, dt: float,  # type: ignore[no-untyped-def]
                 options: AdaptationOptions | None = None, controller: Any = None) -> None:
        if options is not None and not isinstance(options, AdaptationOptions):
            raise ConfigError(f"adaptation options must be an AdaptationOptions, got "
                              f"{type(options).__name__}")
        self.options = o = options or AdaptationOptions()
        estimate.own_model()
        self.estimate, self.dt, self.controller = estimate, dt, controller
        robot = estimate.robot
        self.identifier = Identifier(robot, dt, o.identification)
        self.theta0 = dynamic_parameters(robot.model)
        self.armature0 = armature_parameters(robot.model)
        self.friction0 = robot.friction
        self.torque_limit = robot.torque_limit
        masses = np.maximum(self.theta0[::BODY], 1e-3 * self.theta0[::BODY].max())
        self.eps = 1e-6 * masses  # smallest pseudo-inertia eigenvalue kept [kg·m²]
        self.every = max(1, int(round(o.update_period / dt)))
        if o.latency >= self.every:
            raise ConfigError(f"adaptation latency ({o.latency} periods) must be shorter "
                              f"than the update period ({self.every} periods): an update "
                              "lands before the next one starts")
        est = self.identifier.estimator
        k, n = self.identifier.inertial, self.identifier.n
        self.mode = ConstrainedMode(est.x0, est.scale, k, self.eps,
                                    bounded=np.arange(k, k + n))  # armature > 0
        self.updater: InlineUpdater | ThreadedUpdater = InlineUpdater()
        self._block_late = False
        self.reset()

    def reset(self) -> None:
        """The estimate's own parameters again, the identifier at its prior.

        The controller is told its own model and the low margin at once, before any step.
        """
        self.estimate.set_parameters(self.theta0, self.friction0, self.armature0)
        self.identifier.reset()
        self.mode.reset()
        low = self.options.margin.low
        self._evidence = _Evidence(margin=low, own=np.zeros(self.identifier.n, dtype=bool))
        self.margin, self.trusted = low, False  # in use: what the last landing brought
        self.theta = np.r_[self.theta0, self.armature0, friction_parameters(self.friction0)]
        self._k = 0  # observe() calls so far
        self._pending: int | None = None  # landing count of the update under way
        self._sample_cap = self.every  # pushes the idle catch-up may read (≤ the next update's)
        self.updater.poll()  # drop a result of the run before
        self.late = 0  # steps an update landed after its landing step (threaded loop)
        self.skipped = 0  # updates not started: the last one had not landed yet
        self._log: dict[str, list] = {k: [] for k in ("t", "theta", "residual", "std",
                                                      "margin")}
        c = self.controller
        if c is not None:
            c.adopt_model(c.prepare_model(self.theta, low, c.model_snapshot()))

    def observe(self, t: float, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> None:
        """After the step at ``t``: its measurement and the command applied since.

        Pushes them to the identifier; every ``update_period`` starts a model update
        (:mod:`.updater`), and lands the one under way at its landing step. ``v`` is not
        used (the identifier fits the measured q itself).
        """
        self.identifier.push(q, u_applied)
        self._k += 1
        if self._k % self.every == 0:
            if self._pending is None:
                self._start()
            else:
                self.skipped += 1
        if self._pending is not None and self._k >= self._pending:
            self._land()

    def _start(self) -> None:
        """Start the update of this step (``t``): the job and its landing count."""
        land = self._k + self.options.latency
        count = self.identifier.count
        c = self.controller
        snapshot = c.model_snapshot() if c is not None else None
        self._pending = land
        self.updater.submit(lambda: self.compute(land, count, snapshot))

    def _land(self) -> None:
        """Swap in the update under way if it is done (else wait a step: ``late``)."""
        updater = self.updater
        if self._block_late and isinstance(updater, ThreadedUpdater):
            updater.wait()
        ready, update = updater.poll()
        if not ready:
            self.late += 1
            return
        self._pending = None
        self.apply(update)

    def compute(self, land: int, count: int, snapshot: Any = None) -> _Update:
        """One model update from the pushes up to ``count`` (the worker's side).

        The samples due (:meth:`.Identifier.catch_up`), x̂, its physical mode, the
        evidence and, if the model or the margin changes, what the estimate and the
        controller prepare from them. Nothing the loop uses changes here.
        """
        ident, rule, ev = self.identifier, self.options.margin, self._evidence
        est = ident.estimator
        ident.catch_up(count)
        self._sample_cap = count + self.every  # the next update's pushes are at least these
        z_hat = (est.solve() - est.x0) / est.scale
        x = self.mode.solve(z_hat, est.information_lower())  # the physical posterior mode
        std = ident.prediction_std()
        limit = self.torque_limit
        residual = ident.residual_rms(x)  # of the model it would use, on recent rows
        noise = ident.noise_rms()  # the part of it the measurement noise explains
        rows, moving = ident.rows_per_joint, ident.recent_rows() > 0
        prior = ident.residual_rms(est.x0)  # of the estimate's own parameters
        in_use = prior if ev.applied is None else ident.residual_rms(ev.applied)
        trusted = rule.trusted(residual, limit, rows, noise, std, ev.applied is not None,
                               moving, in_use)
        margin = rule.margin(std, residual, limit, rows, noise, moving) if trusted \
            else rule.low
        margin = min(margin, ev.margin + rule.rise * self.options.update_period)
        theta, prepared = self.theta, None
        if trusted:
            k, f = ident.inertial, ident.friction_column
            friction = friction_from(x[f:]) if ident.known_friction is None else None
            armature = np.maximum(x[k:f], 0.0)  # a rotor's inertia is never negative
            theta = np.r_[x[:k], armature,
                          friction_parameters(friction or self.estimate.friction)]
            unsure = rule.unsure(std, limit, noise, ev.applied is not None, in_use)
            ev.applied = x
            ev.own = own_joints(residual, prior, moving, ev.own) | unsure
            prepared = self.estimate.prepare_parameters(x[:k], friction, armature, ev.own)
        told, plan = False, None
        if ev.applied is None:  # no model identified yet: the controller's own
            ev.margin = margin
        elif trusted or ev.notified is None or abs(margin - ev.notified) > MARGIN_STEP:
            ev.margin = ev.notified = margin
            told = True
            if self.controller is not None:
                plan = self.controller.prepare_model(theta, margin, snapshot, ev.own.copy())
        ev.trusted = trusted
        return _Update(land, theta, prepared, plan, told, ev.margin, trusted, residual, std)

    def apply(self, update: _Update) -> None:
        """Land ``update``: the estimate and the controller swap in what it prepared."""
        if update.estimate is not None:
            self.estimate.adopt(update.estimate)
        if update.told and self.controller is not None:
            self.controller.adopt_model(update.controller)
        self.theta, self.margin, self.trusted = update.theta, update.margin, update.trusted
        log = self._log
        log["t"].append(self._k * self.dt)  # the model is used from the next step on
        log["theta"].append(update.theta)
        log["residual"].append(update.residual)
        log["std"].append(update.std)
        log["margin"].append(update.margin)

    def update(self, t: float | None = None) -> None:
        """A whole model update now, landed at once (``t`` is not used)."""
        c = self.controller
        self.apply(self.compute(self._k, self.identifier.count,
                                c.model_snapshot() if c is not None else None))

    def catch_up(self) -> int:
        """The regression samples due so far that the next model update will use.

        The worker's idle task between updates (:meth:`threaded`): it takes the samples
        whose pushes are in, but never one past the count at which the next update
        starts, so that each update sees exactly the samples of the simulation (which
        takes them all inside the update). Returns the number taken.
        """
        ident = self.identifier
        return ident.catch_up(min(ident.count, self._sample_cap))

    @contextlib.contextmanager
    def threaded(self, block_late: bool = False,
                 sample_interval: float | None = None) -> Iterator[Adaptation]:
        """Run the model updates on a worker thread while the block runs (a real-time loop).

        The updates land as in a simulation, at ``k + latency``, when done by then; one
        that is not waits a step at a time (counted in :attr:`late`), never blocking the
        loop, unless ``block_late`` (a replay test: the loop waits for it). Between
        updates the worker takes the regression samples as they come due
        (:meth:`catch_up`, every ``sample_interval`` seconds; default
        :data:`SAMPLE_BATCH` sample periods), so that an update has only its last ones
        left to take. With :func:`.updater.realtime_thread_settings` around it.
        """
        if sample_interval is None:
            sample_interval = SAMPLE_BATCH * self.identifier.decimation * self.dt
        worker = ThreadedUpdater(self.catch_up, number("sample interval [s]",
                                                       sample_interval, 0.0, low_open=True))
        self.updater, self._block_late = worker, block_late
        try:
            with realtime_thread_settings():
                yield self
        finally:
            worker.close()
            self.updater, self._block_late = InlineUpdater(), False
            self._pending = None

    def record(self) -> dict[str, np.ndarray]:
        """History at the landing times.

        ``t`` (K,) [s] (from when each model is used), ``theta`` (K, 10·nb + 4n): θ as
        the model used it (projected), the armature and the friction
        (:func:`tsctl.planning.model_parameters`), ``residual`` and ``std`` (K, n)
        [N·m], ``margin`` (K,).
        """
        n, p = self.identifier.n, self.identifier.inertial + 4 * self.identifier.n
        shapes = {"t": (0,), "theta": (0, p), "residual": (0, n), "std": (0, n),
                  "margin": (0,)}
        return {k: np.array(v, dtype=float) if v else np.zeros(shapes[k])
                for k, v in self._log.items()}
