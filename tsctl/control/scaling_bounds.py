"""Admissible time-scaling acceleration, (20)-(21), velocity limits, and the logic (26).

:func:`scaling_bounds` and :func:`select_scaling_acceleration` are compiled with numba:
the time-scaling step calls them (and :func:`velocity_scaling_bounds`,
:func:`limit_by_velocity`) from its compiled kernel
(:mod:`tsctl.control.kernels`), and Python code calls the same functions.
:func:`joint_scaling_bounds` is the per-joint form in numpy, the reference the tests
check the compiled reduction against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def joint_scaling_bounds(beta1: np.ndarray, beta2: np.ndarray, u_max: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint :math:`\\ddot c_i^{min}`, :math:`\\ddot c_i^{max}` as printed after (19).

    For :math:`\\beta_{1i} > 0`: :math:`\\ddot c_i^{max} = (u_i^{max} - \\beta_{2i})/\\beta_{1i}`,
    :math:`\\ddot c_i^{min} = (-u_i^{max} - \\beta_{2i})/\\beta_{1i}`; the two swap for
    :math:`\\beta_{1i} < 0`; :math:`\\beta_{1i} = 0` gives :math:`(-\\infty, \\infty)`.
    """
    beta1 = np.asarray(beta1, dtype=float)
    zero = beta1 == 0.0
    safe = np.where(zero, 1.0, beta1)
    with np.errstate(over="ignore"):  # a tiny beta1 gives an infinite bound, as it should
        upper = (u_max - beta2) / safe
        lower = (-u_max - beta2) / safe
    c_max = np.where(zero, np.inf, np.where(beta1 > 0, upper, lower))
    c_min = np.where(zero, -np.inf, np.where(beta1 > 0, lower, upper))
    return c_min, c_max


@njit(cache=True, error_model="numpy")
def scaling_bounds(beta1: np.ndarray, beta2: np.ndarray, u_max: np.ndarray
                   ) -> tuple[float, float]:
    """Admissible interval of :math:`\\ddot c`, reduced over joints, (20)-(21).

    :math:`\\ddot c^{min} = \\max_i \\ddot c_i^{min}` (21),
    :math:`\\ddot c^{max} = \\min_i \\ddot c_i^{max}` (20), over the joints with
    :math:`\\beta_{1i} \\ne 0` (a joint with :math:`\\beta_{1i} = 0` does not bound
    :math:`\\ddot c`); same result as :func:`joint_scaling_bounds` reduced over joints
    for finite inputs (a joint whose bounds are NaN is skipped, where the reduction of
    :func:`joint_scaling_bounds` would give NaN).
    Since :math:`u^{max} > 0`, the two candidate bounds of a joint are ordered by the sign
    of :math:`\\beta_{1i}`, so min/max of the pair select them. Compiled (numba).
    """
    c_min, c_max = -math.inf, math.inf
    for i in range(beta1.shape[0]):
        b1 = beta1[i]
        if b1 != 0.0:
            upper = (u_max[i] - beta2[i]) / b1  # overflows to ±inf for a tiny b1, rightly
            lower = (-u_max[i] - beta2[i]) / b1
            if upper < lower:  # beta1_i < 0: the candidates swap
                upper, lower = lower, upper
            c_min = max(c_min, lower)  # (21)
            c_max = min(c_max, upper)  # (20)
    return c_min, c_max


@njit(cache=True)
def next_path_speed(s: float, s_dot: float, s_ddot: float, c: float, c_dot: float,
                    dt: float) -> tuple[float, float]:
    """``(A, κ)`` of the next step's path speed :math:`\\dot\\sigma^+ = A + \\kappa\\ddot c`.

    With :math:`\\ddot c` and :math:`\\ddot s` held over the period (22)-(23):
    :math:`s^+ = s + \\Delta t\\dot s + \\tfrac12\\Delta t^2\\ddot s`,
    :math:`\\dot s^+ = \\dot s + \\Delta t\\ddot s`,
    :math:`A = \\dot c s^+ + (c + \\Delta t\\dot c)\\dot s^+`,
    :math:`\\kappa = \\Delta t\\,(s^+ + \\tfrac12\\Delta t\\dot s^+)`.
    """
    s_next = s + dt * s_dot + 0.5 * dt * dt * s_ddot
    s_dot_next = s_dot + dt * s_ddot
    kappa = dt * (s_next + 0.5 * dt * s_dot_next)
    a = c_dot * s_next + (c + dt * c_dot) * s_dot_next
    return a, kappa


@njit(cache=True, error_model="numpy")
def velocity_scaling_bounds(dqd: np.ndarray, v_max: np.ndarray, s: float, s_dot: float,
                            s_ddot: float, c: float, c_dot: float, dt: float
                            ) -> tuple[float, float]:
    """Interval of :math:`\\ddot c` that keeps the next step's joint speeds within ``v_max``.

    The reference's joint velocity is :math:`q_d'(\\sigma)\\dot\\sigma`; the path-speed
    constraint :math:`|q_{d,i}'\\dot\\sigma| \\le v_i^{max}` is
    :math:`|\\dot\\sigma| \\le w = \\min_i v_i^{max}/|q_{d,i}'|`. With :math:`\\ddot c`
    held over the period (22)-(23), :math:`\\dot c^+ = \\dot c + \\Delta t\\ddot c`,
    :math:`c^+ = c + \\Delta t\\dot c + \\tfrac12\\Delta t^2\\ddot c`, and
    :math:`s^+ = s + \\Delta t\\dot s + \\tfrac12\\Delta t^2\\ddot s`,
    :math:`\\dot s^+ = \\dot s + \\Delta t\\ddot s`, the next step's path speed is affine
    in :math:`\\ddot c`:

    .. math::

        \\dot\\sigma^+ = \\dot c^+ s^+ + c^+\\dot s^+ = A + \\kappa\\ddot c, \\qquad
        A = \\dot c s^+ + (c + \\Delta t\\dot c)\\dot s^+, \\quad
        \\kappa = \\Delta t\\,(s^+ + \\tfrac12\\Delta t\\dot s^+)

    so :math:`|\\dot\\sigma^+| \\le w` is
    :math:`\\ddot c \\in [(-w - A)/\\kappa, (w - A)/\\kappa]` for :math:`\\kappa > 0`
    (:math:`q_d'` at the current :math:`\\sigma`, an :math:`O(\\Delta t)` approximation).
    Joints with a non-finite or zero ``v_max``, or :math:`q_{d,i}' = 0`, do not bound it;
    :math:`\\kappa \\le 0` gives :math:`(-\\infty, \\infty)`. Compiled (numba).
    """
    w = math.inf
    for i in range(dqd.shape[0]):
        d = abs(dqd[i])
        if d > 0.0 and v_max[i] > 0.0 and v_max[i] < math.inf:
            w = min(w, v_max[i] / d)
    a, kappa = next_path_speed(s, s_dot, s_ddot, c, c_dot, dt)
    if not (w < math.inf and kappa > 0.0):
        return -math.inf, math.inf
    return (-w - a) / kappa, (w - a) / kappa


@njit(cache=True, error_model="numpy")
def arm_speed_bounds(coefficient: np.ndarray, acceleration: np.ndarray,
                     disturbance: np.ndarray, v: np.ndarray, v_max: np.ndarray, rate: float,
                     b2: np.ndarray, limit: np.ndarray) -> tuple[float, float]:
    r"""Interval of the step's scaling acceleration that keeps the arm's speed within ``v_max``.

    Under computed torque the arm's acceleration is the commanded one plus what the
    model misses, :math:`\ddot q = a + k\,x + \hat d`, affine in the scaling acceleration
    :math:`x` (:math:`\ddot c` with :math:`k = q_d's`, or :math:`\ddot\sigma` with
    :math:`k = q_d'`; ``coefficient`` holds :math:`k`, ``acceleration`` the rest,
    :math:`a = q_d'\gamma + q_d''\dot\sigma^2 + K_v\dot e + K_p e`, tracking error
    included, and ``disturbance`` :math:`\hat d`, :func:`update_disturbance`). Each joint's
    measured speed :math:`\dot q_i` may approach its limit at most at the ``rate``
    :math:`\lambda` [1/s] (a discrete barrier: the predicted speed closes
    :math:`\lambda\Delta t` of its distance to the limit per step):

    .. math::

        -\lambda(v_i^{max} + \dot q_i) \le a_i + \hat d_i + k_i x
        \le \lambda(v_i^{max} - \dot q_i)

    which is :func:`scaling_bounds` with :math:`\beta_1 = k`, :math:`\beta_2 = a + \hat d +
    \lambda\dot q` and the limit :math:`\lambda v^{max}` (``b2``, ``limit``: (n,)
    scratch). A joint without a limit (``inf``) or without authority (:math:`k_i = 0`) does
    not bound it. Where two joints' intervals do not meet, the lower upper bound wins
    (braking). Compiled (numba).
    """
    for i in range(v.shape[0]):
        b2[i] = acceleration[i] + disturbance[i] + rate * v[i]
        limit[i] = rate * v_max[i]
    lo, hi = scaling_bounds(coefficient, b2, limit)
    return min(lo, hi), hi


@njit(cache=True)
def update_disturbance(v: np.ndarray, dt: float, gain: float, disturbance: np.ndarray,
                       last_acceleration: np.ndarray, last_v: np.ndarray) -> None:
    r"""The acceleration the model misses, :math:`\hat d`, from the measured speeds.

    :math:`\hat d \leftarrow \hat d + \beta\,((\dot q_k - \dot q_{k-1})/\Delta t -
    \ddot q^{cmd}_{k-1} - \hat d)`: a first-order low-pass (``gain`` β = Δt/τ) of the
    difference between the arm's measured acceleration over the last period and the one
    the computed-torque law commanded for it (``last_acceleration``, with ``last_v`` the
    speeds it was commanded at; ``last_v`` NaN: no last step, nothing to learn). It is
    what the model error, an unknown payload or a saturated actuator add to the arm's
    acceleration, for the arm-speed barrier's prediction (:func:`arm_speed_bounds`).
    """
    if math.isnan(last_v[0]):
        return
    for i in range(v.shape[0]):
        raw = (v[i] - last_v[i]) / dt - last_acceleration[i]
        disturbance[i] += gain * (raw - disturbance[i])


@njit(cache=True)
def limit_by_velocity(c_min: float, c_max: float, lo: float, hi: float
                      ) -> tuple[float, float]:
    """Torque bounds ``[c_min, c_max]`` (20)-(21) narrowed by the velocity bounds ``[lo, hi]``.

    Where the two intervals meet, their intersection. Where they do not, the torque
    limits win: the bound nearest to the velocity interval, :math:`[\\ddot c^{min},
    \\ddot c^{min}]` if braking is short of ``hi`` (the hardest braking the torque
    allows), :math:`[\\ddot c^{max}, \\ddot c^{max}]` if the torque cannot reach ``lo``.
    Crossed torque bounds stay crossed, with the same :math:`\\ddot c^{min}`, so (26)
    acts as without velocity limits. An inactive velocity interval leaves the bounds
    exactly as they were.
    """
    return max(c_min, min(lo, c_max)), min(c_max, max(hi, c_min))


@njit(cache=True)
def forward_floor(s: float, s_dot: float, s_ddot: float, c: float, c_dot: float, dt: float
                  ) -> float:
    """Smallest :math:`\\ddot c` that keeps the next step's path speed :math:`\\ge 0`.

    With :math:`\\ddot c` held over the period, the next step's path speed is affine in
    :math:`\\ddot c`, :math:`\\dot\\sigma^+ = A + \\kappa\\ddot c` (the same :math:`A,
    \\kappa` as :func:`velocity_scaling_bounds`), so :math:`\\dot\\sigma^+ \\ge 0` is
    :math:`\\ddot c \\ge -A/\\kappa`; :math:`\\kappa \\le 0` gives :math:`-\\infty`.

    Why it is needed. Nothing in (20)-(26) keeps :math:`\\dot\\sigma \\ge 0`. When the
    torque bound of a joint is active, :math:`\\ddot\\sigma` must cancel the
    :math:`q_d''\\dot\\sigma^2` term of (15): :math:`\\ddot\\sigma \\approx
    -(q_{d,i}''/q_{d,i}')\\,\\dot\\sigma^2 + \\ldots` Once the reference runs backwards
    (:math:`\\dot\\sigma < 0`) with :math:`q_{d,i}''/q_{d,i}' > 0`, this Riccati equation
    blows up in finite time: :math:`c` reached :math:`-10^{32}` within 0.1 s on an arm
    whose gravity exceeds a joint's limit (``tests/test_runaway.py``). Holding
    :math:`\\dot\\sigma \\ge 0` keeps the reference on the path: it stops where no
    admissible motion exists, and the actuators saturate. Compiled (numba).
    """
    a, kappa = next_path_speed(s, s_dot, s_ddot, c, c_dot, dt)
    if not kappa > 0.0:
        return -math.inf
    return -a / kappa


@njit(cache=True)
def select_scaling_acceleration(v: float, c_min: float, c_max: float) -> tuple[float, bool]:
    """Switching logic (26): :math:`\\ddot c` from the law's ``v`` and the bounds.

    Returns ``(c_ddot, crossed)``. When the bounds cross (:math:`\\ddot c^{max} <
    \\ddot c^{min}`) no :math:`\\ddot c` keeps every joint admissible; (26) then takes
    :math:`\\min(v, \\ddot c^{min})`: :math:`\\ddot c` never exceeds the law's ``v``
    (it may still be positive), and the actuators saturate. Otherwise
    :math:`\\ddot c = \\mathrm{sat}(v; \\ddot c^{min}, \\ddot c^{max})` (23).
    Compiled (numba).
    """
    if c_max < c_min:
        return (c_min if c_min < v else v), True
    return max(min(v, c_max), c_min), False
