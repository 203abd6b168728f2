"""Controller gains, with the paper's values (41)-(42) and section 5.2.3 as defaults."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigError


def _is_number(value: object) -> bool:
    """A real number (numpy scalars included), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _positive(name: str, value: object) -> float:
    number = float(value) if _is_number(value) else math.nan  # type: ignore[arg-type]
    if not math.isfinite(number) or number <= 0:
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return number


@dataclass(frozen=True)
class TrackingGains:
    """Diagonal :math:`K_p` [1/s²] and :math:`K_v` [1/s] of (10) and (16).

    Scalars apply to every joint; sequences give one value per joint.
    """

    kp: float | tuple[float, ...] = 70.0  # [1/s²] (41)
    kv: float | tuple[float, ...] = 3.5  # [1/s] (42)

    def __post_init__(self) -> None:
        for name in ("kp", "kv"):
            value = getattr(self, name)
            if _is_number(value):
                object.__setattr__(self, name, _positive(name, value))
            else:
                if isinstance(value, str) or not hasattr(value, "__iter__"):
                    raise ConfigError(f"{name} must be a number > 0 or one per joint, got "
                                      f"{value!r}")
                values = tuple(_positive(f"{name}[{i}]", v) for i, v in enumerate(value))
                object.__setattr__(self, name, values)

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """:math:`K_p` and :math:`K_v` diagonals as arrays of length ``n``."""
        out = []
        for name in ("kp", "kv"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim == 0:
                value = np.full(n, float(value))
            elif value.size != n:
                raise ConfigError(f"{name} has {value.size} values for {n} joints")
            out.append(value.copy())
        return out[0], out[1]


class GainRow:
    """:math:`K_p` or :math:`K_v` of a controller: one row of its ``_gains`` array.

    Reading gives a writable view (editing it in place changes the next step);
    assigning a number or one value per joint, each finite and > 0, replaces the row.
    The compiled steps read ``_gains`` (:mod:`tsctl.control.kernels`).
    """

    def __init__(self, row: int, name: str) -> None:
        self.row, self.name = row, name

    def __get__(self, obj: Any, owner: type | None = None) -> np.ndarray:
        return obj._gains[self.row]  # type: ignore[no-any-return]

    def __set__(self, obj: Any, value: object) -> None:
        n = obj._gains.shape[1]
        try:
            row = np.broadcast_to(np.asarray(value, dtype=float), (n,))
        except (TypeError, ValueError):
            raise ConfigError(f"{self.name} must be a number or {n} numbers, got "
                              f"{value!r}") from None
        if not np.all(np.isfinite(row) & (row > 0)):
            raise ConfigError(f"{self.name} must be finite and > 0, got {row.tolist()}")
        obj._gains[self.row] = row


class TrackingGainRows:
    """:math:`K_p`, :math:`K_v` of a tracking controller (a mixin of the controller class).

    :meth:`_init_gains` keeps the :class:`TrackingGains` as ``gains`` and their arrays
    as the rows of ``_gains``, which the compiled steps read; ``kp`` and ``kv`` are
    those rows (:class:`GainRow`).
    """

    kp = GainRow(0, "kp")
    """:math:`K_p` [1/s²], one per joint (a view: editable in place)."""
    kv = GainRow(1, "kv")
    """:math:`K_v` [1/s], one per joint."""
    gains: TrackingGains
    _gains: np.ndarray

    def _init_gains(self, gains: TrackingGains | None, dof: int, scratch: int = 4) -> None:
        """Keep ``gains`` (default :class:`TrackingGains`) and its rows for ``dof`` joints.

        The compiled steps take one ``(2 + scratch, dof)`` array, ``_rows``: :math:`K_p`,
        :math:`K_v`, then ``scratch`` rows of work space; ``_gains`` and ``_work`` are
        views of it.
        """
        self.gains = gains or TrackingGains()
        self._rows = np.empty((2 + scratch, dof))
        self._rows[:2] = np.vstack(self.gains.arrays(dof))  # rows K_p, K_v (kernels)
        self._gains, self._work = self._rows[:2], self._rows[2:]


@dataclass(frozen=True)
class ScalingGains:
    """Gains of the time-scaling loop (24)-(25).

    Attributes
    ----------
    kpc:
        :math:`k_{pc}` [1/s²], default 10.
    kvc:
        :math:`k_{vc}` [1/s], default :math:`2\\sqrt{k_{pc}}` (critically damped).
    kr:
        :math:`k_r` [1/s] of the estimator (25), default :math:`k_{pc}/2`.
    homing_target:
        Value the estimator's reference :math:`r` relaxes to once a finite timing law
        has ended, so that :math:`\\sigma` reaches :math:`s_f` in finite time
        (see :class:`tsctl.control.TimeScalingController`). Must exceed 1.
    """

    kpc: float = 10.0
    kvc: float | None = None
    kr: float | None = None
    homing_target: float = 1.02

    def __post_init__(self) -> None:
        object.__setattr__(self, "kpc", _positive("kpc", self.kpc))
        object.__setattr__(self, "kvc", _positive("kvc", self.kvc if self.kvc is not None
                                                  else 2.0 * math.sqrt(self.kpc)))
        object.__setattr__(self, "kr", _positive("kr", self.kr if self.kr is not None
                                                 else self.kpc / 2.0))
        if not (math.isfinite(self.homing_target) and self.homing_target > 1.0):
            raise ConfigError(f"homing_target must be > 1, got {self.homing_target}")
