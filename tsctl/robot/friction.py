"""Joint friction: viscous plus asymmetric Coulomb, shared by estimate and plant.

The friction torque on the left-hand side of (1) is

.. math::

    f(\\dot q)_i = F_{v,i} \\dot q_i + f_{c,i}(\\dot q_i), \\qquad
    f_{c,i}(\\dot q_i) = \\begin{cases} f^+_{c,i} & \\dot q_i \\ge 0 \\\\
                                       -f^-_{c,i} & \\dot q_i < 0 \\end{cases}

which is the paper's (32)-(33) (Table 1 has :math:`f^+ \\ne f^-`). The controller
uses this function as written. The simulator treats the Coulomb part as set-valued at
rest (see :mod:`tsctl.simulation.simulator`), so that a joint below static friction
neither creeps nor chatters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ConfigError


@dataclass(frozen=True)
class Friction:
    """Per-joint viscous and asymmetric Coulomb friction, in torque units.

    Each parameter is one value per joint, finite and >= 0.

    Parameters
    ----------
    viscous:
        :math:`F_v` diagonal [N·m·s/rad].
    coulomb_positive:
        :math:`f_c^+`, friction magnitude while :math:`\\dot q \\ge 0` [N·m].
    coulomb_negative:
        :math:`f_c^-`, friction magnitude while :math:`\\dot q < 0` [N·m].
    """

    viscous: np.ndarray
    coulomb_positive: np.ndarray
    coulomb_negative: np.ndarray

    def __post_init__(self) -> None:
        for name in ("viscous", "coulomb_positive", "coulomb_negative"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(value)) or np.any(value < 0):
                raise ConfigError(
                    f"friction {name} must be finite and >= 0, got {value.tolist()}"
                )
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        n = self.viscous.size
        if self.coulomb_positive.size != n or self.coulomb_negative.size != n:
            raise ConfigError("friction arrays must all have one entry per joint")
        has_coulomb = bool(np.any(self.coulomb_positive > 0) or np.any(self.coulomb_negative > 0))
        object.__setattr__(self, "_has_coulomb", has_coulomb)  # not a field: read per step

    @classmethod
    def zero(cls, n: int) -> Friction:
        """No friction on ``n`` joints.

        Parameters
        ----------
        n:
            Number of joints.
        """
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.viscous.size)

    @property
    def has_coulomb(self) -> bool:
        """Whether any joint has Coulomb friction."""
        return self._has_coulomb  # type: ignore[attr-defined, no-any-return]

    def scaled(self, factor: float) -> Friction:
        """Every coefficient multiplied by ``factor`` (0 leaves friction out).

        Parameters
        ----------
        factor:
            Scale [-], finite and >= 0.
        """
        if not np.isfinite(factor) or factor < 0:
            raise ConfigError(f"friction scale must be finite and >= 0, got {factor}")
        return Friction(
            self.viscous * factor, self.coulomb_positive * factor, self.coulomb_negative * factor
        )

    def coulomb(self, v: np.ndarray) -> np.ndarray:
        """Coulomb term :math:`f_c(\\dot q)` of (33) [N·m], with :math:`f_c(0) = f_c^+`.

        Parameters
        ----------
        v:
            Joint velocities :math:`\\dot q` (n,) [rad/s or m/s].
        """
        return np.where(v >= 0.0, self.coulomb_positive, -self.coulomb_negative)

    def torque(self, v: np.ndarray) -> np.ndarray:
        """Friction torque :math:`F_v \\dot q + f_c(\\dot q)` of (1) [N·m]; see :meth:`coulomb`.

        Parameters
        ----------
        v:
            Joint velocities :math:`\\dot q` (n,) [rad/s or m/s].
        """
        if not self._has_coulomb:  # type: ignore[attr-defined]
            return self.viscous * v  # f_c = 0 for every velocity and direction
        return self.viscous * v + self.coulomb(v)

    def static_bound(self) -> np.ndarray:
        """Largest Coulomb magnitude per joint, :math:`f^M_{c,i}` of (3) [N·m]."""
        return np.maximum(self.coulomb_positive, self.coulomb_negative)
