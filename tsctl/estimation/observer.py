r"""A model-based state observer with delay compensation, on the controller's side.

A controller on real hardware receives :math:`q_m[k]`, the encoder count of
:math:`q(t_{k-d})` (:mod:`tsctl.simulation.sensing`: :math:`d` whole periods of delay,
a quantisation step :math:`\Delta`), and a velocity estimate that lags. It also knows
the commands it sent, and its estimated model. The observer uses all three:

.. math::

    \hat a(\hat q, \hat v, u) &= \hat M(\hat q)^{-1}\big(K u - \hat C(\hat q, \hat v)\hat v
        - \hat g(\hat q) - \hat F_v \hat v - \hat f_c(\hat v)\big) + \hat d \\
    \hat q^- &= \hat q + \Delta t\,\hat v + \tfrac{1}{2}\Delta t^2\,\hat a, \qquad
    \hat v^- = \hat v + \Delta t\,\hat a, \qquad \hat d^- = \hat d \\
    \tilde e &= q_m[k] - \hat q^-, \qquad
    (\hat q, \hat v, \hat d) = (\hat q^-, \hat v^-, \hat d^-) + (\ell_1, \ell_2, \ell_3)\,\tilde e

per joint, with :math:`\hat a` one forward-dynamics call (Pinocchio's ABA) of the
estimated model and :math:`u` the command applied over the period (the controller's
own, clipped to :math:`u^{max}`, or the one read back from the D/A). The state
:math:`\hat d` [rad/s²] is the acceleration the model misses (model error, an
actuator lag), held constant between samples: it gives the observer integral action,
so a wrong model does not bias :math:`\hat v`. That estimate is of the state at
:math:`t_{k-d}`, the time of the sample; the observer then predicts it :math:`d`
periods forward with the same model and the :math:`d` commands sent since, which gives
the controller :math:`\hat q(t_k), \hat v(t_k)`.

The gains :math:`\ell` place the three eigenvalues of the error dynamics
:math:`e^+ = (I - \ell H)A\,e` (:math:`A` the constant-acceleration transition over
:math:`\Delta t`, :math:`H = [1, 0, 0]`) at :math:`p = e^{-2\pi f_o\Delta t}`,
:math:`f_o` the observer's bandwidth [Hz] (:func:`observer_gains`). Since the model
carries the motion, the innovation only corrects the model's error: the bandwidth can
sit well below a filter's that must follow the motion itself, and the quantisation
noise reaches :math:`\hat v` attenuated.

What it assumes: the delay :math:`d` is known (a property of the hardware), the model
is the controller's (the identified one with ``--adapt``). What it never uses: the
plant's model or state. Sources: Luenberger observers with a disturbance state
(extended-state observers) and Smith-predictor delay compensation; ``docs/method.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

from ..control.kernels import COULOMB_NEGATIVE, COULOMB_POSITIVE, VISCOUS
from ..control.model import EstimatedModel
from ..exceptions import ConfigError
from ..run_size import MAX_STEPS, check_count, check_memory
from ..simulation.kernels import saturate

DEFAULT_BANDWIDTH = 20.0  # [Hz] f_o of the observer's error dynamics (three poles)


@dataclass(frozen=True)
class ObserverOptions:
    """The observer's settings.

    Parameters
    ----------
    bandwidth:
        :math:`f_o` [Hz]: the three poles of the estimation error sit at
        :math:`e^{-2\\pi f_o \\Delta t}`. Below the Nyquist rate of the control loop.
    delay:
        The measurement delay :math:`d` [control periods] the observer predicts across,
        a whole number >= 0 (that of the hardware; ``tsctl run`` takes the sensing
        chain's unless ``--observer-delay`` is given).
    """

    bandwidth: float = DEFAULT_BANDWIDTH
    delay: int = 0

    def __post_init__(self) -> None:
        """One-line errors for values no rate can accept."""
        if isinstance(self.bandwidth, bool) or not (
                isinstance(self.bandwidth, (int, float)) and math.isfinite(self.bandwidth)
                and self.bandwidth > 0):
            raise ConfigError(f"observer bandwidth must be a finite number > 0 Hz, got "
                              f"{self.bandwidth!r}")
        if isinstance(self.delay, bool) or not (
                isinstance(self.delay, (int, float)) and math.isfinite(self.delay)
                and self.delay >= 0 and float(self.delay).is_integer()):
            raise ConfigError(f"observer delay must be a whole number of periods >= 0, got "
                              f"{self.delay!r}")
        check_count("the observer's delay --observer-delay (run.observer_delay)", self.delay,
                    MAX_STEPS, "a delay longer than any run the control loop can hold")

    def check_rate(self, rate: float) -> None:
        """Raise :class:`~tsctl.ConfigError` unless the bandwidth is below ``rate / 2``.

        Parameters
        ----------
        rate:
            Control rate [Hz].
        """
        if self.bandwidth >= rate / 2.0:
            raise ConfigError(f"observer bandwidth {self.bandwidth:g} Hz is not below the "
                              f"Nyquist rate {rate / 2.0:g} Hz of the {rate:g} Hz control loop")

    def to_dict(self) -> dict[str, float | int]:
        """JSON-ready dictionary of the fields."""
        return {"bandwidth": float(self.bandwidth), "delay": int(self.delay)}


def transition(dt: float) -> np.ndarray:
    """:math:`A` (3, 3): constant acceleration over ``dt`` [s] for the state (q, v, d)."""
    return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def observer_gains(bandwidth: float, dt: float) -> np.ndarray:
    """Gains :math:`\\ell` (3,) placing the eigenvalues of :math:`(I - \\ell H)A` at ``p``.

    :math:`p = e^{-2\\pi f_o \\Delta t}`, a triple pole; ``bandwidth`` :math:`f_o` [Hz],
    ``dt`` [s]. :math:`\\det(zI - A + \\ell HA)` is affine in :math:`\\ell` (a rank-one
    change), so its coefficients at :math:`\\ell = 0` and at the unit vectors give a
    3 × 3 linear system for those of :math:`(z - p)^3`.
    """
    A, H = transition(dt), np.array([[1.0, 0.0, 0.0]])
    p = math.exp(-2.0 * math.pi * bandwidth * dt)
    want = np.poly([p, p, p])[1:]

    def coefficients(gain: np.ndarray) -> np.ndarray:
        return np.real(np.poly(A - np.outer(gain, H @ A)))[1:]

    base = coefficients(np.zeros(3))
    columns = np.column_stack([coefficients(e) - base for e in np.eye(3)])
    return np.linalg.solve(columns, want - base)


class StateObserver:
    """The observer of one run (module docstring): ``update`` once per period.

    Parameters
    ----------
    estimate:
        The controller's model (read afresh every call: an adaptive controller's model
        changes during the run).
    dt:
        Control period [s].
    options:
        See :class:`ObserverOptions`.
    """

    def __init__(self, estimate: EstimatedModel, dt: float,
                 options: ObserverOptions | None = None) -> None:
        self.options = options = ObserverOptions() if options is None else options
        options.check_rate(1.0 / dt)
        self.estimate = estimate
        self.dt = dt
        self.delay = int(options.delay)
        check_memory(f"the observer's command history of {self.delay + 1} periods",
                     8.0 * (self.delay + 1) * estimate.robot.dof,
                     "lower --observer-delay (run.observer_delay)")
        self.gains = observer_gains(options.bandwidth, dt)
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next :meth:`update` starts from its measurement."""
        n = self.estimate.robot.dof
        self.q, self.v, self.d = np.zeros(n), np.zeros(n), np.zeros(n)
        # the commands of the last d + 1 periods, oldest first: u_{k-d-1}, ..., u_{k-1}
        self.commands = np.zeros((self.delay + 1, n))
        self.k = 0  # periods seen
        self._datas: dict[int, tuple[pin.Model, pin.Data]] = {}  # per model in use
        self._tau = np.empty(n)  # the torque of each prediction

    def acceleration(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """:math:`\\hat M^{-1}(K u - \\hat C\\hat v - \\hat g - \\hat F_v\\hat v - \\hat f_c)`.

        One ABA call of the estimated model [rad/s²], the disturbance not included; the
        torque :math:`K u - \\hat F_v\\hat v - \\hat f_c` is one compiled call
        (:func:`observer_torque`).
        """
        m = self.estimate
        model = m.model
        entry = self._datas.get(id(model))
        if entry is None or entry[0] is not model:  # a new robot or model: its data, once
            if len(self._datas) >= 4:  # an adaptive model alternates between two buffers
                self._datas.clear()
            entry = self._datas[id(model)] = (model, model.createData())
        tau = self._tau
        observer_torque(u, v, m.robot.command_gain, m.kernel_model, tau)
        return pin.aba(model, entry[1], m.pin_q(q), v, tau)

    def _advance(self, q: np.ndarray, v: np.ndarray, u: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """The state one period on under the model, the disturbance and command ``u``."""
        n = q.shape[0]
        q_next, v_next = np.empty(n), np.empty(n)
        observer_advance(q, v, self.acceleration(q, v, u), self.d, self.dt, q_next, v_next)
        return q_next, v_next

    def update(self, q_m: np.ndarray, v_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The estimate of :math:`q(t_k), \\dot q(t_k)` from this period's measurement.

        ``q_m`` [rad or m], the (delayed) measured position; ``v_m``, the chain's
        velocity estimate, used only to start (the first call). Call :meth:`sent`
        with the command of this period before the next call. Returns new arrays.
        """
        if self.k == 0:  # start at the measurement
            self.q, self.v = np.array(q_m, dtype=float), np.array(v_m, dtype=float)
            self.d[:] = 0.0
        elif self.k > self.delay:  # the sample is of t_{k-d}, after the start
            q, v = self._advance(self.q, self.v, self.commands[0])
            observer_correct(q, v, np.asarray(q_m, dtype=float), self.gains, self.d)
            self.q, self.v = q, v
        # else: samples of t <= 0, the arm held at the start: nothing new to correct
        ahead = min(self.k, self.delay)  # commands sent since the sample's time
        q, v = self.q, self.v
        for j in range(self.delay + 1 - ahead, self.delay + 1):
            q, v = self._advance(q, v, self.commands[j])
        return q.copy(), v.copy()

    def sent(self, u: np.ndarray) -> None:
        """Record the command of this period [command unit] (clipped to :math:`u^{max}`)."""
        observer_sent(self.commands, np.asarray(u, dtype=float),
                      self.estimate.robot.command_limit)
        self.k += 1

    def applied(self, u_applied: np.ndarray) -> None:
        """Replace the last command by the one the actuator delivered (read back)."""
        self.commands[-1] = u_applied


@njit(cache=True)
def observer_torque(u: np.ndarray, v: np.ndarray, gain: np.ndarray, model: np.ndarray,
                    tau: np.ndarray) -> None:
    """:math:`K u - \\hat F_v v - \\hat f_c(v)` into ``tau`` [N·m], as ``Friction.torque``.

    ``model``: the estimate's kernel rows (:attr:`tsctl.control.EstimatedModel.kernel_model`);
    the Coulomb term only when the estimate has one, :math:`\\hat f_c(0) = \\hat f_c^+`.
    """
    n = u.shape[0]
    coulomb = False
    for i in range(n):
        coulomb = coulomb or model[COULOMB_POSITIVE, i] != 0.0 or model[COULOMB_NEGATIVE, i] != 0.0
    for i in range(n):
        vi = v[i]
        f = model[VISCOUS, i] * vi
        if coulomb:
            f = f + (model[COULOMB_POSITIVE, i] if vi >= 0.0 else -model[COULOMB_NEGATIVE, i])
        tau[i] = gain[i] * u[i] - f


@njit(cache=True)
def observer_advance(q: np.ndarray, v: np.ndarray, a: np.ndarray, d: np.ndarray, dt: float,
                     q_next: np.ndarray, v_next: np.ndarray) -> None:
    """One period of constant acceleration :math:`a + \\hat d` into ``q_next, v_next``."""
    h = 0.5 * dt * dt
    for i in range(q.shape[0]):
        ai = a[i] + d[i]
        q_next[i] = q[i] + dt * v[i] + h * ai
        v_next[i] = v[i] + dt * ai


@njit(cache=True)
def observer_correct(q: np.ndarray, v: np.ndarray, q_m: np.ndarray, gains: np.ndarray,
                     d: np.ndarray) -> None:
    """The correction by the innovation :math:`\\tilde e = q_m - \\hat q^-`, in place.

    :math:`\\hat q = \\hat q^- + \\ell_1\\tilde e`, :math:`\\hat v = \\hat v^- +
    \\ell_2\\tilde e`, :math:`\\hat d = \\hat d + \\ell_3\\tilde e` (``q``, ``v`` hold the
    prediction on entry).
    """
    l1, l2, l3 = gains[0], gains[1], gains[2]
    for i in range(q.shape[0]):
        innovation = q_m[i] - q[i]  # ẽ
        q[i] = q[i] + l1 * innovation
        v[i] = v[i] + l2 * innovation
        d[i] = d[i] + l3 * innovation


@njit(cache=True)
def observer_sent(commands: np.ndarray, u: np.ndarray, limit: np.ndarray) -> None:
    """Shift the command history one period and append ``u`` clipped to ``±limit``.

    A NaN command stays NaN, as ``np.clip`` keeps it.
    """
    for j in range(commands.shape[0] - 1):
        commands[j] = commands[j + 1]
    last = commands.shape[0] - 1
    for i in range(u.shape[0]):
        commands[last, i] = saturate(u[i], limit[i])
