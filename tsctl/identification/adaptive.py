"""Adaptation: the identifier inside a controller, updating its estimated model.

A controller with an :class:`Adaptation` (``controller.adapt()``) owns its identifier:
after each step it is given the command the actuator applied (as a real controller
reads back its D/A output) with the measurement of that step, and every
``update_period`` seconds the controller's :class:`~tsctl.control.EstimatedModel`
takes the identified parameters, the posterior's physical mode (:mod:`.constrained`),
once the evidence supports it (:meth:`.MarginRule.trusted`): M̂, Ĉq̇ + ĝ, the friction
and so β1, β2 (18)-(19) follow the identified model from the next step on.
:attr:`margin` is the evidence-driven margin (:mod:`.margin`) a look-ahead plan uses;
:meth:`record` returns the history.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ConfigError
from .checks import number
from .constrained import ConstrainedMode, drain
from .identifier import IdentificationOptions, Identifier
from .margin import MarginRule
from .parameters import BODY, dynamic_parameters, friction_from, friction_parameters

MARGIN_STEP = 0.005  # smallest change of the margin passed on to the controller


@dataclass(frozen=True)
class AdaptationOptions:
    """How a controller adapts its model.

    Attributes
    ----------
    update_period:
        Time between model updates [s].
    identification:
        The identifier's settings.
    margin:
        The margin rule.
    """

    update_period: float = 0.05
    identification: IdentificationOptions = field(default_factory=IdentificationOptions)
    margin: MarginRule = field(default_factory=MarginRule)

    def __post_init__(self) -> None:
        number("update_period [s]", self.update_period, 0.0, low_open=True)
        if not isinstance(self.identification, IdentificationOptions):
            raise ConfigError(f"identification must be an IdentificationOptions, got "
                              f"{type(self.identification).__name__}")
        if not isinstance(self.margin, MarginRule):
            raise ConfigError(f"margin must be a MarginRule, got {type(self.margin).__name__}")


class Adaptation:
    """The identifier of a controller's estimate and its update schedule.

    Parameters
    ----------
    estimate:
        The controller's :class:`~tsctl.control.EstimatedModel`; it gets its own model
        copy (:meth:`~tsctl.control.EstimatedModel.own_model`).
    dt:
        Control period [s].
    options:
        See :class:`AdaptationOptions`.
    on_update:
        Called as ``on_update(x, margin)`` whenever the model or the margin changed,
        from the first trusted model on (a viable set must follow the model the
        controller uses: a stale set makes the look-ahead bound conflict with the
        torque bounds); with
        :math:`x = [\theta; F_v; f_c^+; f_c^-]` the parameters now in the model (the layout
        of :func:`tsctl.planning.viable.dynamic_parameters`) and the margin μ; a
        look-ahead controller refreshes its viable set there.
    """

    def __init__(self, estimate, dt: float,  # type: ignore[no-untyped-def]
                 options: AdaptationOptions | None = None,
                 on_update: Callable[[np.ndarray, float], Iterator[None] | None] | None = None
                 ) -> None:
        if options is not None and not isinstance(options, AdaptationOptions):
            raise ConfigError(f"adaptation options must be an AdaptationOptions, got "
                              f"{type(options).__name__}")
        self.options = o = options or AdaptationOptions()
        estimate.own_model()
        self.estimate, self.dt, self.on_update = estimate, dt, on_update
        robot = estimate.robot
        self.identifier = Identifier(robot, dt, o.identification)
        self.theta0 = dynamic_parameters(robot.model)
        self.friction0 = robot.friction
        self.torque_limit = robot.torque_limit
        masses = np.maximum(self.theta0[::BODY], 1e-3 * self.theta0[::BODY].max())
        self.eps = 1e-6 * masses  # smallest pseudo-inertia eigenvalue kept [kg·m²]
        self.every = max(1, int(round(o.update_period / dt)))
        est = self.identifier.estimator
        self.mode = ConstrainedMode(est.x0, est.scale, self.identifier.inertial, self.eps)
        self.reset()

    def reset(self) -> None:
        """The estimate's own parameters again, the identifier at its prior."""
        self.estimate.set_parameters(self.theta0, self.friction0)
        self.identifier.reset()
        self.mode.reset()
        self.margin = self.options.margin.low
        self.trusted = False
        self.theta = np.r_[self.theta0, friction_parameters(self.friction0)]  # in use
        self._applied: np.ndarray | None = None  # the identified x in the model, if any
        self._notified: float | None = None  # μ of the last on_update
        self._k = 0
        # the update under way; at first: the controller told the low margin
        self._job: Generator[None, None, None] | None = self._start()
        self._log: dict[str, list] = {k: [] for k in ("t", "theta", "residual", "std",
                                                      "margin")}

    def observe(self, t: float, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> None:
        """After the step at ``t``: its measurement and the command applied since.

        A model update due now starts here and runs in parts, one per step
        (:meth:`phases`), so that no step pays for a whole update.
        """
        self.identifier.observe(q, v, u_applied)  # at most a part of a sample
        self._k += 1
        if self._k % self.every == 0:
            if self._job is not None:  # the last update is still running: finish it
                drain(self._job)
            self._job = self.phases(t + self.dt)
        if self._job is not None:
            try:
                next(self._job)
            except StopIteration:
                self._job = None

    def _start(self) -> Generator[None, None, None]:
        """Tell the controller its model and the low margin :math:`\\mu_{min}` (in parts).

        So that a plan made from the controller's own estimate (a look-ahead
        controller's viable set, built at its own margin) uses the margin of a model
        without evidence from the first steps on, as the records say.
        """
        if self.on_update is not None:
            parts = self.on_update(self.theta, self.margin)
            if parts is not None:
                yield
                yield from _until_last(parts)

    def update(self, t: float) -> None:
        """A whole model update at once (:meth:`phases`, drained)."""
        drain(self.phases(t))

    def phases(self, t: float) -> Generator[None, None, None]:
        """Solve x̂, take its physical mode, use it if trusted, and log; in parts.

        Yields between the parts: the solve, each trial of the physical mode's iteration
        (:meth:`.ConstrainedMode.steps`), the evidence, then each part of the
        controller's update (``on_update`` may return a generator, e.g. a viable set
        refreshed in parts). The estimate takes the new parameters in the same part as
        the controller's last one, so that the model and what was computed from it
        change at the same step.
        """
        ident, rule = self.identifier, self.options.margin
        est = ident.estimator
        z_hat = (est.solve() - est.x0) / est.scale
        yield
        x = yield from self.mode.steps(z_hat, est.information())  # physical posterior mode
        yield
        std = ident.prediction_std()
        limit = self.torque_limit
        residual = ident.residual_rms(x)  # of the model it would use, on recent rows
        noise = ident.noise_rms()  # the part of it the measurement noise explains
        rows, moving = ident.rows_per_joint, ident.recent_rows() > 0
        self.trusted = rule.trusted(residual, limit, rows, noise, std,
                                    self._applied is not None, moving)
        margin = rule.margin(std, residual, limit, rows, noise, moving) \
            if self.trusted else rule.low
        margin = min(margin, self.margin + rule.rise * self.options.update_period)
        moved = self.trusted
        friction = None
        if moved:
            friction = friction_from(x[ident.inertial:]) if ident.known_friction is None \
                else None
            self.theta = np.r_[x[:ident.inertial],
                               friction_parameters(friction or self.estimate.friction)]
            self._applied = x
        if self._applied is None:  # no model identified yet: the controller's own
            self.margin = margin
        elif moved or self._notified is None or abs(margin - self._notified) > MARGIN_STEP:
            self.margin = self._notified = margin
            if self.on_update is not None:
                parts = self.on_update(self.theta, self.margin)
                if parts is not None:
                    yield
                    yield from _until_last(parts)
        if moved:
            self.estimate.set_parameters(x[:ident.inertial], friction)
        self._log_update(t, residual, std)

    def _log_update(self, t: float, residual: np.ndarray, std: np.ndarray) -> None:
        log = self._log
        log["t"].append(t)
        log["theta"].append(self.theta)
        log["residual"].append(residual)
        log["std"].append(std)
        log["margin"].append(self.margin)

    def record(self) -> dict[str, np.ndarray]:
        """History at the update times.

        ``t`` (K,) [s], ``theta`` (K, 10·nb + 3n): θ as the model used it (projected)
        and the friction, ``residual`` and ``std`` (K, n) [N·m], ``margin`` (K,). An
        update still under way is finished first.
        """
        if self._job is not None:
            drain(self._job)
            self._job = None
        n, p = self.identifier.n, self.identifier.inertial + 3 * self.identifier.n
        shapes = {"t": (0,), "theta": (0, p), "residual": (0, n), "std": (0, n),
                  "margin": (0,)}
        return {k: np.array(v, dtype=float) if v else np.zeros(shapes[k])
                for k, v in self._log.items()}


def _until_last(parts: Iterator[object]) -> Generator[None, None, None]:
    """Run ``parts``, yielding between them but not after the last.

    What follows the last part so runs in the same step.
    """
    for _ in parts:
        yield
