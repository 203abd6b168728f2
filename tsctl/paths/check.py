"""The derivatives of a path against central differences of the path itself."""

from __future__ import annotations

import numpy as np

from .path import Path


def finite_differences(path: Path, s: np.ndarray, step: float
                       ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    r"""Each derivative of ``path`` at the values ``s`` beside its central difference.

    Returns :math:`(q_d', [q_d(s+h) - q_d(s-h)]/2h)` and
    :math:`(q_d'', [q_d'(s+h) - q_d'(s-h)]/2h)` with :math:`h` = ``step``, arrays of
    shape (len(s), n).

    Parameters
    ----------
    path:
        The path to check.
    s:
        Path parameters [-] at which to compare.
    step:
        :math:`h` [-], the half-width of the central differences.
    """
    s = np.asarray(s, dtype=float)
    q_p, dq_p, _ = path.derivatives(s + step)
    q_m, dq_m, _ = path.derivatives(s - step)
    _, dq, ddq = path.derivatives(s)
    return (dq, (q_p - q_m) / (2 * step)), (ddq, (dq_p - dq_m) / (2 * step))


def check_derivatives(path: Path, s_values: np.ndarray, step: float = 1e-6
                      ) -> tuple[float, float]:
    """Largest error of ``dq_d/ds`` and ``d²q_d/ds²`` against central differences.

    Returns the largest absolute differences of :func:`finite_differences`, first and
    second derivative.

    Parameters
    ----------
    path:
        The path to check.
    s_values:
        Path parameters [-] at which to compare.
    step:
        Half-width [-] of the central differences.
    """
    first, second = finite_differences(path, s_values, step)
    return (float(np.max(np.abs(first[0] - first[1]))),
            float(np.max(np.abs(second[0] - second[1]))))
