"""Coulomb friction as a set-valued force at rest, solved per time step (compiled).

The plant's Coulomb term is implicit in the velocity at the end of the step
(Moreau-Jean time stepping): with :math:`W = h M^{-1}(q)` and the velocity
:math:`v^{free}` the step would reach without Coulomb friction, find :math:`f` with

.. math::

    v^+ = v^{free} - W f, \\qquad
    f_i \\in [-f^-_{c,i}, f^+_{c,i}], \\qquad
    f_i = f^+_{c,i} \\text{ if } v^+_i > 0,\\;
    f_i = -f^-_{c,i} \\text{ if } v^+_i < 0.

A joint whose net torque stays below static friction gets :math:`v^+_i = 0` exactly: it
neither creeps nor chatters. These are the optimality conditions of the box-constrained
QP :math:`\\min_f \\tfrac12 f^T W f - f^T v^{free}`, :math:`-f^- \\le f \\le f^+`, whose
Hessian :math:`W` is symmetric positive definite: the solution is unique.

:func:`solve_coulomb` finds it by block principal pivoting (Júdice and Pires, 1994):
guess which joints stick and which slide, solve the sticking joints' forces exactly,
move the joints whose force or velocity contradicts the guess, repeat. Warm-started from
the previous step's forces the guess is usually right at once, so a step costs one small
linear solve. Murty's single-pivot rule after repeated failures guarantees termination;
projected Gauss-Seidel remains as a last resort.

The solver is compiled with numba (:func:`coulomb_forces`, called by the plant's
kernel). Its products and its linear solve are numpy's ``np.dot`` and
``np.linalg.solve``, which numba maps to the same BLAS ``gemv``/``ddot`` and LAPACK
``gesv`` routines numpy calls, so that it repeats the earlier numpy solver's arithmetic:
bit for bit on one or two joints, to rounding on more, where numpy's and scipy's OpenBLAS
builds may differ in the last bits (``tests/test_friction_solver.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_PIVOTS = 60  # block-pivoting iterations before the Gauss-Seidel fallback
_SWEEPS = 500  # Gauss-Seidel sweeps of the fallback
_RTOL = 1e-12


def solve_coulomb(W: np.ndarray, v_free: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray,
                  f_guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Coulomb forces ``f`` [N·m] and end-of-step velocity ``v_plus``.

    Parameters
    ----------
    W:
        Delassus matrix :math:`h M^{-1}`, symmetric positive definite.
    v_free:
        End-of-step velocity without Coulomb friction.
    f_pos, f_neg:
        Coulomb magnitudes :math:`f^+_c`, :math:`f^-_c` (both >= 0).
    f_guess:
        Warm start: forces of the previous step.
    """
    W = np.ascontiguousarray(W, dtype=float)
    v_free = np.ascontiguousarray(v_free, dtype=float)
    lo = np.ascontiguousarray(-np.asarray(f_neg, dtype=float))
    hi = np.ascontiguousarray(f_pos, dtype=float)
    warm = f_guess is not None
    guess = np.ascontiguousarray(f_guess if warm else v_free, dtype=float)
    return coulomb_forces(W, v_free, lo, hi, guess, warm)  # type: ignore[no-any-return]


@njit(cache=True)
def coulomb_forces(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   guess: np.ndarray, warm: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(f, v_plus)`` for the bounds ``lo`` :math:`= -f^-_c`, ``hi`` :math:`= f^+_c`.

    With ``warm`` the first guess is the stick/slide pattern of the forces ``guess``,
    otherwise the sign of ``v_free`` (``guess`` is then not read).
    """
    n = v_free.size
    tol_f = _RTOL * (1.0 + np.max(hi - lo))
    status = np.empty(n, np.int64)  # +1 sliding forward (f = f+), -1 backward, 0 sticking
    for i in range(n):
        if warm:
            status[i] = 1 if guess[i] >= hi[i] - tol_f else (-1 if guess[i] <= lo[i] + tol_f
                                                             else 0)
        else:
            status[i] = 1 if v_free[i] > 0.0 else (-1 if v_free[i] < 0.0 else 0)
    settled, f, v_plus = _pivot(W, v_free, lo, hi, status)
    if settled:
        return f, v_plus
    return _gauss_seidel(W, v_free, lo, hi)


@njit(cache=True)
def _pivot(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           status: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray]:
    """Block principal pivoting from the guess ``status``; False if it does not settle."""
    n = v_free.size
    fixed = hi - lo <= 0.0  # frictionless joints: f = 0 whatever they do
    tol_f = _RTOL * (1.0 + np.max(hi - lo))
    tol_v = _RTOL * (1.0 + np.max(np.abs(v_free)))
    status = status.copy()
    status[fixed] = 1  # with hi = 0 this pins f = 0
    best, backups = n + 1, 3
    bad = np.zeros(n, np.int64)  # 1 force above hi, -1 below lo, 2 velocity against slide
    f, v_plus = np.zeros(n), v_free.copy()
    for _ in range(_PIVOTS):
        f, v_plus = _solve_guess(W, v_free, lo, hi, status)
        count, last = 0, -1
        for i in range(n):
            bad[i] = 0
            if status[i] == 0 and f[i] > hi[i] + tol_f:
                bad[i] = 1
            elif status[i] == 0 and f[i] < lo[i] - tol_f:
                bad[i] = -1
            elif not fixed[i] and ((status[i] == 1 and v_plus[i] < -tol_v)
                                   or (status[i] == -1 and v_plus[i] > tol_v)):
                bad[i] = 2
            if bad[i] != 0:
                count, last = count + 1, i
        if count == 0:
            for i in range(n):
                if status[i] == 0:
                    v_plus[i] = 0.0  # removes rounding: a sticking joint is exactly at rest
            return True, f, v_plus
        if count < best:
            best, backups = count, 3
        elif backups > 0:
            backups -= 1
        else:  # Murty's rule: flip only the last offending joint
            for i in range(n):
                if i != last:
                    bad[i] = 0
        for i in range(n):
            if bad[i] != 0:
                status[i] = 0 if bad[i] == 2 else bad[i]
    return False, f, v_plus


@njit(cache=True)
def _solve_guess(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forces and velocities if the joints with status 0 stick and the others slide."""
    n = v_free.size
    f = np.zeros(n)
    for i in range(n):
        if status[i] > 0:
            f[i] = hi[i]
        elif status[i] < 0:
            f[i] = lo[i]
    rows = np.flatnonzero(status == 0)
    if rows.size:
        W_s = W[rows]
        rhs = v_free[rows] - np.dot(W_s, f)  # f is 0 on the sticking joints here
        f[rows] = np.linalg.solve(np.ascontiguousarray(W_s[:, rows]), rhs)
    return f, v_free - np.dot(W, f)


@njit(cache=True)
def _gauss_seidel(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Projected Gauss-Seidel on the box QP (slow, always converges for SPD W).

    Gauss-Seidel converges linearly, slowly for an ill-conditioned :math:`W`; from the
    stick/slide pattern of its last iterate, pivoting finds the exact solution, which is
    returned when pivoting settles.
    """
    n = v_free.size
    f = np.zeros(n)
    for _ in range(_SWEEPS):
        change = 0.0
        for i in range(n):
            new = min(max(f[i] + (v_free[i] - np.dot(W[i], f)) / W[i, i], lo[i]), hi[i])
            change = max(change, abs(new - f[i]))
            f[i] = new
        if change < _RTOL * (1.0 + np.max(hi - lo)):
            break
    width = hi - lo
    status = np.zeros(n, np.int64)
    for i in range(n):
        if f[i] >= hi[i] - 1e-6 * width[i]:
            status[i] = 1
        elif f[i] <= lo[i] + 1e-6 * width[i]:
            status[i] = -1
    settled, f_exact, v_exact = _pivot(W, v_free, lo, hi, status)
    if settled:
        return f_exact, v_exact
    return f, v_free - np.dot(W, f)
