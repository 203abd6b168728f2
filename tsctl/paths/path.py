"""The path interface: a geometric path :math:`q_d(s)` in joint space, (4)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from .kernels import PYTHON, path_at, path_on_grid


class Path(ABC):
    """A twice-differentiable joint-space path :math:`q_d : [s_0, s_f] \\to \\mathbb{R}^n`.

    Subclasses set :attr:`dim`, :attr:`s_start`, :attr:`s_end` and implement
    :meth:`evaluate`. A periodic path has ``s_end = inf``.
    """

    dim: int
    s_start: float
    s_end: float
    kernel_kind: int = PYTHON
    """How the controllers' compiled steps evaluate the path (:mod:`tsctl.paths.kernels`);
    :data:`~tsctl.paths.kernels.PYTHON`: through :meth:`evaluate`."""
    kernel_data: np.ndarray = np.empty(0)
    """The path's numbers in the layout of its :attr:`kernel_kind`."""

    @property
    def periodic(self) -> bool:
        """Whether the path is defined for every :math:`s \\ge s_0` (no end)."""
        return not np.isfinite(self.s_end)

    @abstractmethod
    def evaluate(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :math:`q_d(s)`, :math:`dq_d/ds` and :math:`d^2q_d/ds^2`, each of shape (n,).

        Parameters
        ----------
        s:
            Path parameter [-].
        """

    def positions(self, s: np.ndarray) -> np.ndarray:
        """:math:`q_d` at each of the values ``s``, shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        return np.array([self.evaluate(float(x))[0] for x in np.asarray(s).ravel()])

    def derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate` at each of the values ``s``, three arrays of shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        rows = [self.evaluate(float(x)) for x in np.asarray(s).ravel()]
        return tuple(np.array([r[k] for r in rows]) for k in range(3))  # type: ignore[return-value]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim}, s=[{self.s_start:g}, {self.s_end:g}])"


class CompiledPath(Path):
    """A path that the compiled steps evaluate: :meth:`evaluate` is the same compiled call.

    Subclasses set their kind (``_kind``, :mod:`tsctl.paths.kernels`) and
    :attr:`kernel_data` when built; a path does not change once built. A subclass that
    redefines :meth:`evaluate` (say, a circle with an offset) is of kind
    :data:`~tsctl.paths.kernels.PYTHON`: the controllers call its :meth:`evaluate`, and
    :meth:`derivatives` loops over it.
    """

    _kind: int = PYTHON
    _python_evaluate = False  # set per subclass: whether evaluate() is redefined

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._python_evaluate = cls.evaluate is not CompiledPath.evaluate

    @property
    def kernel_kind(self) -> int:  # type: ignore[override]
        """The path's kind for the compiled steps (:mod:`tsctl.paths.kernels`)."""
        return PYTHON if self._python_evaluate else self._kind

    def evaluate(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :math:`q_d(s)`, :math:`dq_d/ds` and :math:`d^2q_d/ds^2` (one compiled call).

        Parameters
        ----------
        s:
            Path parameter [-].
        """
        n = self.dim
        q, dq, ddq = np.empty(n), np.empty(n), np.empty(n)
        path_at(self._kind, self.kernel_data, float(s), q, dq, ddq)
        return q, dq, ddq

    def derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate` at each of the values ``s``, three arrays of shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        if self._python_evaluate:
            return super().derivatives(s)
        s = np.ascontiguousarray(s, dtype=float).ravel()
        q, dq, ddq = (np.empty((s.size, self.dim)) for _ in range(3))
        path_on_grid(self._kind, self.kernel_data, s, q, dq, ddq)
        return q, dq, ddq

    def positions(self, s: np.ndarray) -> np.ndarray:
        """:math:`q_d` at each of the values ``s``, shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        return self.derivatives(s)[0]
