"""Any controller behind the state observer: :func:`observed`.

:class:`ObservedController` wraps a controller: each period it passes the measurement
through a :class:`~tsctl.estimation.StateObserver` on the wrapped controller's own
model and gives the controller the observer's :math:`\\hat q(t_k), \\hat v(t_k)`
instead; the command is the controller's, recorded for the observer's next
prediction. Everything else (reference, model, diagnostics, adaptation, read-back) is
the wrapped controller's, so :func:`tsctl.simulate`, the scenario layer and a real
loop use it as they use the controller itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..control import Controller
from ..control.controller import Diagnostics, check_measurement
from ..exceptions import ConfigError
from .observer import ObserverOptions, StateObserver


class ObservedController(Controller):
    """``controller`` fed by a model-based state observer (:mod:`tsctl.estimation.observer`).

    Parameters
    ----------
    controller:
        Any :class:`~tsctl.control.Controller` (with or without :meth:`adapt`, called
        before or after wrapping: the observer reads the model in use every period).
    options:
        See :class:`~tsctl.estimation.ObserverOptions`.
    """

    def __init__(self, controller: Controller, options: ObserverOptions | None = None) -> None:
        if not isinstance(controller, Controller):
            raise ConfigError(f"observed() needs a tsctl controller, got "
                              f"{type(controller).__name__}")
        if isinstance(controller, ObservedController):
            raise ConfigError("the controller already has a state observer")
        # no Controller.__init__: the state below is the wrapped controller's
        self.inner = controller
        self.name = controller.name
        self.observer = StateObserver(controller.estimate, controller.dt, options)

    # the wrapped controller's state, model and records
    estimate = property(lambda self: self.inner.estimate)
    reference = property(lambda self: self.inner.reference)
    rate = property(lambda self: self.inner.rate)
    dt = property(lambda self: self.inner.dt)
    dof = property(lambda self: self.inner.dof)

    @property
    def state(self) -> np.ndarray:  # type: ignore[override]
        """The wrapped controller's c, ċ, r."""
        return self.inner.state

    @property
    def diagnostics(self) -> Diagnostics:  # type: ignore[override]
        """The wrapped controller's diagnostics."""
        return self.inner.diagnostics

    @property
    def adaptation(self) -> Any:  # type: ignore[override]
        """The wrapped controller's adaptation (``None`` without :meth:`adapt`)."""
        return self.inner.adaptation

    @property
    def velocity_limit(self) -> np.ndarray | None:  # type: ignore[override]
        """The wrapped controller's joint speed limits."""
        return self.inner.velocity_limit

    @property
    def reads_back(self) -> bool:
        """True: the observer predicts with the command the actuator delivered."""
        return True

    @property
    def reads_last_scalars(self) -> bool:
        """The wrapped controller's (its step writes the diagnostics)."""
        return self.inner.reads_last_scalars

    @property
    def options(self) -> ObserverOptions:
        """The observer's settings."""
        return self.observer.options

    @property
    def observer_delay(self) -> int:
        """The delay [control periods] the observer predicts across."""
        return self.observer.delay

    def run_info(self) -> dict[str, Any]:
        """The observer's settings, ``info["observer"]``."""
        return {**self.inner.run_info(), "observer": self.observer.options.to_dict()}

    def __getattr__(self, name: str) -> Any:
        """Any other attribute of the wrapped controller (gains, viable set, ...)."""
        if name == "inner":  # not yet set: no recursion
            raise AttributeError(name)
        return getattr(self.inner, name)

    def reset(self) -> None:
        """Reset the wrapped controller and the observer."""
        self.inner.reset()
        self.observer.reset()

    def brake(self, t: float, duration: float) -> None:
        """The wrapped controller's :meth:`~tsctl.control.Controller.brake`."""
        self.inner.brake(t, duration)

    @property
    def braking(self) -> bool:
        """The wrapped controller's."""
        return self.inner.braking

    @property
    def rate_clipped(self) -> np.ndarray | None:
        """The wrapped controller's."""
        return self.inner.rate_clipped

    def set_last_command(self, u: np.ndarray) -> None:
        """The wrapped controller's :meth:`~tsctl.control.Controller.set_last_command`."""
        self.inner.set_last_command(u)

    def adapt(self, options: Any = None) -> None:
        """The wrapped controller's :meth:`~tsctl.control.Controller.adapt`."""
        self.inner.adapt(options)

    def read_back(self, t: float, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> None:
        """The applied command: to the observer, and to the wrapped controller's identifier.

        ``q``, ``v``: the measurement of the step (the identifier fits the measured q
        itself, not the observer's).
        """
        self.observer.applied(u_applied)
        self.inner.read_back(t, q, v, u_applied)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The wrapped controller's command at the observer's estimate of ``q``, ``v``."""
        check_measurement(q, v, self.inner.dof)
        q_hat, v_hat = self.observer.update(q, v)
        u = self.inner.step(t, q_hat, v_hat)
        self.observer.sent(u)
        return u

    def step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                  q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """:meth:`step` into the arrays given (the wrapped controller's ``step_into``)."""
        check_measurement(q, v, self.inner.dof)
        q_hat, v_hat = self.observer.update(q, v)
        self.inner.step_into(t, q_hat, v_hat, u, q_ref, v_ref)
        self.observer.sent(u)


def observed(controller: Controller, options: ObserverOptions | None = None
             ) -> ObservedController:
    """``controller`` behind a state observer with delay compensation (``--observer``).

    Parameters
    ----------
    controller:
        Any :class:`~tsctl.control.Controller`, not already observed.
    options:
        :class:`~tsctl.estimation.ObserverOptions` (bandwidth [Hz], delay [periods]);
        the delay must be that of the measurement chain. ``None``: the defaults.
    """
    return ObservedController(controller, options)
