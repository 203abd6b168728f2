"""Coulomb friction as a set-valued force at rest, solved per time step.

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
"""

from __future__ import annotations

import numpy as np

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
    lo, hi = -np.asarray(f_neg, dtype=float), np.asarray(f_pos, dtype=float)
    tol_f = _RTOL * (1.0 + float(np.max(hi - lo)))
    # status: +1 sliding forward (f = f+), -1 sliding backward (f = -f-), 0 sticking.
    if f_guess is not None:
        status = np.where(f_guess >= hi - tol_f, 1, np.where(f_guess <= lo + tol_f, -1, 0))
    else:
        status = np.sign(v_free).astype(int)
    solution = _pivot(W, v_free, lo, hi, status)
    return solution if solution is not None else _gauss_seidel(W, v_free, lo, hi)


def _pivot(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           status: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Block principal pivoting from the guess ``status``; None if it does not settle."""
    fixed = hi - lo <= 0.0  # frictionless joints: f = 0 whatever they do
    tol_f = _RTOL * (1.0 + float(np.max(hi - lo)))
    tol_v = _RTOL * (1.0 + float(np.max(np.abs(v_free))))
    status = status.copy()
    status[fixed] = 1  # with hi = 0 this pins f = 0
    best, backups = v_free.size + 1, 3
    for _ in range(_PIVOTS):
        f, v_plus, stick = _solve_guess(W, v_free, lo, hi, status)
        bad_high = stick & (f > hi + tol_f)
        bad_low = stick & (f < lo - tol_f)
        bad_slide = ~fixed & (((status == 1) & (v_plus < -tol_v))
                              | ((status == -1) & (v_plus > tol_v)))
        bad = bad_high | bad_low | bad_slide
        count = int(np.count_nonzero(bad))
        if count == 0:
            v_plus[stick] = 0.0  # removes rounding: a sticking joint is exactly at rest
            return f, v_plus
        if count < best:
            best, backups = count, 3
        elif backups > 0:
            backups -= 1
        else:  # Murty's rule: flip only the last offending joint
            last = int(np.flatnonzero(bad)[-1])
            bad[:] = False
            bad[last] = True
        status = np.where(bad & bad_high, 1, np.where(bad & bad_low, -1,
                                                      np.where(bad & bad_slide, 0, status)))
    return None


def _solve_guess(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                 status: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces and velocities if the joints with status 0 stick and the others slide."""
    f = np.where(status > 0, hi, np.where(status < 0, lo, 0.0))
    stick = status == 0
    rows = np.flatnonzero(stick)
    if rows.size:
        W_s = W[rows]
        rhs = v_free[rows] - W_s @ f  # f is 0 on the sticking joints here
        f[rows] = np.linalg.solve(W_s[:, rows], rhs)
    return f, v_free - W @ f, stick


def _gauss_seidel(W: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Projected Gauss-Seidel on the box QP (slow, always converges for SPD W).

    Gauss-Seidel converges linearly, slowly for an ill-conditioned :math:`W`; from the
    stick/slide pattern of its last iterate, pivoting finds the exact solution, which is
    returned when pivoting settles.
    """
    f = np.zeros(v_free.size)
    diag = np.diag(W)
    for _ in range(_SWEEPS):
        change = 0.0
        for i in range(v_free.size):
            new = min(max(f[i] + (v_free[i] - W[i] @ f) / diag[i], lo[i]), hi[i])
            change = max(change, abs(new - f[i]))
            f[i] = new
        if change < _RTOL * (1.0 + float(np.max(hi - lo))):
            break
    width = hi - lo
    status = np.where(f >= hi - 1e-6 * width, 1, np.where(f <= lo + 1e-6 * width, -1, 0))
    exact = _pivot(W, v_free, lo, hi, status)
    return exact if exact is not None else (f, v_free - W @ f)
