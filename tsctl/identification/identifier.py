"""The online identifier: measured q, the velocity estimate and the applied command in, x̂ out.

Each control step it is given what a real controller has: the measurement of the step
(q and the velocity estimate q̇ it was given) and the command the actuator delivered over
the period that followed, :math:`\\tau = K\\,\\mathrm{sat}(u)` (27) read back from
the D/A. Every ``decimation`` steps it evaluates the momentum regressors
(:mod:`.regressor`), adds a filtered row per joint (:mod:`.filter`) to the estimator
(:mod:`.estimator`), and keeps the last ``WINDOW`` samples' rows, on which
:meth:`Identifier.residual_rms` tells how well a parameter vector explains the recent
measurements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ConfigError
from ..robot import Robot
from .estimator import ParameterEstimator
from .filter import MomentumFilter
from .parameters import dynamic_parameters, friction_parameters, prior_scale
from .regressor import MomentumRegressor, friction_regressor

WINDOW = 50  # samples kept for the residual test (0.25 s at 200 Hz)


@dataclass(frozen=True)
class IdentificationOptions:
    """Settings of the identifier (defaults chosen on the CITEDI arm and the Panda).

    Attributes
    ----------
    sample_rate:
        Rate of the regression samples [Hz] (a divisor of the control rate's steps).
    cutoff:
        Low-pass cut-off of both sides [Hz].
    stick_velocity:
        :math:`v_{stick}` [rad/s]: a joint slower than this is at a Coulomb stick and
        its rows are excluded.
    friction:
        Identify :math:`F_v, f_c^\\pm` too (else the estimate's friction is taken as known).
    prior:
        Prior standard deviation relative to the body's scale (:func:`.prior_scale`).
    noise:
        Row error standard deviation relative to :math:`\\tau^{max}`.
    forgetting:
        Data forgetting ρ per sample (1: none; the prior is never forgotten).
    """

    sample_rate: float = 200.0
    cutoff: float = 20.0
    stick_velocity: float = 0.05
    friction: bool = True
    prior: float = 1.0
    noise: float = 0.002
    forgetting: float = 1.0

    def __post_init__(self) -> None:
        for name in ("sample_rate", "cutoff", "stick_velocity", "prior", "noise"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"identification {name} must be a finite number > 0, "
                                  f"got {value!r}")
        if not 0.0 < self.forgetting <= 1.0:
            raise ConfigError(f"forgetting must be in (0, 1], got {self.forgetting}")


class Identifier:
    """Online estimate x̂ = [θ; θ_f] of ``robot``'s dynamic parameters.

    Parameters
    ----------
    robot:
        The estimate: its parameters are the prior mean, its K converts commands.
    dt:
        Control period [s].
    options:
        See :class:`IdentificationOptions`.
    """

    def __init__(self, robot: Robot, dt: float,
                 options: IdentificationOptions | None = None) -> None:
        self.options = o = options or IdentificationOptions()
        self.decimation = max(1, int(round(1.0 / (o.sample_rate * dt))))
        n = robot.dof
        self.n, self.gain = n, np.asarray(robot.command_gain, dtype=float)
        self.known_friction = None if o.friction else robot.friction
        x0 = dynamic_parameters(robot.model)
        self.inertial = x0.size
        if o.friction:
            x0 = np.r_[x0, friction_parameters(robot.friction)]
        self.regressor = MomentumRegressor(robot.model, robot.pin_q)
        self.filter = MomentumFilter(n, x0.size, self.decimation * dt, o.cutoff)
        noise = o.noise * robot.torque_limit
        self.estimator = ParameterEstimator(
            x0, prior_scale(robot.model, robot.torque_limit, o.prior,
                            robot.friction if o.friction else None), noise,
            o.forgetting ** self.decimation)
        self.reset()

    def reset(self) -> None:
        """Back to the prior, no samples."""
        self.estimator.reset()
        self.filter.reset()
        self._count = 0
        self._acc = np.zeros(self.n)  # Σ sat(u) over the interval
        self._vmin = np.full(self.n, np.inf)  # min of sign(q̇_start)·q̇ over the interval
        self._sign = np.ones(self.n)
        self._friction_last = np.zeros(self.n)
        p = self.estimator.x0.size
        self._phi = np.zeros((WINDOW, self.n, p))  # the last WINDOW samples' rows
        self._y = np.zeros((WINDOW, self.n))
        self._rows = np.zeros((WINDOW, self.n), dtype=bool)
        self._slot = 0
        self.rows_used = 0

    def observe(self, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> bool:
        """One control step; returns whether a regression sample was taken."""
        np.minimum(self._vmin, v * self._sign, out=self._vmin)
        sampled = self._count == 0
        if sampled:
            self._sample(q, v)
        self._acc += u_applied
        self._count = (self._count + 1) % self.decimation
        return sampled

    def _sample(self, q: np.ndarray, v: np.ndarray) -> None:
        y_p, y_h = self.regressor.terms(q, v)
        if self.known_friction is None:
            p, n = self.inertial, self.n
            P = np.zeros((n, p + 3 * n))
            G = np.empty((n, p + 3 * n))
            P[:, :p], G[:, :p], G[:, p:] = y_p, y_h, friction_regressor(v)
            friction = 0.0
        else:
            P, G = y_p, y_h
            f = self.known_friction.torque(v)
            friction, self._friction_last = 0.5 * (self._friction_last + f), f
        valid = self._vmin > self.options.stick_velocity
        tau = self.gain * self._acc / self.decimation - friction
        rows = self.filter.sample(P, G, tau, valid)
        if rows.any():
            self.estimator.add(self.filter.phi, self.filter.y, rows)
            self.rows_used += int(rows.sum())
            k = self._slot
            self._phi[k], self._y[k], self._rows[k] = self.filter.phi, self.filter.y, rows
            self._slot = (k + 1) % WINDOW
        self._acc[:] = 0.0
        self._sign = np.where(v >= 0.0, 1.0, -1.0)
        self._vmin[:] = np.abs(v)

    def residual_rms(self, x: np.ndarray) -> np.ndarray:
        r"""RMS per joint of :math:`F[y] - F[\Phi]x` on the recent rows [N·m].

        Over the valid rows of the last ``WINDOW`` samples (0 for a joint without any):
        how well the parameters ``x`` explain the recent measurements.
        """
        r = np.where(self._rows, self._y - self._phi @ x, 0.0)
        count = np.maximum(self._rows.sum(axis=0), 1)
        return np.sqrt((r * r).sum(axis=0) / count)

    def prediction_std(self) -> np.ndarray:
        """Posterior standard deviation of the last rows' torque [N·m] (0 before any)."""
        return self.estimator.prediction_std(self.filter.phi)
