"""A path given by user callables."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..exceptions import PathError
from .path import Path

Function = Callable[[float], "np.ndarray | list[float]"]


class CustomPath(Path):
    """A path from three callables :math:`q_d(s)`, :math:`dq_d/ds(s)`, :math:`d^2q_d/ds^2(s)`.

    The derivatives are the caller's responsibility; ``tests/test_paths.py`` shows how
    to check them against finite differences with :func:`tsctl.paths.check_derivatives`.

    Parameters
    ----------
    q, dq, ddq:
        Callables of a float returning shape (n,).
    s_start, s_end:
        Domain; ``s_end = inf`` for a periodic path.
    """

    def __init__(self, q: Function, dq: Function, ddq: Function, s_start: float = 1.0,
                 s_end: float = 2.0) -> None:
        if not (math.isfinite(s_start) and s_end > s_start):
            raise PathError(f"need s_end > s_start, got [{s_start}, {s_end}]")
        self._f = (q, dq, ddq)
        self.s_start, self.s_end = float(s_start), float(s_end)
        try:
            sample = [np.asarray(f(self.s_start), dtype=float).reshape(-1) for f in self._f]
        except Exception as error:  # user code: any failure is reported
            raise PathError(f"custom path fails at s = {self.s_start}: {error}") from error
        if len({x.size for x in sample}) != 1:
            raise PathError("custom path functions return arrays of different sizes")
        self.dim = sample[0].size

    def evaluate(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :math:`q_d(s)`, :math:`dq_d/ds` and :math:`d^2q_d/ds^2`: the callables at ``s``.

        Parameters
        ----------
        s:
            Path parameter [-].
        """
        q, dq, ddq = self._f
        return (np.asarray(q(s), dtype=float), np.asarray(dq(s), dtype=float),
                np.asarray(ddq(s), dtype=float))
