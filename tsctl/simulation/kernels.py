"""Compiled arithmetic of the plant step (numba).

A plant step is one Pinocchio call, ``aba``, between two compiled calls:
:func:`actuate` (saturation, :math:`K`, viscous and Coulomb friction) before it and
:func:`advance` (semi-implicit Euler and the divergence screen) after it. When a joint
with Coulomb friction reaches or leaves rest during the step, :func:`advance` says so
and the step is finished by :func:`implicit_advance`, on :math:`W = hM^{-1}` from
Pinocchio's ``computeMinverse`` (Moreau-Jean, :mod:`tsctl.simulation.friction_solver`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .friction_solver import coulomb_forces

STEP_OK = 0  # the state at the end of the substep is finite and below the bound
STEP_BAD = 1  # not finite, or a speed above the bound: the caller raises with details
STEP_REST = 2  # a Coulomb joint reaches or leaves rest: finish with implicit_advance

# Rows of the plant's array, one (8, n) array (each array argument of a kernel costs about
# 0.07 µs of dispatch, so constants and work rows travel as one): the constants u_max, K,
# F_v, f_c+, f_c-, the |q̇| bound, then the step's work rows τ = K sat(u) and the net torque.
LIMIT, GAIN, VISCOUS, F_POS, F_NEG, BOUND, TAU, TAU_NET = range(8)
PLANT_ROWS = 8


@njit(cache=True)
def coulomb_term(v: float, f_pos: float, f_neg: float) -> float:
    """Coulomb term (33) :math:`f_c(\\dot q_i)` [N·m], with :math:`f_c(0) = f_c^+`."""
    return f_pos if v >= 0.0 else -f_neg


@njit(cache=True)
def saturate(x: float, limit: float) -> float:
    """Saturation (34) of one command: ``x`` clipped to ``[-limit, limit]``; NaN stays NaN."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


@njit(cache=True)
def has_coulomb(plant: np.ndarray) -> bool:
    """Whether any joint of the constants ``plant`` has Coulomb friction."""
    for i in range(plant.shape[1]):
        if plant[F_POS, i] > 0.0 or plant[F_NEG, i] > 0.0:
            return True
    return False


@njit(cache=True)
def actuate(u: np.ndarray, v: np.ndarray, plant: np.ndarray, u_applied: np.ndarray) -> None:
    """Saturation (34), command gain (27) and friction (1), in one pass.

    :math:`\\mathrm{sat}(u)`, :math:`\\tau = K\\,\\mathrm{sat}(u)` and
    :math:`\\tau - F_v\\dot q - f_c(\\dot q)` (the Coulomb term only on a plant with
    Coulomb friction), written to ``u_applied``, ``plant[TAU]`` and ``plant[TAU_NET]``.
    ``plant`` holds the constants by rows :data:`LIMIT` ... :data:`BOUND`. A NaN
    command stays NaN, so that the divergence screen sees it.
    """
    coulomb = has_coulomb(plant)
    tau, tau_net = plant[TAU], plant[TAU_NET]
    limit, gain, viscous = plant[LIMIT], plant[GAIN], plant[VISCOUS]
    for i in range(u.shape[0]):
        x = saturate(u[i], limit[i])
        u_applied[i] = x
        tau[i] = gain[i] * x
        tau_net[i] = tau[i] - viscous[i] * v[i]
        if coulomb:
            tau_net[i] = tau_net[i] - coulomb_term(v[i], plant[F_POS, i], plant[F_NEG, i])


@njit(cache=True)
def advance(q: np.ndarray, v: np.ndarray, dv: np.ndarray, h: float, plant: np.ndarray,
            q_next: np.ndarray, v_next: np.ndarray) -> int:
    """Semi-implicit Euler: :math:`\\dot q^+ = \\dot q + h\\ddot q`, :math:`q^+ = q + h\\dot q^+`.

    Writes ``q_next``, ``v_next`` and ``plant[TAU_NET]`` :math:`= \\tau - F_v\\dot q^+ -
    f_c(\\dot q^+)` for the next substep; returns :data:`STEP_OK` or :data:`STEP_BAD`.
    On a plant with Coulomb friction, if a joint's velocity does not keep its sign over
    the step the explicit Coulomb term is wrong: only ``v_next`` (the trial velocity) is
    written and the result is :data:`STEP_REST`.
    """
    n = q.shape[0]
    for i in range(n):
        v_next[i] = v[i] + h * dv[i]
    coulomb = has_coulomb(plant)
    if coulomb:
        finite = True
        for i in range(n):
            finite = finite and abs(v_next[i]) < np.inf
        if finite:
            for i in range(n):
                if not v_next[i] * v[i] > 0.0:
                    return STEP_REST
    return _finish(q, v_next, h, plant, coulomb, q_next)


@njit(cache=True)
def implicit_advance(W: np.ndarray, q: np.ndarray, v: np.ndarray, h: float,
                     plant: np.ndarray, f_warm: np.ndarray, q_next: np.ndarray,
                     v_next: np.ndarray) -> int:
    """Finish a substep with Coulomb friction implicit in :math:`\\dot q^+` (Moreau-Jean).

    On entry ``v_next`` holds the trial velocity :math:`v^{try}` of the explicit
    Coulomb term :math:`f_c(\\dot q)`; with :math:`v^{free} = v^{try} + W f_c(\\dot q)`,
    :func:`~tsctl.simulation.friction_solver.coulomb_forces` gives :math:`\\dot q^+`,
    warm-started from ``f_warm`` (overwritten with the new forces). Then as
    :func:`advance`.
    """
    n = q.shape[0]
    f_pos, f_neg = plant[F_POS].copy(), plant[F_NEG].copy()
    f_c = np.empty(n)
    for i in range(n):
        f_c[i] = coulomb_term(v[i], f_pos[i], f_neg[i])  # (33) at the start-of-step velocity
    v_free = v_next + np.dot(W, f_c)
    f, v_plus = coulomb_forces(W, v_free, -f_neg, f_pos, f_warm, True)
    f_warm[:] = f
    v_next[:] = v_plus
    return _finish(q, v_next, h, plant, True, q_next)


@njit(cache=True)
def _finish(q: np.ndarray, v_next: np.ndarray, h: float, plant: np.ndarray, coulomb: bool,
            q_next: np.ndarray) -> int:
    """:math:`q^+ = q + h\\dot q^+`, the next substep's net torque, the divergence screen."""
    state = STEP_OK
    tau, tau_net = plant[TAU], plant[TAU_NET]
    for i in range(q.shape[0]):
        vi = v_next[i]
        qi = q[i] + h * vi
        q_next[i] = qi
        tau_net[i] = tau[i] - plant[VISCOUS, i] * vi
        if coulomb:
            tau_net[i] = tau_net[i] - coulomb_term(vi, plant[F_POS, i], plant[F_NEG, i])
        if not (abs(vi) <= plant[BOUND, i] and abs(qi) < np.inf):  # False for NaN too
            state = STEP_BAD
    return state


@njit(cache=True)
def below(v: np.ndarray, bound: float) -> bool:
    """Whether every :math:`|v_i|` is below ``bound`` (False if one is NaN)."""
    for i in range(v.shape[0]):
        if not abs(v[i]) < bound:
            return False
    return True
