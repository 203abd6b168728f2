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
    ``(5 + n, n)``, rows :data:`VISCOUS`, :data:`COULOMB_POSITIVE`,
    :data:`COULOMB_NEGATIVE`, :data:`INV_GAIN`, :data:`LIMIT`: :math:`\\hat F_v`,
    :math:`\\hat f_c^+`, :math:`\\hat f_c^-`, :math:`K^{-1}` and :math:`u^{max}` of the
    estimate (:attr:`tsctl.control.EstimatedModel.kernel_model`); then from
    :data:`FEEDBACK_INERTIA` on the inertia the feedback law factors, where it is not
    :math:`\\hat M` (NaN: it is): the identified model's, symmetric, while ``M`` keeps
    some joints' rows of the estimate.
``rows``
    ``(2 + WORK_ROWS + n, n)``, the controller's rows (``_rows``): :data:`KP`,
    :data:`KV` (:math:`K_p, K_v` of (10), (16); ``gains`` below), then from
    :data:`WORK` on the ``work`` rows. One array, since each array argument of a kernel
    call costs about 0.07 µs.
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
    ``(WORK_ROWS + n, n)`` scratch, rows :data:`ACC` (the acceleration :math:`a`),
    :data:`BETA1`, :data:`DQD`, :data:`DDQD`, :data:`COEF` (the arm-speed barrier's
    :math:`k`), :data:`SCRATCH_A`, :data:`SCRATCH_B`; then the barrier's state across
    steps: :data:`DISTURBANCE` (:math:`\\hat d`), :data:`LAST_ACC` (the last step's
    commanded :math:`\\ddot q`), :data:`LAST_V` (its :math:`\\dot q`; NaN: none yet);
    then the torque-rate limit's: :data:`LAST_U` (the last command :math:`u^-`; NaN: none
    yet, or set by the loop that sends it, :meth:`tsctl.control.Controller.set_last_command`),
    :data:`STEP_MAX` (:math:`\\Delta u^{max}`, the robot's
    :attr:`~tsctl.Robot.command_rate_limit` times :math:`\\Delta t`; ``inf``: none) and
    :data:`RATE_CLIPPED` (1.0 where the step's command was clipped to its rate band,
    :func:`keep_command_rate`); :data:`SPEED_LIMIT` (the joint speed limits the
    feedback's closing speed respects, ``inf``: none, as for the classical controller)
    and :data:`ERROR` (the position error the feedback acts on,
    :func:`~tsctl.control.feedback_kernels.add_feedback`);
    then from :data:`FACTOR` on, n rows for the factor
    :math:`L` of :math:`\\hat M` (:func:`~tsctl.control.feedback_kernels.inertia_feedback`).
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
from .feedback_kernels import add_feedback
from .scaling_bounds import (
    arm_speed_bounds,
    forward_floor,
    limit_by_velocity,
    rate_scaling_bounds,
    scaling_bounds,
    select_scaling_acceleration,
    update_disturbance,
    velocity_scaling_bounds,
)

VISCOUS, COULOMB_POSITIVE, COULOMB_NEGATIVE, INV_GAIN, LIMIT, FEEDBACK_INERTIA = range(6)
KP, KV, WORK = range(3)  # rows of ``rows``; the work rows start at WORK
C, C_DOT, R = range(3)
(KPC, KVC, KR, DT, HOMING_TARGET, VELOCITY_LIMITED, S_END, SPEED_RATE, DISTURBANCE_GAIN,
 V_MAX) = range(10)  # V_MAX: the first of n
(ACC, BETA1, DQD, DDQD, COEF, SCRATCH_A, SCRATCH_B, DISTURBANCE, LAST_ACC, LAST_V, LAST_U,
 STEP_MAX, RATE_CLIPPED, SPEED_LIMIT, ERROR) = range(15)
WORK_ROWS = 15  # rows of ``work`` before the factor
FACTOR = WORK_ROWS  # first of the n rows of ``work`` that hold the inertia's factor L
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
    ``v_ref`` and :math:`\sigma = s, \dot\sigma = \dot s` to ``diag``. A torque-rate
    limit clips the command (:func:`keep_command_rate`).
    """
    if not all_finite(q, v):
        return BAD_MEASUREMENT
    gains, work = rows[:WORK], rows[WORK:]
    dqd, ddqd = work[DQD], work[DDQD]
    path_at(path_kind, path_data, s, q_ref, dqd, ddqd)
    tracking_command(q, v, q_ref, dqd, ddqd, s_dot, s_ddot, nle, M, gains, model, u, v_ref,
                     work)
    keep_command_rate(u, work)  # no time scaling to slow down with: the clip alone
    diag[SIGMA], diag[SIGMA_DOT] = s, s_dot
    return STEP_DONE


@njit(cache=True)
def tracking_command(q: np.ndarray, v: np.ndarray, qd: np.ndarray, dqd: np.ndarray,
                     ddqd: np.ndarray, sigma_dot: float, gamma: float, nle: np.ndarray,
                     M: np.ndarray, gains: np.ndarray, model: np.ndarray, u: np.ndarray,
                     v_ref: np.ndarray, work: np.ndarray) -> None:
    """Computed-torque command on :math:`q_d(\\sigma)`, written to ``u`` [command unit].

    .. math::

        u = K^{-1}\\left[\\hat M a + \\hat h + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right],
        \\qquad a = q_d'\\gamma + q_d''\\dot\\sigma^2 + K_v(q_d'\\dot\\sigma - \\dot q)
        + K_p(q_d - q)

    with :math:`\\hat h = \\hat C\\dot q + \\hat g` (``nle``) and :math:`\\hat M`
    (``M``) of the estimate at :math:`q`; ``v_ref`` receives :math:`q_d'\\dot\\sigma`
    and the row :data:`ACC` of ``work`` the acceleration :math:`a`. With gains that
    differ between joints, the feedback part of :math:`a` goes through the factor of
    :math:`\\hat M` instead
    (:func:`~tsctl.control.feedback_kernels.inertia_feedback`); with one :math:`K_p`
    and one :math:`K_v` for all joints, as the paper's, the two are the same and
    :math:`a` is exactly the line above. Where the row :data:`SPEED_LIMIT` of ``work``
    holds joint speed limits, the position error is scaled so that the feedback closes
    it no faster than they allow; with ``inf`` (the classical controller) it is
    :math:`q_d - q` (:func:`~tsctl.control.feedback_kernels.add_feedback`).
    With :math:`\\sigma = s, \\dot\\sigma = \\dot s, \\gamma = \\ddot s` this is the
    classical (9)-(10); with :math:`\\gamma` of (14) it is :math:`\\beta_2` of (19);
    with :math:`\\dot\\sigma = \\gamma = 0` the hold at the end of a finite path.
    :math:`\\hat M a + \\hat h` is RNEA(:math:`q, \\dot q, a`) by linearity of the
    dynamics in :math:`\\ddot q`; :math:`\\hat f_c(\\dot q) = \\hat f_c^+` for
    :math:`\\dot q \\ge 0`, :math:`-\\hat f_c^-` below (32)-(33), as
    :meth:`tsctl.Friction.torque`.
    """
    n = q.shape[0]
    a = work[ACC]
    sigma_dot2 = sigma_dot * sigma_dot
    for j in range(n):
        a[j] = dqd[j] * gamma + ddqd[j] * sigma_dot2  # (13) without c̈ s
    metric = M if math.isnan(model[FEEDBACK_INERTIA, 0]) else \
        model[FEEDBACK_INERTIA:FEEDBACK_INERTIA + n]
    add_feedback(q, v, qd, dqd, sigma_dot, metric, gains, work[SPEED_LIMIT], work[ERROR],
                 work[FACTOR:FACTOR + n], work[SCRATCH_A], a)  # K_v ė + K_p e  (16)
    for i in range(n):
        tau = nle[i]
        for j in range(n):
            tau += M[i, j] * a[j]
        vi = v[i]
        tau += model[VISCOUS, i] * vi  # (32)
        if dqd[i] * sigma_dot == 0.0:  # the reference holds this joint: friction to break away
            tau += hold_friction(qd[i] - q[i], model[COULOMB_POSITIVE, i],
                                 model[COULOMB_NEGATIVE, i])
        else:
            tau += model[COULOMB_POSITIVE, i] if vi >= 0.0 else -model[COULOMB_NEGATIVE, i]  # (33)
        u[i] = tau * model[INV_GAIN, i]  # command space (28)
    for j in range(n):  # last: v_ref may be the caller's array, even v itself
        v_ref[j] = dqd[j] * sigma_dot


HOLD_BAND = 1e-4  # [rad] error below which the hold's friction compensation fades out


@njit(cache=True)
def hold_friction(e: float, f_pos: float, f_neg: float) -> float:
    r"""Coulomb compensation of a joint the reference holds at rest, by its error ``e``.

    :math:`\hat f_c^+` for :math:`e \ge` :data:`HOLD_BAND`, :math:`-\hat f_c^-` for
    :math:`e \le -` :data:`HOLD_BAND`, linear between: the torque static friction takes
    from the feedback, given back in the direction the joint must go, so that a joint
    stopped off its goal breaks away (the sign of q̇ of (33) says nothing at rest: it
    pushes the way the joint last crept).
    """
    if e >= HOLD_BAND:
        return f_pos
    if e <= -HOLD_BAND:
        return -f_neg
    return e / HOLD_BAND * (f_pos if e >= 0.0 else f_neg)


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
    The bounds (20)-(21) are narrowed by the torque-rate limit (:func:`command_bounds`)
    and, with ``scaling[VELOCITY_LIMITED]`` set, by the joint speed limits
    :math:`v^{max}` (``scaling[V_MAX:]``) [rad/s] (:func:`speed_bounds`). Once
    :math:`\sigma \ge s_f` (``scaling[S_END]``) the step holds :math:`q_d(s_f)` at rest
    (:func:`hold_command`).
    """
    if not all_finite(q, v):
        return BAD_MEASUREMENT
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
    dt = scaling[DT]
    sigma_dot = c_dot * s + c * s_dot  # below (11)
    gamma = 2.0 * c_dot * s_dot + c * s_ddot  # (14)
    tracking_command(q, v, q_ref, dqd, ddqd, sigma_dot, gamma, nle, M, gains, model, u, v_ref,
                     work)
    beta2, beta1 = u, work[BETA1]  # (19) in command space; u = beta1 c̈ + beta2 below
    path_gain(M, dqd, s, model, beta1)  # (18)
    torque_lo, torque_hi = scaling_bounds(beta1, beta2, model[LIMIT])  # (20)-(21)
    c_min, c_max = command_bounds(torque_lo, torque_hi, beta1, beta2, work)  # and the rate's
    limited = scaling[VELOCITY_LIMITED] != 0.0
    if limited:  # |q_d' σ̇⁺| and the arm's |q̇| within v_max at the next step
        rate = swing_rate(scaling[SPEED_RATE], swing_time(beta1, beta2, torque_lo, work, dt))
        c_min, c_max = speed_bounds(c_min, c_max, v, s, s_dot, s_ddot, c, c_dot, rate,
                                    scaling, work)
    v_law, r_dot = scaling_law(c, c_dot, r, homing, scaling)  # (24)-(25)
    c_ddot, crossed = select_scaling_acceleration(v_law, c_min, c_max)  # (26)
    if ceiling:  # finite task, timed: c <= 1
        top = scaling[KPC] * (1.0 - c) - scaling[KVC] * c_dot
        if c_ddot > top:
            c_ddot, crossed = top, crossed or top < c_min
    floor = forward_floor(s, s_dot, s_ddot, c, c_dot, dt)  # σ̇ >= 0 at the next step, last
    if c_ddot < floor:  # the reference stops rather than run backwards (and blow up)
        c_ddot, crossed = floor, crossed or floor > c_max
    for i in range(q.shape[0]):
        u[i] += beta1[i] * c_ddot  # (17)
    keep_command_rate(u, work)
    if limited:
        record_barrier(work, work[COEF], v, c_ddot)
    state[C] = c + dt * c_dot + 0.5 * dt * dt * c_ddot  # (22), c̈ held over the period
    state[C_DOT] = c_dot + dt * c_ddot  # (23)
    state[R] = r + dt * r_dot  # (25)
    diag[SIGMA], diag[SIGMA_DOT], diag[DIAG_C], diag[DIAG_C_DOT] = sigma, sigma_dot, c, c_dot
    diag[C_DDOT], diag[C_DDOT_MIN], diag[C_DDOT_MAX] = c_ddot, c_min, c_max
    diag[DIAG_R], diag[CROSSED] = r, 1.0 if crossed else 0.0
    return STEP_DONE


@njit(cache=True)
def path_gain(M: np.ndarray, dqd: np.ndarray, scale: float, model: np.ndarray,
              beta1: np.ndarray) -> None:
    r"""``beta1`` :math:`= K^{-1}\hat M q_d'` times ``scale``: the command per unit scaling.

    With ``scale`` :math:`= s` it is :math:`\beta_1` of (18), the gain of :math:`\ddot c`
    in (17) (28); with 1 the gain of :math:`\ddot\sigma` of the look-ahead step.
    """
    n = dqd.shape[0]
    for i in range(n):
        m_dqd = 0.0
        for j in range(n):
            m_dqd += M[i, j] * dqd[j]
        beta1[i] = m_dqd * scale * model[INV_GAIN, i]


@njit(cache=True)
def command_bounds(lo: float, hi: float, beta1: np.ndarray, beta2: np.ndarray,
                   work: np.ndarray) -> tuple[float, float]:
    r"""The torque bounds ``[lo, hi]`` (20)-(21) narrowed by every joint's torque-rate band.

    :func:`~tsctl.control.scaling_bounds.rate_scaling_bounds` on the band around the last
    command (rows :data:`LAST_U`, :data:`STEP_MAX`), for :math:`u = \beta_1 x + \beta_2`;
    where the two do not meet, the torque limits win
    (:func:`~tsctl.control.scaling_bounds.limit_by_velocity`), and the command is clipped
    to its band (:func:`keep_command_rate`). Without a rate limit, ``[lo, hi]`` exactly.
    """
    rate_lo, rate_hi = rate_scaling_bounds(beta1, beta2, work[LAST_U], work[STEP_MAX])
    return limit_by_velocity(lo, hi, rate_lo, rate_hi)


@njit(cache=True)
def swing_time(beta1: np.ndarray, beta2: np.ndarray, x: float, work: np.ndarray,
               dt: float) -> float:
    r"""Time [s] the torque-rate limit needs to bring the command from the last one to u(x).

    :math:`\Delta t\max_i |\beta_{2i} + \beta_{1i}x - u_i^-| / \Delta u_i^{max}` over the
    joints with a limit and a last command (rows :data:`LAST_U`, :data:`STEP_MAX`), 0
    without. With ``x`` the hardest braking the torque allows, it is how much earlier
    than at full torque a step must start braking: the look-ahead bound holds
    :math:`\ddot\sigma` over it more
    (:func:`tsctl.control.lookahead_kernels.lookahead_bound`), and the arm-speed barrier
    closes on the limits more slowly (:func:`swing_rate`).
    """
    swing = 0.0
    if not math.isfinite(x):
        return swing
    for i in range(beta1.shape[0]):
        step, last = work[STEP_MAX, i], work[LAST_U, i]
        if step < math.inf and last == last:
            swing = max(swing, abs(beta2[i] + beta1[i] * x - last) / step)
    return swing * dt


@njit(cache=True)
def swing_rate(rate: float, swing: float) -> float:
    r"""The arm-speed barrier's rate λ slowed by a torque swing: :math:`\lambda/(1 + \lambda T)`.

    A barrier closing :math:`\lambda\Delta t` of its distance to the speed limit per step
    needs about :math:`1/\lambda` to stop the approach at full torque; a rate-limited
    torque first swings for ``swing`` :math:`= T` (:func:`swing_time`), so the approach
    is slowed to take both. :math:`T = 0`: λ exactly. Both steps slow their barrier so:
    without it, under a Panda's 1000 N·m/s limit, the time-scaling step overshot the
    Panda's speed limits by 2.8 %, the look-ahead step by up to 5 % over random payloads
    (Table 7; its reference's margin μ v^max does not absorb the swing of a heavy arm).
    """
    return rate / (1.0 + rate * swing)


RATE_TOL = 1e-9
"""Relative excess over the rate limit's step that counts as a clip, as the saturation's
``limit * (1 + 1e-9)``: a scaling acceleration chosen on a rate bound puts the command
on the limit up to rounding."""


@njit(cache=True)
def keep_command_rate(u: np.ndarray, work: np.ndarray) -> None:
    r"""Clip ``u`` to :math:`[u^- - \Delta u^{max}, u^- + \Delta u^{max}]`; remember it.

    The last command :math:`u^-` and :math:`\Delta u^{max}` are the rows :data:`LAST_U`
    and :data:`STEP_MAX` of ``work``; :data:`RATE_CLIPPED` records 1.0 for a joint
    clipped by more than :data:`RATE_TOL` of the step, 0.0 otherwise, and :data:`LAST_U`
    becomes ``u``. No last command (NaN) or no
    limit (``inf``): nothing is clipped; a NaN command stays NaN.
    """
    for i in range(u.shape[0]):
        last, step, clipped = work[LAST_U, i], work[STEP_MAX, i], 0.0
        excess = max(u[i] - (last + step), (last - step) - u[i])
        if u[i] > last + step:
            u[i] = last + step
        elif u[i] < last - step:
            u[i] = last - step
        if excess > RATE_TOL * step:  # a command on the bound is no clip (rounding)
            clipped = 1.0
        work[RATE_CLIPPED, i] = clipped
        work[LAST_U, i] = u[i]


@njit(cache=True)
def speed_bounds(c_min: float, c_max: float, v: np.ndarray, s: float, s_dot: float,
                 s_ddot: float, c: float, c_dot: float, rate: float, scaling: np.ndarray,
                 work: np.ndarray) -> tuple[float, float]:
    r"""The bounds on :math:`\ddot c` narrowed by the joint speed limits (torque first).

    The reference's next speeds
    (:func:`~tsctl.control.scaling_bounds.velocity_scaling_bounds`), then the arm's own,
    tracking error and the disturbance estimate included
    (:func:`~tsctl.control.scaling_bounds.update_disturbance`,
    :func:`~tsctl.control.scaling_bounds.arm_speed_bounds`, with :math:`k = q_d's` in
    the row :data:`COEF`, the barrier's rate ``rate`` λ), each by
    :func:`~tsctl.control.scaling_bounds.limit_by_velocity`.
    """
    v_max, dt, dqd = scaling[V_MAX:], scaling[DT], work[DQD]
    lo, hi = velocity_scaling_bounds(dqd, v_max, s, s_dot, s_ddot, c, c_dot, dt)
    c_min, c_max = limit_by_velocity(c_min, c_max, lo, hi)
    coef = work[COEF]
    for i in range(v.shape[0]):
        coef[i] = dqd[i] * s  # the arm's q̈ = a + q_d' s c̈ (+ d̂) under computed torque
    update_disturbance(v, dt, scaling[DISTURBANCE_GAIN], work[DISTURBANCE], work[LAST_ACC],
                       work[LAST_V])
    lo, hi = arm_speed_bounds(coef, work[ACC], work[DISTURBANCE], v, v_max, rate,
                              work[SCRATCH_A], work[SCRATCH_B])
    return limit_by_velocity(c_min, c_max, lo, hi)


@njit(cache=True)
def record_barrier(work: np.ndarray, coefficient: np.ndarray, v: np.ndarray,
                   x: float) -> None:
    r"""The arm-speed barrier's record of the step: commanded :math:`\ddot q = a + k x`, q̇."""
    for i in range(v.shape[0]):
        work[LAST_ACC, i] = work[ACC, i] + coefficient[i] * x
        work[LAST_V, i] = v[i]


@njit(cache=True)
def scaling_law(c: float, c_dot: float, r: float, homing: bool, scaling: np.ndarray
                ) -> tuple[float, float]:
    r"""The law's :math:`v` (24) and :math:`\dot r` of the estimator (25).

    :math:`\dot r = -k_r(r - c)` (25), :math:`\ddot r` its derivative; ``homing`` (a
    finite timing law has ended): :math:`\dot r = k_r(r^* - r)` instead, :math:`r`
    homes to :math:`r^* > 1`.
    """
    kpc, kvc, kr = scaling[KPC], scaling[KVC], scaling[KR]
    if homing:
        r_dot = kr * (scaling[HOMING_TARGET] - r)
        r_ddot = -kr * r_dot
    else:
        r_dot = -kr * (r - c)  # (25)
        r_ddot = -kr * (r_dot - c_dot)  # derivative of (25)
    return r_ddot + kvc * (r_dot - c_dot) + kpc * (r - c), r_dot  # (24)


@njit(cache=True)
def hold_command(q: np.ndarray, v: np.ndarray, s_end: float, c: float, r: float,
                 nle: np.ndarray, M: np.ndarray, gains: np.ndarray, model: np.ndarray,
                 u: np.ndarray, q_ref: np.ndarray, v_ref: np.ndarray, diag: np.ndarray,
                 work: np.ndarray) -> None:
    r"""At the end :math:`s_f` of a finite path: computed torque on :math:`q_d(s_f)` at rest.

    ``q_ref`` and the rows :data:`DQD`, :data:`DDQD` of ``work`` hold the path at
    :math:`s_f`; :func:`tracking_command` with :math:`\dot\sigma = \gamma = 0` (within
    the torque-rate limit, :func:`keep_command_rate`). The
    diagnostics: :math:`\sigma = s_f`, :math:`c, r` as given, :math:`\dot\sigma =
    \dot c = \ddot c = 0`, unbounded, not crossed.
    """
    tracking_command(q, v, q_ref, work[DQD], work[DDQD], 0.0, 0.0, nle, M, gains, model, u,
                     v_ref, work)
    keep_command_rate(u, work)
    diag[SIGMA], diag[SIGMA_DOT], diag[DIAG_C], diag[DIAG_C_DOT] = s_end, 0.0, c, 0.0
    diag[C_DDOT], diag[C_DDOT_MIN], diag[C_DDOT_MAX] = 0.0, -math.inf, math.inf
    diag[DIAG_R], diag[CROSSED] = r, 0.0
