r"""Controller gains: the paper's values (41)-(42) and section 5.2.3, and the robot's own.

:class:`TrackingGains` holds :math:`K_p, K_v`; its defaults are the paper's 70 / 3.5,
chosen for one direct-drive arm. A controller given no gains takes the rule of
:meth:`TrackingGains.for_robot`, from the robot's own model:

.. math::

    k_i = \kappa\,h_i, \qquad h_i = \tau^{max}_i - |\hat g_i(q_0)| - \hat f^M_{c,i},
    \qquad \omega_i = \min\Big(\sqrt{k_i/\hat M_{ii}(q_0)},\ \omega_{rate}\Big),
    \qquad K_{p,i} = \omega_i^2, \quad K_{v,i} = 2\zeta\omega_i

with :math:`\kappa` = :data:`STIFFNESS` [1/rad] (the proportional term alone uses joint
i's static torque headroom :math:`h_i` at an error of :math:`1/\kappa`, about 8°; the
stiffness of Franka's joint impedance examples, 600 N·m/rad on its 87 N·m joints, is
:math:`\kappa \approx 7`), :math:`\zeta = 1` (:data:`DAMPING`: critically damped, so
that the loop does not resonate with an unmodelled payload at the path's frequency;
with :math:`\hat M \ne M` the loop's damping becomes :math:`\zeta\sqrt{\hat M/M}`,
still 0.8 at a model 50 % too light) and :math:`\omega_{rate} = 2\pi f/`
:data:`RATE_FRACTION` (a bandwidth well below the control rate f). Gains that differ
between joints act through the factor of :math:`\hat M`
(:func:`tsctl.control.feedback_kernels.inertia_feedback`): the feedback torque's stiffness
:math:`LK_pL^T` and damping :math:`LK_vL^T` are symmetric, so no inertia error of the
plant makes the loop unstable. ``docs/method.md``,
"Default gains", gives the rule's reasons; ``tsctl inspect ROBOT`` prints its values.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from .kernels import (
    DISTURBANCE,
    LAST_ACC,
    LAST_U,
    LAST_V,
    RATE_CLIPPED,
    SPEED_LIMIT,
    STEP_MAX,
    WORK_ROWS,
)

STIFFNESS = 7.0  # [1/rad] κ: joint stiffness k_i = κ h_i of the default gains
DAMPING = 1.0  # [-] ζ of the default gains
RATE_FRACTION = 50.0  # [-] the default bandwidth is at most 2π rate / this (125 rad/s at 1 kHz)
HEADROOM_FLOOR = 0.1  # [-] h_i is taken as at least this fraction of τ_max (assumption (3))
SPEED_BARRIER_STEPS = 10  # [periods] default time constant of the arm-speed barrier
DISTURBANCE_TIME = 0.02  # [s] time constant of the barrier's disturbance estimate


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

    Parameters
    ----------
    kp:
        :math:`K_p` [1/s²], each finite and > 0; default 70 (41).
    kv:
        :math:`K_v` [1/s], each finite and > 0; default 3.5 (42).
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

    @classmethod
    def for_robot(cls, robot: Any, rate: float = 1000.0) -> TrackingGains:
        """The default gains of ``robot`` at the control rate ``rate`` (module doc).

        Parameters
        ----------
        robot:
            The estimated :class:`tsctl.Robot`.
        rate:
            Control rate [Hz].
        """
        _, omega = default_bandwidth(robot, rate)
        return cls(kp=tuple(float(w * w) for w in omega),
                   kv=tuple(float(2.0 * DAMPING * w) for w in omega))

    def arrays(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """:math:`K_p` and :math:`K_v` diagonals as arrays of length ``n`` (new arrays).

        Parameters
        ----------
        n:
            Number of joints; per-joint gains must have this many values.
        """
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

    def _init_gains(self, gains: TrackingGains | None, robot: Any, rate: float,
                    scratch: int = WORK_ROWS) -> None:
        """Keep ``gains`` and its rows for the robot's joints.

        ``gains`` ``None``: the robot's own, :meth:`TrackingGains.for_robot` at the
        control rate ``rate`` [Hz]. The compiled steps take one array, ``_rows``:
        :math:`K_p`, :math:`K_v`, then ``scratch`` rows of work space and, with the
        kernels' :data:`~tsctl.control.kernels.WORK_ROWS`, n more for the inertia's factor
        (:func:`~tsctl.control.feedback_kernels.inertia_feedback`); ``_gains`` and ``_work`` are
        views of it.
        """
        if gains is not None and not isinstance(gains, TrackingGains):
            raise ConfigError(f"gains must be a TrackingGains, got {type(gains).__name__}")
        self.gains = gains or TrackingGains.for_robot(robot, rate)
        dof = robot.dof
        factor = dof if scratch == WORK_ROWS else 0  # the rows of the inertia's factor
        self._rows = np.zeros((2 + scratch + factor, dof))
        self._rows[:2] = np.vstack(self.gains.arrays(dof))  # rows K_p, K_v (kernels)
        self._gains, self._work = self._rows[:2], self._rows[2:]
        if scratch == WORK_ROWS:  # the command's largest change per step (inf: no limit)
            limit = robot.command_rate_limit
            self._work[STEP_MAX] = np.inf if limit is None else limit / float(rate)
            self._work[SPEED_LIMIT] = np.inf  # the feedback closes errors at any speed
        self._reset_rows()

    def _limit_closing_speed(self, v_max: np.ndarray) -> None:
        """Close tracking errors no faster than the joint speed limits ``v_max`` allow.

        The tracking error the feedback acts on is scaled down so that
        the joint speeds it asks stay within ``v_max`` [rad/s] (``inf``: no limit;
        :func:`tsctl.control.feedback_kernels.closing_scale`).
        The time-scaling and look-ahead controllers call it with the limits they keep.
        """
        self._work[SPEED_LIMIT] = v_max

    def _reset_rows(self) -> None:
        """No disturbance, last step or last command: the barrier and rate band at rest."""
        if self._work.shape[0] > WORK_ROWS:
            self._work[DISTURBANCE] = 0.0
            self._work[LAST_ACC] = 0.0
            self._work[LAST_V] = np.nan
            self._work[LAST_U] = np.nan
            self._work[RATE_CLIPPED] = 0.0

    @property
    def rate_clipped(self) -> np.ndarray | None:
        """Per joint, 1.0 where the last step clipped its command to the torque-rate limit.

        A view, rewritten every step (``None`` without work rows). The step keeps each
        joint's command within :math:`\\Delta u^{max} =` :attr:`tsctl.Robot.command_rate_limit`
        :math:`\\times\\Delta t` of the last one: the time-scaling and look-ahead steps by
        a bound on :math:`\\ddot c` or :math:`\\ddot\\sigma`, and every step by a clip where
        that bound cannot hold (:func:`tsctl.control.kernels.keep_command_rate`).
        """
        return self._work[RATE_CLIPPED] if self._work.shape[0] > WORK_ROWS else None

    def set_last_command(self, u: np.ndarray) -> None:
        """The last command as it reached the arm [command unit], for the torque-rate limit.

        A step remembers its own command; a loop that changes the command on its way (the
        gravity a Franka adds, :mod:`tsctl.hardware`) gives the last one here, in the
        controller's terms, before the next step.

        Parameters
        ----------
        u:
            The command (n,) [command unit]; NaN: no last command (no bound).
        """
        if self._work.shape[0] > WORK_ROWS:
            self._work[LAST_U] = u


@dataclass(frozen=True)
class ScalingGains:
    """Gains of the time-scaling loop (24)-(25).

    Parameters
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


def barrier_rate(rate: float, speed_rate: float | None) -> float:
    """λ [1/s] of the arm-speed barrier: ``speed_rate``, or ``rate`` / SPEED_BARRIER_STEPS.

    (:func:`tsctl.control.scaling_bounds.arm_speed_bounds`: the predicted joint speed
    closes at most λΔt of its distance to the limit per step.)
    """
    if speed_rate is None:
        return float(rate) / SPEED_BARRIER_STEPS
    return _positive("speed_rate [1/s]", speed_rate)


def disturbance_gain(rate: float) -> float:
    """β = Δt/τ of the barrier's disturbance estimate (τ = :data:`DISTURBANCE_TIME`)."""
    return min(1.0, 1.0 / (float(rate) * DISTURBANCE_TIME))


def default_bandwidth(robot: Any, rate: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """``(h, ω)`` of the default gains: each joint's headroom [N·m] and bandwidth [rad/s].

    :meth:`TrackingGains.for_robot`'s rule (module doc), at the robot's initial
    configuration :math:`q_0`; :math:`\\hat M_{ii}` includes the joints' armature.
    """
    import pinocchio as pin

    from ..reference import static_margin

    rate = _positive("control rate [Hz]", rate)
    q0 = robot.q_initial
    M = pin.crba(robot.model, robot.model.createData(), robot.pin_q(q0))
    inertia = np.maximum(np.diag(M), 1e-12)
    limit = np.asarray(robot.torque_limit, dtype=float)
    headroom = np.maximum(static_margin(robot, q0), HEADROOM_FLOOR * limit)
    omega = np.minimum(np.sqrt(STIFFNESS * headroom / inertia),
                       2.0 * math.pi * rate / RATE_FRACTION)
    return headroom, omega
