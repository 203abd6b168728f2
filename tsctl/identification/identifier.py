"""The online identifier: measured q and the applied command in, x̂ out.

Each control step the loop gives it what a real controller has (:meth:`Identifier.push`,
a copy into a ring buffer, the only part on the control path): the measured q of the
step and the command the actuator delivered over the period that followed,
:math:`\\tau = K\\,\\mathrm{sat}(u)` (27) read back from the D/A. It does not use the
controller's velocity estimate (lagged by its filter, noisy from the quantised q): not
being in the control path, it works ``h`` steps in the past, where a centred local
polynomial fit (Savitzky-Golay, :mod:`.smoothing`) of the measured q over
:math:`[k - 2h, k]` gives :math:`q` and :math:`\\dot q` at :math:`k - h` without lag.
The measurement is ``delay`` periods old (:class:`tsctl.simulation.Sensing`), so the
sample of measurement index :math:`k - h` is the plant at step :math:`k - h - d`, and
its torques are the commands applied then. Every ``decimation`` steps is a sample:
:meth:`Identifier.catch_up`, off the control path (on the model update's worker,
:mod:`.updater`), takes every sample due since its last call, in order: it evaluates the
momentum regressors (:mod:`.regressor`) there, adds a filtered row per joint
(:mod:`.filter`) to the estimator (:mod:`.estimator`), and keeps the last ``WINDOW``
samples' rows, on which :meth:`Identifier.residual_rms` tells how well a parameter
vector explains the recent measurements and :meth:`Identifier.noise_rms` how much of
that the measurement noise explains. Which steps are samples, and what each sees, depend
on the pushes only, not on when :meth:`~Identifier.catch_up` runs: the samples, and so
every estimate, are the same whether it runs at every step or every 50.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import ConfigError
from ..robot import Robot
from . import kernels as K
from .checks import number
from .estimator import ParameterEstimator
from .filter import MomentumFilter
from .parameters import (
    FRICTION_FLOOR,
    armature_parameters,
    armature_scale,
    dynamic_parameters,
    friction_parameters,
    prior_scale,
)
from .regressor import MomentumRegressor
from .smoothing import LocalFit

WINDOW = 50  # samples kept for the residual test (0.25 s at 200 Hz)
LOG_SLACK = 1024  # [steps] pushes the ring buffer holds beyond a sample's span (1 s at 1 kHz)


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
        Row error standard deviation relative to :math:`\\tau^{max}`, besides the
        measurement noise the fit finds (:meth:`Identifier.noise_rms`).
    forgetting:
        Data forgetting ρ per sample (1: none; the prior is never forgotten).
    smoothing:
        Half width h of the centred fit of q [s] (:mod:`.smoothing`); the samples are
        this much (plus the measurement delay) in the past.
    order:
        Degree of the fit's polynomial.
    """

    sample_rate: float = 200.0
    cutoff: float = 5.0
    stick_velocity: float = 0.05
    friction: bool = True
    prior: float = 1.0
    noise: float = 0.002
    forgetting: float = 1.0
    smoothing: float = 0.05
    order: int = 3

    def __post_init__(self) -> None:
        for name in ("sample_rate", "cutoff", "stick_velocity", "prior", "noise",
                     "smoothing"):
            number(f"identification {name}", getattr(self, name), 0.0, low_open=True)
        number("identification forgetting", self.forgetting, 0.0, 1.0, low_open=True)
        number("identification order", self.order, 1, 5, integer=True)
        if not isinstance(self.friction, bool):
            raise ConfigError(f"identification friction must be true or false, got "
                              f"{self.friction!r}")


def row_noise_gain(c1: np.ndarray, decimation: int, a: float, period: float
                   ) -> tuple[float, float]:
    r"""Noise of a filtered momentum row per unit :math:`\sigma_q` and inertia, and κ.

    The rows hold :math:`F[(p_j - p_{j-1})/T]` (:mod:`.filter`) with
    :math:`p_j = M\dot{\bar q}_j`, :math:`\dot{\bar q}_j = c_1^T w_j`: for white
    measurement noise of standard deviation :math:`\sigma_q` the row's noise is
    :math:`M\,n`, :math:`n = g^T\epsilon`, with g the sum over the filter's memory of
    :math:`(1 - a)a^m` times the difference of two fits ``decimation`` steps apart,
    over T. Returns :math:`\|g\|` [1/s²] and
    :math:`\kappa = 1 + 2\sum_{l \ge 1}\rho_l`, ρ the correlation of rows l samples
    apart: κ rows count as one in the estimator.
    """
    terms = max(1, int(math.ceil(math.log(1e-6) / math.log(a)))) if 0 < a < 1 else 1
    width = c1.size
    diff = np.zeros(width + decimation)
    diff[decimation:] += c1  # the newer fit (index 0 = the oldest measurement)
    diff[:width] -= c1
    diff /= period
    length = diff.size + decimation * (2 * terms + 1)
    g = np.zeros(length)
    for m in range(terms):
        start = length - diff.size - m * decimation
        g[start:start + diff.size] += (1.0 - a) * a ** m * diff
    norm2 = K.dot(g, g)
    rho = [K.dot(g[:-lag * decimation], g[lag * decimation:]) / norm2
           for lag in range(1, length // decimation)]
    return math.sqrt(norm2), max(1.0, 1.0 + 2.0 * math.fsum(rho))


class Identifier:
    """Online estimate x̂ = [θ; θ_a; θ_f] of ``robot``'s dynamic parameters.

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
        self.inertial = k = x0.size  # then the armature's n columns, then friction's
        self.friction_column = k + n
        x0 = np.r_[x0, armature_parameters(robot.model)]
        if o.friction:
            x0 = np.r_[x0, friction_parameters(robot.friction)]
        self.regressor = MomentumRegressor(robot.model, robot.pin_q)
        self._mass = (robot.model, robot.model.createData(), robot.pin_q)
        period = self.decimation * dt
        self.filter = MomentumFilter(n, x0.size, period, o.cutoff)
        half = max(o.order, int(round(o.smoothing / dt)))
        self.fit = LocalFit(n, half, o.order, dt)
        self.set_timing(0, 0.5)
        self.noise_gain, self.correlation = row_noise_gain(self.fit.c1, self.decimation,
                                                           self.filter.a, period)
        self.floor = o.noise * np.asarray(robot.torque_limit, dtype=float)
        # what static friction may hold at rest [N·m]: the Coulomb bound, with its prior's
        # floor, the standard deviation a resting joint's row carries
        self.rest_friction = robot.friction.static_bound() + FRICTION_FLOOR * np.asarray(
            robot.torque_limit, dtype=float)
        scale = prior_scale(robot.model, robot.torque_limit, o.prior,
                            robot.friction if o.friction else None)
        scale = np.r_[scale[:k], armature_scale(robot.model, o.prior), scale[k:]]
        self.estimator = ParameterEstimator(x0, scale, self.floor,
                                            o.forgetting ** self.decimation)
        self.reset()

    def set_timing(self, delay: int, lead: float) -> None:
        r"""How the measured q is timed; resets the samples.

        ``delay`` d [periods]: the measurement's delay (the sensing chain's). ``lead``
        δ [periods]: how far the velocity :math:`(q[k+1] - q[k])/\Delta t` that moved
        the plant over a period is ahead of the period's middle: 0 for a plant in
        continuous time, :math:`1/(2s)` for semi-implicit Euler on s sub-steps
        (:class:`tsctl.simulation.Simulator`; 0.5 at the control rate). The torque of a
        sample's interval is then the mean of its ``decimation`` + 1 commands with the
        weights :math:`[\tfrac12 - \delta, 1, \dots, 1, \tfrac12 + \delta]`.
        """
        if not (isinstance(delay, (int, np.integer)) and delay >= 0):
            raise ConfigError(f"measurement delay must be a whole number >= 0, got {delay!r}")
        if not 0.0 <= lead <= 0.5:
            raise ConfigError(f"velocity lead must be in [0, 0.5] periods, got {lead!r}")
        self.delay, self.lead = int(delay), float(lead)
        weights = np.ones(self.decimation + 1)
        weights[0], weights[-1] = 0.5 - lead, 0.5 + lead
        self.torque_kernel = K.convolve(self.fit.kernel, weights) / self.decimation
        # a sample at push count c reads q[c - size, c) and u[c - 1 - d - K, c - 1 - d)
        self.span = max(self.fit.size, self.torque_kernel.size + self.delay + 1)
        if hasattr(self, "_q_log"):
            self.reset()

    def reset(self) -> None:
        """Back to the prior, no samples."""
        self.estimator.reset()
        self.filter.reset()
        n, p = self.n, self.estimator.x0.size
        size = self.span + LOG_SLACK
        self._q_log, self._u_log = np.zeros((size, n)), np.zeros((size, n))
        self.count = 0  # pushes so far
        self._next = self.span  # the push count of the next sample
        self.lost = 0  # samples whose pushes were overwritten before catch_up read them
        self._window = np.empty((self.fit.size, n))
        self._last_min = np.full(n, -np.inf)  # min of sign·q̇ over the last window
        self._last_sign = np.ones(n)
        self._friction_last = np.zeros(n)
        self._phi = np.zeros((WINDOW, n, p))  # the last WINDOW samples' rows
        self._y = np.zeros((WINDOW, n))
        self._rows = np.zeros((WINDOW, n), dtype=bool)
        self._noise = np.zeros((WINDOW, n))  # the rows' measurement-noise std [N·m]
        self._slot = 0
        self.rows_used = 0
        self.rows_per_joint = np.zeros(n, dtype=int)
        self._P, self._G = np.zeros((n, p)), np.zeros((n, p))
        self._torque_now = np.empty(n)
        self._fit_out = (np.empty(n), np.empty(n), np.empty(n),
                         np.empty((self.fit.D.shape[0], n)), np.zeros(n, dtype=np.bool_),
                         np.zeros(n, dtype=np.bool_))
        self._last_max = np.full(n, np.inf)  # largest |q̇| over the last window

    def push(self, q: np.ndarray, u_applied: np.ndarray) -> None:
        """One control step: the measured ``q`` and the command applied after it.

        The only call on the control path: a copy into the ring buffer.
        """
        k = self.count % self._q_log.shape[0]
        self._q_log[k] = q
        self._u_log[k] = u_applied
        self.count += 1

    def catch_up(self, count: int | None = None) -> int:
        """Take every sample due up to push ``count`` (default: all pushes); their number.

        A sample whose pushes were already overwritten (a worker more than
        :data:`LOG_SLACK` steps behind) is skipped and counted in :attr:`lost`.
        """
        count = self.count if count is None else min(count, self.count)
        done = 0
        while self._next <= count:
            c = self._next
            self._next += self.decimation
            if self._sample(c):
                done += 1
            else:
                self.lost += 1
        return done

    def observe(self, q: np.ndarray, v: np.ndarray, u_applied: np.ndarray) -> bool:
        """:meth:`push` and :meth:`catch_up` at once; whether this step was a sample.

        ``v`` (the controller's velocity estimate) is not used (module doc).
        """
        self.push(q, u_applied)
        return self.catch_up() > 0

    def window(self) -> np.ndarray:
        """The measured q of the latest sample's fit window (width, n), oldest first."""
        c = self._next - self.decimation
        K.ring_window(self._q_log, c - self.fit.size, self.fit.size, self._window)
        return self._window.copy()

    def _sample(self, c: int) -> bool:
        r"""The sample of push count ``c``; False if its pushes were overwritten.

        The fit of :math:`q[c - W, c)` gives q̄, q̇̄ at its centre; the torque is the
        k-smoothed mean of the commands applied while the plant was at the window's
        states: measured ``delay`` periods later, so the newest is ``delay + 1`` steps
        old (:mod:`.smoothing`). A joint's row is valid while its Coulomb term is known:
        one sign, faster than v_stick, over the interval's two windows (the span of the
        smoothed torque).
        """
        size, fit = self._q_log.shape[0], self.fit
        K.ring_window(self._q_log, c - fit.size, fit.size, self._window)
        first = c - 1 - self.delay - self.torque_kernel.size
        K.weighted_rows(self.torque_kernel, self._u_log, first, self._torque_now)
        if self.count - (c - self.span) > size:  # overwritten while (or before) read
            return False
        q, v, sigma_q, velocities, valid, resting = self._fit_out
        fit.sample_into(self._window, q, v, velocities, sigma_q)
        K.stick_test(velocities, fit.centre_row, self.options.stick_velocity,
                     self._last_min, self._last_sign, self._last_max, valid, resting)
        torque = self.gain * self._torque_now
        P, G = self._P, self._G
        self.regressor.terms_into(q, v, P, G)
        for i in range(self.n):  # the armature's momentum a_i q̇_i (its G columns stay 0)
            P[i, self.inertial + i] = v[i]
        if self.known_friction is None:
            K.friction_regressor(v, G[:, self.friction_column:], self.options.stick_velocity)
        else:
            f = np.where(np.abs(v) < self.options.stick_velocity, 0.0,
                         self.known_friction.torque(v))
            torque -= 0.5 * (self._friction_last + f)
            self._friction_last = f
        # a resting joint's static friction is unknown within its bound: noise of its row
        noise = np.sqrt(self._row_noise(q, sigma_q) ** 2
                        + np.where(resting, self.rest_friction ** 2, 0.0))
        self.estimator.noise = np.sqrt(self.floor ** 2 + self.correlation * noise ** 2)
        rows = self.filter.sample(P, G, torque, valid | resting)
        if rows.any():
            self.estimator.add(self.filter.phi, self.filter.y, rows)
            self.rows_used += int(rows.sum())
            self.rows_per_joint += rows
            k = self._slot
            self._phi[k], self._y[k], self._rows[k] = self.filter.phi, self.filter.y, rows
            self._noise[k] = noise
            self._slot = (k + 1) % WINDOW
        return True

    def _row_noise(self, q: np.ndarray, sigma_q: np.ndarray) -> np.ndarray:
        r"""Standard deviation of each joint's row from the measurement noise [N·m].

        :math:`\|g\|\sqrt{\sum_j M_{ij}^2\hat\sigma_{q,j}^2}` (:func:`row_noise_gain`),
        with the estimate's M at the sample.
        """
        if not sigma_q.any():
            return np.zeros(self.n)
        model, data, pin_q = self._mass
        import pinocchio as pin

        M = pin.crba(model, data, pin_q(q))
        out = np.empty(self.n)
        K.row_noise(M, sigma_q, self.noise_gain, out)
        return out

    def residual_rms(self, x: np.ndarray) -> np.ndarray:
        r"""RMS per joint of :math:`F[y] - F[\Phi]x` on the recent rows [N·m].

        Over the valid rows of the last ``WINDOW`` samples (0 for a joint without any):
        how well the parameters ``x`` explain the recent measurements.
        """
        residual, _ = self._window_rms(x)
        return residual

    def recent_rows(self) -> np.ndarray:
        """Rows per joint among the last ``WINDOW`` samples (n,)."""
        return self._rows.sum(axis=0)

    def noise_rms(self) -> np.ndarray:
        """RMS per joint of the recent rows' measurement noise [N·m].

        The part of :meth:`residual_rms` no parameters can explain.
        """
        _, noise = self._window_rms(self.estimator.x0)
        return noise

    def _window_rms(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        residual, noise = np.empty(self.n), np.empty(self.n)
        K.window_rms(self._phi, self._y, self._rows, np.ascontiguousarray(x, dtype=float),
                     self._noise, residual, noise)
        return residual, noise

    def prediction_std(self) -> np.ndarray:
        """Posterior standard deviation of the last rows' torque [N·m] (0 before any)."""
        return self.estimator.prediction_std(self.filter.phi)
