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
neither creeps nor chatters. The problem is a box-constrained convex QP (W is SPD) with a
unique solution, found by projected Gauss-Seidel and polished by one exact solve on the
sticking set.
"""

from __future__ import annotations

import numpy as np

_SWEEPS = 200
_TOL = 1e-13


def solve_coulomb(W: np.ndarray, v_free: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray,
                  f_guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Coulomb forces ``f`` [N·m·s/h units of W] and end velocity ``v_plus``.

    Parameters
    ----------
    W:
        Delassus matrix :math:`h M^{-1}`, symmetric positive definite.
    v_free:
        End-of-step velocity without Coulomb friction.
    f_pos, f_neg:
        Coulomb magnitudes :math:`f^+_c`, :math:`f^-_c` (both >= 0).
    f_guess:
        Warm start (e.g. the previous step's forces).
    """
    n = v_free.size
    f = np.clip(f_guess, -f_neg, f_pos) if f_guess is not None else np.zeros(n)
    diag = np.diag(W).copy()
    for _ in range(_SWEEPS):
        change = 0.0
        for i in range(n):
            vi = v_free[i] - W[i] @ f
            new = min(max(f[i] + vi / diag[i], -f_neg[i]), f_pos[i])
            change = max(change, abs(new - f[i]))
            f[i] = new
        if change < _TOL:
            break
    # Exact polish: forces strictly inside the box belong to sticking joints.
    stick = (f > -f_neg + _TOL) & (f < f_pos - _TOL)
    exact_stick = False
    if stick.any():
        slide = ~stick
        rhs = v_free[stick] - W[np.ix_(stick, slide)] @ f[slide]
        exact = np.linalg.solve(W[np.ix_(stick, stick)], rhs)
        if np.all(exact >= -f_neg[stick]) and np.all(exact <= f_pos[stick]):
            f[stick] = exact
            exact_stick = True
    v_plus = v_free - W @ f
    if exact_stick:
        v_plus[stick] = 0.0  # removes rounding: a sticking joint is exactly at rest
    return f, v_plus
