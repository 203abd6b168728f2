"""Geometric paths :math:`q_d(s)` in joint space, (4)."""

from __future__ import annotations

import numpy as np

from .circle import Circle
from .custom import CustomPath
from .path import Path
from .point_to_point import PointToPoint
from .spline import Spline


def check_derivatives(path: Path, s_values: np.ndarray, step: float = 1e-6
                      ) -> tuple[float, float]:
    """Largest error of ``dq_d/ds`` and ``d²q_d/ds²`` against central differences."""
    err1 = err2 = 0.0
    for s in np.asarray(s_values, dtype=float):
        _, dq, ddq = path.evaluate(s)
        qp, dqp, _ = path.evaluate(s + step)
        qm, dqm, _ = path.evaluate(s - step)
        err1 = max(err1, float(np.max(np.abs((qp - qm) / (2 * step) - dq))))
        err2 = max(err2, float(np.max(np.abs((dqp - dqm) / (2 * step) - ddq))))
    return err1, err2


__all__ = ["Circle", "CustomPath", "Path", "PointToPoint", "Spline", "check_derivatives"]
