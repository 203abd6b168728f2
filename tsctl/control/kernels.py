"""Compiled arithmetic of the control steps (numba), one call per step.

A control step calls Pinocchio twice, ``nonLinearEffects`` (:math:`\\hat C\\dot q +
\\hat g`) and ``crba`` (:math:`\\hat M`), and then one of the kernels below, which does
every remaining vector operation of the step in a single compiled call: the reference
velocity and acceleration, the computed-torque product :math:`\\hat M a + \\hat h`,
friction and :math:`K^{-1}`, and for time-scaling :math:`\\beta_1`, the bounds
(20)-(21), the law (24)-(25), the logic (26) and the state update (22)-(23). From
Python, each of these would be a numpy call costing more in dispatch than in
arithmetic on vectors of a few joints (``docs/performance.md``).

Array layouts (all float64, C-contiguous):

``model``
    ``(5, n)``, rows :data:`VISCOUS`, :data:`COULOMB_POSITIVE`,
    :data:`COULOMB_NEGATIVE`, :data:`INV_GAIN`, :data:`LIMIT`: :math:`\\hat F_v`,
    :math:`\\hat f_c^+`, :math:`\\hat f_c^-`, :math:`K^{-1}` and :math:`u^{max}` of the
    estimate (:attr:`tsctl.control.EstimatedModel.kernel_model`).
``rows``
    ``(2 + WORK_ROWS, n)``, the controller's rows (``_rows``): :data:`KP`, :data:`KV` (:math:`K_p,
    K_v` of (10), (16); ``gains`` below), then from :data:`WORK` on the ``work``
    rows. One array, since each array argument of a kernel call costs about 0.07 µs.
``state``
    ``[c, ċ, r]``, advanced in place by :func:`time_scaling_command`.
``scaling``
    ``[k_pc, k_vc, k_r, Δt, r*, limited, s_f, λ, β, v_1^max, ..., v_n^max]``, see
    :class:`tsctl.control.ScalingGains`; ``limited`` 1.0 when the joint speed limits
    :math:`v^{max}` [rad/s] that follow are enforced, 0.0 otherwise (then :math:`n`
    entries of ``inf``); :math:`s_f` the end of the path (``inf``: periodic); λ [1/s]
    the rate of the arm-speed barrier
    (:func:`~tsctl.control.scaling_bounds.arm_speed_bounds`) and β the gain of its
    disturbance estimate (:func:`~tsctl.control.scaling_bounds.update_disturbance`).
``path_kind``, ``path_data``
    The reference path as :mod:`tsctl.paths.kernels` describes it
    (:attr:`tsctl.paths.Path.kernel_kind`, :attr:`~tsctl.paths.Path.kernel_data`): the
    steps evaluate :math:`q_d, q_d', q_d''` themselves, into ``q_ref`` and the rows
    :data:`DQD`, :data:`DDQD` of ``work``. For a path of kind
    :data:`~tsctl.paths.kernels.PYTHON` the caller has written them there.
``work``
    ``(WORK_ROWS, n)`` scratch, rows :data:`ACC` (the acceleration :math:`a`),
    :data:`BETA1`, :data:`DQD`, :data:`DDQD`, :data:`COEF` (the arm-speed barrier's
    :math:`k`), :data:`SCRATCH_A`, :data:`SCRATCH_B`; then the barrier's state across
    steps: :data:`DISTURBANCE` (:math:`\\hat d`), :data:`LAST_ACC` (the last step's
    commanded :math:`\\ddot q`), :data:`LAST_V` (its :math:`\\dot q`; NaN: none yet).
``diag``
    The scalar row of :class:`tsctl.control.Diagnostics` (its ``values``), written in
    place: ``[σ, σ̇, c, ċ, c̈, c̈min, c̈max, r, crossed]``.

Each step first checks that the measurement is finite and returns :data:`BAD_MEASUREMENT`
(having changed nothing) if not, :data:`STEP_DONE` otherwise.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..paths.kernels import path_at
from .scaling_bounds import (
    arm_speed_bounds,
    forward_floor,
    limit_by_velocity,
    scaling_bounds,
    select_scaling_acceleration,
    update_disturbance,
    velocity_scaling_bounds,
)

VISCOUS, COULOMB_POSITIVE, COULOMB_NEGATIVE, INV_GAIN, LIMIT = range(5)
KP, KV, WORK = range(3)  # rows of ``rows``; the work rows start at WORK
C, C_DOT, R = range(3)
(KPC, KVC, KR, DT, HOMING_TARGET, VELOCITY_LIMITED, S_END, SPEED_RATE, DISTURBANCE_GAIN,
 V_MAX) = range(10)  # V_MAX: the first of n
ACC, BETA1, DQD, DDQD, COEF, SCRATCH_A, SCRATCH_B, DISTURBANCE, LAST_ACC, LAST_V = range(10)
WORK_ROWS = 10  # rows of ``work``
STEP_DONE, BAD_MEASUREMENT = range(2)
(SIGMA, SIGMA_DOT, DIAG_C, DIAG_C_DOT, C_DDOT, C_DDOT_MIN, C_DDOT_MAX, DIAG_R,
 CROSSED) = range(9)


@njit(cache=True)
def all_finite(q: np.ndarray, v: np.ndarray) -> bool:
    """Whether every entry of ``q`` and ``v`` is finite (compiled: no temporaries)."""
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            return False
    return True


@njit(cache=True)
def classical_command(q: np.ndarray, v: np.ndarray, path_kind: int, path_data: np.ndarray,
                      s: float, s_dot: float, s_ddot: float, nle: np.ndarray, M: np.ndarray,
                      model: np.ndarray, rows: np.ndarray, u: np.ndarray, q_ref: np.ndarray,
                      v_ref: np.ndarray, diag: np.ndarray) -> int:
    r"""One classical step (9)-(10): :func:`tracking_command` on :math:`q_d(s(t))`.

    ``s, s_dot, s_ddot``: the timing law at :math:`t`; writes ``u``, ``q_ref``,
    ``v_ref`` and :math:`\sigma = s, \dot\sigma = \dot s` to ``diag``.
    """
    if not all_finite(q, v):
        return BAD_MEASUREMENT
    gains, work = rows[:WORK], rows[WORK:]
    dqd, ddqd = work[DQD], work[DDQD]
    path_at(path_kind, path_data, s, q_ref, dqd, ddqd)
    tracking_command(q, v, q_ref, dqd, ddqd, s_dot, s_ddot, nle, M, gains, model, u, v_ref,
                     work[ACC])
    diag[SIGMA], diag[SIGMA_DOT] = s, s_dot
    return STEP_DONE


@njit(cache=True)
def tracking_command(q: np.ndarray, v: np.ndarray, qd: np.ndarray, dqd: np.ndarray,
                     ddqd: np.ndarray, sigma_dot: float, gamma: float, nle: np.ndarray,
                     M: np.ndarray, gains: np.ndarray, model: np.ndarray, u: np.ndarray,
                     v_ref: np.ndarray, a: np.ndarray) -> None:
    """Computed-torque command on :math:`q_d(\\sigma)`, written to ``u`` [command unit].

    .. math::

        u = K^{-1}\\left[\\hat M a + \\hat h + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right],
        \\qquad a = q_d'\\gamma + q_d''\\dot\\sigma^2 + K_v(q_d'\\dot\\sigma - \\dot q)
        + K_p(q_d - q)

    with :math:`\\hat h = \\hat C\\dot q + \\hat g` (``nle``) and :math:`\\hat M`
    (``M``) of the estimate at :math:`q`; ``v_ref`` receives :math:`q_d'\\dot\\sigma`
    and the scratch ``a`` the acceleration :math:`a`.
    With :math:`\\sigma = s, \\dot\\sigma = \\dot s, \\gamma = \\ddot s` this is the
    classical (9)-(10); with :math:`\\gamma` of (14) it is :math:`\\beta_2` of (19);
    with :math:`\\dot\\sigma = \\gamma = 0` the hold at the end of a finite path.
    :math:`\\hat M a + \\hat h` is RNEA(:math:`q, \\dot q, a`) by linearity of the
    dynamics in :math:`\\ddot q`; :math:`\\hat f_c(\\dot q) = \\hat f_c^+` for
    :math:`\\dot q \\ge 0`, :math:`-\\hat f_c^-` below (32)-(33), as
    :meth:`tsctl.Friction.torque`.
    """
    n = q.shape[0]
    sigma_dot2 = sigma_dot * sigma_dot
    for j in range(n):
        a[j] = (dqd[j] * gamma + ddqd[j] * sigma_dot2  # (13) without c̈ s
                + gains[KV, j] * (dqd[j] * sigma_dot - v[j])  # K_v ė  (16)
                + gains[KP, j] * (qd[j] - q[j]))  # K_p e  (16)
    for i in range(n):
        tau = nle[i]
        for j in range(n):
            tau += M[i, j] * a[j]
        vi = v[i]
        tau += model[VISCOUS, i] * vi  # (32)
        tau += model[COULOMB_POSITIVE, i] if vi >= 0.0 else -model[COULOMB_NEGATIVE, i]  # (33)
        u[i] = tau * model[INV_GAIN, i]  # command space (28)
    for j in range(n):  # last: v_ref may be the caller's array, even v itself
        v_ref[j] = dqd[j] * sigma_dot


@njit(cache=True)
def time_scaling_command(q: np.ndarray, v: np.ndarray, path_kind: int, path_data: np.ndarray,
                         s: float, s_dot: float, s_ddot: float, homing: bool, ceiling: bool,
                         nle: np.ndarray, M: np.ndarray, model: np.ndarray, rows: np.ndarray,
                         scaling: np.ndarray, state: np.ndarray, u: np.ndarray,
                         q_ref: np.ndarray, v_ref: np.ndarray, diag: np.ndarray) -> int:
    r"""One step of (11)-(26): ``u`` of (17), ``state`` advanced, ``diag`` written.

    The path is evaluated at :math:`\sigma = c s` (11); ``s, s_dot, s_ddot`` are the
    timing law at :math:`t`. ``homing``: a finite timing law has ended, :math:`r`
    relaxes to :math:`r^*` instead of following (25). ``ceiling``: a finite timing law is
    running, :math:`c \le 1`. See :class:`tsctl.control.TimeScalingController` for both.
    With ``scaling[VELOCITY_LIMITED]`` set, the bounds (20)-(21) are narrowed so that the
    next step's reference speeds stay within :math:`v^{max}` (``scaling[V_MAX:]``)
    [rad/s] (:func:`~tsctl.control.scaling_bounds.velocity_scaling_bounds`), and so that
    the arm's own speed, tracking error included, does
    (:func:`~tsctl.control.scaling_bounds.arm_speed_bounds`). Once
    :math:`\sigma \ge s_f` (``scaling[S_END]``) the step holds :math:`q_d(s_f)` at rest
    (:func:`hold_command`).
    """
    if not all_finite(q, v):
        return BAD_MEASUREMENT
    n = q.shape[0]
    gains, work = rows[:WORK], rows[WORK:]
    c, c_dot, r = state[C], state[C_DOT], state[R]
    sigma, s_end = c * s, scaling[S_END]  # (11)
    dqd, ddqd = work[DQD], work[DDQD]
    if sigma >= s_end:  # finite path done
        path_at(path_kind, path_data, s_end, q_ref, dqd, ddqd)
        state[C_DOT] = 0.0
        hold_command(q, v, s_end, c, r, nle, M, gains, model, u, q_ref, v_ref, diag, work)
        return STEP_DONE
    path_at(path_kind, path_data, sigma, q_ref, dqd, ddqd)
    kpc, kvc, kr, dt = scaling[KPC], scaling[KVC], scaling[KR], scaling[DT]
    sigma_dot = c_dot * s + c * s_dot  # below (11)
    gamma = 2.0 * c_dot * s_dot + c * s_ddot  # (14)
    tracking_command(q, v, q_ref, dqd, ddqd, sigma_dot, gamma, nle, M, gains, model, u, v_ref,
                     work[ACC])
    beta2 = u  # (19), in command space; u = beta1 c̈ + beta2 is completed below
    beta1 = work[BETA1]
    for i in range(n):
        m_dqd = 0.0
        for j in range(n):
            m_dqd += M[i, j] * dqd[j]
        beta1[i] = m_dqd * s * model[INV_GAIN, i]  # K⁻¹ M̂ q_d' s (18), (28)
    c_min, c_max = scaling_bounds(beta1, beta2, model[LIMIT])  # (20)-(21)
    if scaling[VELOCITY_LIMITED] != 0.0:  # |q_d' σ̇⁺| <= v_max at the next step
        v_max = scaling[V_MAX:]
        lo, hi = velocity_scaling_bounds(dqd, v_max, s, s_dot, s_ddot, c, c_dot, dt)
        c_min, c_max = limit_by_velocity(c_min, c_max, lo, hi)
        coef = work[COEF]
        for i in range(n):
            coef[i] = dqd[i] * s  # the arm's q̈ = a + q_d' s c̈ (+ d̂) under computed torque
        update_disturbance(v, dt, scaling[DISTURBANCE_GAIN], work[DISTURBANCE],
                           work[LAST_ACC], work[LAST_V])
        lo, hi = arm_speed_bounds(coef, work[ACC], work[DISTURBANCE], v, v_max,
                                  scaling[SPEED_RATE], work[SCRATCH_A], work[SCRATCH_B])
        c_min, c_max = limit_by_velocity(c_min, c_max, lo, hi)
    if homing:  # finite path, timing law ended: home r to r* > 1
        r_dot = kr * (scaling[HOMING_TARGET] - r)
        r_ddot = -kr * r_dot
    else:
        r_dot = -kr * (r - c)  # (25)
        r_ddot = -kr * (r_dot - c_dot)  # derivative of (25)
    v_law = r_ddot + kvc * (r_dot - c_dot) + kpc * (r - c)  # (24)
    c_ddot, crossed = select_scaling_acceleration(v_law, c_min, c_max)  # (26)
    if ceiling:  # finite task, timed: c <= 1
        top = kpc * (1.0 - c) - kvc * c_dot
        if c_ddot > top:
            c_ddot, crossed = top, crossed or top < c_min
    floor = forward_floor(s, s_dot, s_ddot, c, c_dot, dt)  # σ̇ >= 0 at the next step, last
    if c_ddot < floor:  # the reference stops rather than run backwards (and blow up)
        c_ddot, crossed = floor, crossed or floor > c_max
    for i in range(n):
        u[i] += beta1[i] * c_ddot  # (17)
    if scaling[VELOCITY_LIMITED] != 0.0:  # the barrier's record of this step
        for i in range(n):
            work[LAST_ACC, i] = work[ACC, i] + work[COEF, i] * c_ddot
            work[LAST_V, i] = v[i]
    state[C] = c + dt * c_dot + 0.5 * dt * dt * c_ddot  # (22), c̈ held over the period
    state[C_DOT] = c_dot + dt * c_ddot  # (23)
    state[R] = r + dt * r_dot  # (25)
    diag[SIGMA], diag[SIGMA_DOT], diag[DIAG_C], diag[DIAG_C_DOT] = sigma, sigma_dot, c, c_dot
    diag[C_DDOT], diag[C_DDOT_MIN], diag[C_DDOT_MAX] = c_ddot, c_min, c_max
    diag[DIAG_R], diag[CROSSED] = r, 1.0 if crossed else 0.0
    return STEP_DONE


@njit(cache=True)
def hold_command(q: np.ndarray, v: np.ndarray, s_end: float, c: float, r: float,
                 nle: np.ndarray, M: np.ndarray, gains: np.ndarray, model: np.ndarray,
                 u: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, diag: np.ndarray,
                 work: np.ndarray) -> None:
    r"""At the end :math:`s_f` of a finite path: computed torque on :math:`q_d(s_f)` at rest.

    ``q_ref`` and the rows :data:`DQD`, :data:`DDQD` of ``work`` hold the path at
    :math:`s_f`; :func:`tracking_command` with :math:`\dot\sigma = \gamma = 0`. The
    diagnostics: :math:`\sigma = s_f`, :math:`c, r` as given, :math:`\dot\sigma =
    \dot c = \ddot c = 0`, unbounded, not crossed.
    """
    tracking_command(q, v, q_ref, work[DQD], work[DDQD], 0.0, 0.0, nle, M, gains, model, u,
                     v_ref, work[ACC])
    diag[SIGMA], diag[SIGMA_DOT], diag[DIAG_C], diag[DIAG_C_DOT] = s_end, 0.0, c, 0.0
    diag[C_DDOT], diag[C_DDOT_MIN], diag[C_DDOT_MAX] = 0.0, -math.inf, math.inf
    diag[DIAG_R], diag[CROSSED] = r, 0.0
