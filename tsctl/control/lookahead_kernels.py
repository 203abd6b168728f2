r"""Compiled arithmetic of the look-ahead step (numba), one call per step.

Layouts as in :mod:`tsctl.control.kernels`, plus:

``state``
    ``[c, ċ, r, σ, σ̇, ρ, T, E, G]``: the first three as every controller reports them
    (:math:`r = \rho`), then the integrated path position and speed, the scale
    :math:`\rho` of the viable set, the time T [s] since the last step that crossed or
    conflicted, E = 1 when a new model has been adopted since then (new evidence: the
    controller's ``adopt_model`` sets it), else 0, and G = 1 from a new set's adoption to
    the first step without a conflict: a state the new set leaves outside brakes at the
    limits without shrinking ρ (the conflict is the plan's change, not evidence against
    the model) (:data:`SIGMA_STATE`, :data:`SIGMA_DOT_STATE`, :data:`RHO_STATE`,
    :data:`QUIET_STATE`, :data:`EVIDENCE_STATE`, :data:`GRACE_STATE`).
``law``
    ``[k_pσ, k_vσ, Δt, k_↓, k_↑, limited, λ, β, k_⇑, T_q, v_1^max, ..., v_n^max]``
    (:data:`KP_SIGMA`, :data:`KV_SIGMA`, :data:`LAW_DT`, :data:`K_DOWN`, :data:`K_UP`,
    :data:`LIMITED`, :data:`SPEED_RATE`, :data:`LAW_DISTURBANCE_GAIN`,
    :data:`K_RECOVER`, :data:`QUIET_TIME`, :data:`LAW_V_MAX` the first of n): ρ recovers
    at :math:`k_\Uparrow` once a new model has been adopted since the last conflict and
    T exceeds :math:`T_q` (the evidence that the shrunk set's limits were the old
    model's), at :math:`k_\uparrow` otherwise; with ``limited`` 1.0 the arm's measured
    speeds are kept within :math:`v^{max}` by the barrier of rate λ
    (:func:`tsctl.control.scaling_bounds.arm_speed_bounds`) with its disturbance
    estimate of gain β (:func:`tsctl.control.scaling_bounds.update_disturbance`).
``viable``
    ``[σ_0, Δ, periodic]`` of the viable set's grid; ``X`` its :math:`X_k`.
``diag``
    The scalar row of :class:`tsctl.control.lookahead.LookaheadDiagnostics`: the row of
    :mod:`tsctl.control.kernels` followed by :data:`CONFLICT`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..paths.kernels import path_at
from ..planning.viable_kernels import interpolate
from .kernels import (
    ACC,
    BAD_MEASUREMENT,
    BETA1,
    C_DDOT,
    C_DDOT_MAX,
    C_DDOT_MIN,
    C_DOT,
    CROSSED,
    DDQD,
    DIAG_C,
    DIAG_C_DOT,
    DIAG_R,
    DISTURBANCE,
    DQD,
    LAST_ACC,
    LAST_V,
    LIMIT,
    SCRATCH_A,
    SCRATCH_B,
    SIGMA,
    SIGMA_DOT,
    STEP_DONE,
    WORK,
    C,
    R,
    all_finite,
    command_bounds,
    keep_command_rate,
    path_gain,
    record_barrier,
    swing_rate,
    swing_time,
    tracking_command,
)
from .scaling_bounds import (
    arm_speed_bounds,
    limit_by_velocity,
    scaling_bounds,
    update_disturbance,
)

SIGMA_STATE, SIGMA_DOT_STATE, RHO_STATE, QUIET_STATE, EVIDENCE_STATE, GRACE_STATE = range(3, 9)
(KP_SIGMA, KV_SIGMA, LAW_DT, K_DOWN, K_UP, LIMITED, SPEED_RATE, LAW_DISTURBANCE_GAIN,
 K_RECOVER, QUIET_TIME, LAW_V_MAX) = range(11)
GRID_START, GRID_STEP, GRID_PERIODIC = range(3)
CONFLICT = 9


@njit(cache=True)
def lookahead_bound(sigma: float, sigma_dot: float, dt: float, X: np.ndarray,
                    viable: np.ndarray, rho: float) -> float:
    r"""Largest :math:`\ddot\sigma`, held for ``dt``, whose next state is in the viable set.

    The set is scaled by ``rho`` :math:`= \rho \in (0, 1]`: :math:`\dot\sigma^2 \le
    \rho X(\sigma)`.

    With :math:`\sigma' = \sigma + \dot\sigma\Delta t + \ddot\sigma\Delta t^2/2`,
    :math:`\dot\sigma' = \dot\sigma + \ddot\sigma\Delta t` and :math:`X` linear around
    :math:`\sigma_p = \sigma + \dot\sigma\Delta t` (value :math:`X_p`, slope :math:`X'`),
    :math:`\dot\sigma'^2 \le X(\sigma')` reads

    .. math::

        \Delta t^2\ddot\sigma^2 + (2\dot\sigma\Delta t - X'\Delta t^2/2)\ddot\sigma
        + \dot\sigma^2 - X_p \le 0,

    whose larger root is returned. Without a real root (the state is already outside) it
    returns the minimiser, the strongest braking the quadratic asks for.
    """
    x_p, slope = interpolate(X, viable[GRID_START], viable[GRID_STEP],
                             viable[GRID_PERIODIC] != 0.0, sigma + sigma_dot * dt)
    if x_p == math.inf:  # no admissible motion near sigma: no look-ahead bound
        return math.inf
    x_p, slope = rho * max(x_p, 0.0), rho * slope
    qa = dt * dt
    qb = 2.0 * sigma_dot * dt - 0.5 * slope * qa
    qc = sigma_dot * sigma_dot - x_p
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return -qb / (2.0 * qa)
    return (-qb + math.sqrt(disc)) / (2.0 * qa)


@njit(cache=True)
def select_path_acceleration(target: float, lo: float, hi: float,
                             lookahead: float) -> tuple[float, bool, bool]:
    r"""The :math:`\ddot\sigma` used, and whether the bounds crossed / conflicted.

    Torque bounds :math:`[\ddot\sigma^{min}, \ddot\sigma^{max}]` non-empty: the law's
    ``target`` clipped to :math:`[\ddot\sigma^{min}, \min(\ddot\sigma^{max},
    \ddot\sigma^{la})]`; if the look-ahead bound is below :math:`\ddot\sigma^{min}`
    (conflict) the torque bound wins: :math:`\ddot\sigma^{min}`, the hardest braking
    within the limits. Torque bounds crossed (no admissible :math:`\ddot\sigma` at
    all): as (26), :math:`\min(\text{target}, \ddot\sigma^{min})`; the look-ahead
    bound, which may then ask for far more braking than the actuators give, is left out
    (it still counts as a conflict when below :math:`\ddot\sigma^{min}`).
    """
    conflict = lookahead < lo
    if hi < lo:  # no admissible sigma_ddot: (26) on the law, the torque bound first
        return (lo if lo < target else target), True, conflict
    if conflict:
        return lo, False, True
    return max(lo, min(target, hi, lookahead)), False, False


@njit(cache=True)
def forward_floor(a: float, sigma_dot: float, dt: float, hi: float) -> tuple[float, bool]:
    r""":math:`\max(\ddot\sigma, -\dot\sigma/\Delta t)`: never backwards along the path.

    Returns the :math:`\ddot\sigma` and whether the floor raised it above the torque
    upper bound ``hi`` :math:`= \ddot\sigma^{max}` (a step beyond the limits, counted as
    crossed, as the forward floor of time-scaling is).
    """
    floor = -sigma_dot / dt
    if a < floor:
        return floor, floor > hi
    return a, False


@njit(cache=True)
def lookahead_command(q: np.ndarray, v: np.ndarray, path_kind: int, path_data: np.ndarray,
                      s: float, s_dot: float, s_ddot: float, finite: bool, arrive: bool,
                      nle: np.ndarray, M: np.ndarray, model: np.ndarray, rows: np.ndarray,
                      law: np.ndarray, viable: np.ndarray, X: np.ndarray, state: np.ndarray,
                      u: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray,
                      diag: np.ndarray) -> int:
    r"""One look-ahead step: ``u`` of (17) in :math:`\ddot\sigma`, ``state`` advanced, ``diag``.

    :math:`u = \beta_{1\sigma}\ddot\sigma + \beta_{2\sigma}` with
    :math:`\beta_{1\sigma} = K^{-1}\hat M q_d'` and :math:`\beta_{2\sigma}` of (19) at
    :math:`\gamma = 0` (:func:`tsctl.control.kernels.tracking_command`); the torque bounds
    on :math:`\ddot\sigma` by :func:`tsctl.control.scaling_bounds` (the form of
    (20)-(21)); the law :math:`\ddot\sigma^* = \ddot s + k_{v\sigma}(\dot s - \dot\sigma)
    [+ k_{p\sigma}(s - \sigma)` on a finite path]; ``arrive`` (a finite timing law has
    ended): :math:`\ddot\sigma^* = +\infty`, the look-ahead bound alone brings
    :math:`\sigma` to rest at :math:`s_f`; :func:`lookahead_bound`,
    :func:`select_path_acceleration`; :math:`\dot\sigma \ge 0` (the floor
    :math:`\ddot\sigma \ge -\dot\sigma/\Delta t`, which counts as crossed where it
    lies above :math:`\ddot\sigma^{max}`, as in time-scaling). Reported in the
    paper's coordinates: :math:`c = \sigma/s`, :math:`\dot c = (\dot\sigma - c\dot s)/s`,
    :math:`\ddot c = (\ddot\sigma - \gamma)/s` with :math:`\gamma` of (14), (13).
    The path at :math:`\sigma`, the finiteness check and ``work`` as in
    :func:`tsctl.control.kernels.time_scaling_command`.
    """
    if not all_finite(q, v):
        return BAD_MEASUREMENT
    gains, work = rows[:WORK], rows[WORK:]
    sigma, sigma_dot, dt = state[SIGMA_STATE], state[SIGMA_DOT_STATE], law[LAW_DT]
    dqd, ddqd = work[DQD], work[DDQD]
    path_at(path_kind, path_data, sigma, q_ref, dqd, ddqd)
    tracking_command(q, v, q_ref, dqd, ddqd, sigma_dot, 0.0, nle, M, gains, model, u, v_ref,
                     work)  # u = beta2 (19) with gamma = 0
    beta1 = work[BETA1]
    path_gain(M, dqd, 1.0, model, beta1)  # K⁻¹ M̂ q_d'
    torque_lo, torque_hi = scaling_bounds(beta1, u, model[LIMIT])
    lo, hi = command_bounds(torque_lo, torque_hi, beta1, u, work)  # and the rate's
    evidence = torque_lo  # the bound a conflict is judged by: the rate's is no model error
    swing = swing_time(beta1, u, torque_lo, work, dt)  # to brake at full torque
    limited = law[LIMITED] != 0.0
    if limited:  # the arm's speeds, tracking error included (q̈ = a + q_d' σ̈ + d̂)
        update_disturbance(v, dt, law[LAW_DISTURBANCE_GAIN], work[DISTURBANCE],
                           work[LAST_ACC], work[LAST_V])
        rate = swing_rate(law[SPEED_RATE], swing)  # slower where the torque must swing
        vlo, vhi = arm_speed_bounds(dqd, work[ACC], work[DISTURBANCE], v, law[LAW_V_MAX:],
                                    rate, work[SCRATCH_A], work[SCRATCH_B])
        lo, hi = limit_by_velocity(lo, hi, vlo, vhi)
        evidence = limit_by_velocity(torque_lo, torque_hi, vlo, vhi)[0]
    rho = state[RHO_STATE]
    horizon = dt + swing  # braking starts in time for the torque to swing
    bound = lookahead_bound(sigma, sigma_dot, horizon, X, viable, rho)
    target = s_ddot + law[KV_SIGMA] * (s_dot - sigma_dot)
    if arrive:
        target = math.inf
    elif finite:
        target += law[KP_SIGMA] * (s - sigma)
    a, crossed, conflict = select_path_acceleration(target, lo, hi, bound)
    conflict = conflict and bound < evidence
    a, floored = forward_floor(a, sigma_dot, dt, hi)
    crossed = crossed or floored
    for i in range(q.shape[0]):
        u[i] += beta1[i] * a
    keep_command_rate(u, work)
    if limited:
        record_barrier(work, dqd, v, a)
    state[SIGMA_STATE] = sigma + dt * sigma_dot + 0.5 * dt * dt * a
    state[SIGMA_DOT_STATE] = sigma_dot + dt * a
    robustness_loop(state, law, crossed, conflict)
    report(s, s_dot, s_ddot, sigma, sigma_dot, a, lo, hi, rho, crossed, conflict, state, diag)
    return STEP_DONE


@njit(cache=True)
def robustness_loop(state: np.ndarray, law: np.ndarray, crossed: bool, conflict: bool
                    ) -> None:
    r"""The scale :math:`\rho` of the viable set after a step that crossed or conflicted, or not.

    A step at the limits shrinks it, :math:`\dot\rho = -k_\downarrow\rho`, unless a
    newly adopted set left the state outside (``G``: braking at the limits, :math:`\rho`
    as it was); a quiet step lets it recover towards 1, at :math:`k_\Uparrow` once a new
    model has been adopted and the quiet time exceeds :math:`T_q`, at :math:`k_\uparrow`
    otherwise (module docstring).
    """
    rho, dt = state[RHO_STATE], law[LAW_DT]
    if conflict and not crossed and state[GRACE_STATE] != 0.0:
        return  # a new set left the state outside: braking at the limits, ρ as it was
    if crossed or conflict:  # the limits were reached: shrink the set
        state[RHO_STATE] = rho - dt * law[K_DOWN] * rho
        state[QUIET_STATE] = 0.0
        state[EVIDENCE_STATE] = 0.0
        return
    quiet = state[QUIET_STATE] + dt
    state[QUIET_STATE] = quiet
    fast = state[EVIDENCE_STATE] != 0.0 and quiet >= law[QUIET_TIME]
    rate = law[K_RECOVER] if fast else law[K_UP]
    state[RHO_STATE] = rho + dt * rate * (1.0 - rho)
    state[GRACE_STATE] = 0.0


@njit(cache=True)
def report(s: float, s_dot: float, s_ddot: float, sigma: float, sigma_dot: float, a: float,
           lo: float, hi: float, rho: float, crossed: bool, conflict: bool,
           state: np.ndarray, diag: np.ndarray) -> None:
    r"""The step in the paper's coordinates, into ``state[:3]`` and ``diag``.

    :math:`c = \sigma/s`, :math:`\dot c = (\dot\sigma - c\dot s)/s`,
    :math:`\ddot c = (\ddot\sigma - \gamma)/s` with :math:`\gamma` of (14), (13), the
    bounds alike; :math:`r = \rho` (of the step, before the robustness loop's update).
    """
    c = sigma / s
    c_dot = (sigma_dot - c * s_dot) / s
    gamma = 2.0 * c_dot * s_dot + c * s_ddot  # (14)
    state[C], state[C_DOT], state[R] = c, c_dot, rho  # as reported at this step
    diag[SIGMA], diag[SIGMA_DOT], diag[DIAG_C], diag[DIAG_C_DOT] = sigma, sigma_dot, c, c_dot
    diag[C_DDOT], diag[C_DDOT_MIN], diag[C_DDOT_MAX] = (a - gamma) / s, (lo - gamma) / s, \
        (hi - gamma) / s
    diag[DIAG_R], diag[CROSSED] = rho, 1.0 if crossed else 0.0
    diag[CONFLICT] = 1.0 if conflict else 0.0
