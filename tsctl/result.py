"""Results of a run: the recorded arrays, their metrics, and their files.

A :class:`Result` holds one row per control step. Saved as ``.npz`` (every array
below plus ``meta``, a JSON string of the scalar fields) and a metrics ``.json``:

=================  ========  ===============================================
array              shape     meaning
=================  ========  ===============================================
``t``              (N,)      time of the step [s]
``q``, ``v``       (N, n)    the plant's (true) joint positions and velocities
``q_measured``     (N, n)    what the controller saw (only with a measurement chain,
``v_measured``               :class:`tsctl.simulation.Sensing`; else absent)
``q_ref``          (N, n)    reference :math:`q_d(\\sigma)` (classical: :math:`q_d(s)`)
``v_ref``          (N, n)    reference velocity :math:`q_d'(\\sigma)\\dot\\sigma`
``e``              (N, n)    tracking error :math:`q_d(\\sigma) - q`, on the true ``q``
``u``              (N, n)    commanded :math:`u` [command unit]
``u_applied``      (N, n)    :math:`\\mathrm{sat}(u)` delivered by the actuator
``saturated``      (N, n)    :math:`|u_i| > u_i^{max}` (relative tolerance 1e-9), or rate-limited
``sigma``          (N,)      :math:`\\sigma = c s` (11)
``sigma_dot``      (N,)      :math:`\\dot\\sigma`
``c``, ``c_dot``   (N,)      time-scaling factor and velocity (22)
``c_ddot``         (N,)      time-scaling acceleration used (23), (26)
``c_ddot_min/max`` (N,)      bounds (21), (20)
``r``              (N,)      time-scaling reference (25)
``crossed``        (N,)      the bounds crossed, :math:`\\ddot c^{max} < \\ddot c^{min}`
``conflict``       (N,)      look-ahead bound below the torque bound (``lookahead`` only)
``rate_limited``   (N, n)    the step's command change was clipped to the torque-rate
                             limit (a robot with one; else absent), counted in ``saturated``
=================  ========  ===============================================

A run on a robot (:mod:`tsctl.hardware`) also keeps the signals of its loop in
:attr:`Result.hardware`, saved as ``hardware_<key>`` arrays, and its loop statistics in
``info["loop"]``; its ``saturated`` counts every joint whose command was clipped,
to the torque limit or to the torque-rate limit.

The optimum. :func:`tsctl.simulate` stores the time-optimal traversal of the path for
the *true* plant (:func:`tsctl.planning.time_optimum`, full limits): its mean
:math:`\\dot s` on a periodic path, its time from rest at :math:`s_0` to rest at
:math:`s_f` on a finite one. ``optimum_ratio`` compares the run with it.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigError, TsctlError
from .inputs import InputFileError, read_bytes

ARRAYS = ("t", "q", "v", "q_ref", "v_ref", "u", "u_applied", "saturated", "sigma",
          "sigma_dot", "c", "c_dot", "c_ddot", "c_ddot_min", "c_ddot_max", "r", "crossed")
MEASURED = ("q_measured", "v_measured")  # arrays present only with a measurement chain
BACKWARD_TOL = 1e-12  # [1/s] path speeds above -BACKWARD_TOL are rounding of a stopped reference


@dataclass(frozen=True)
class Metrics:
    """Summary numbers of a :class:`Result` (see :meth:`Result.metrics`).

    Parameters
    ----------
    window:
        Time window [s] of the error and speed metrics: its first and last step.
    rms_error, max_error:
        RMS and max of :math:`\\|q_d(\\sigma) - q\\|` over the window [rad].
    saturation_fraction:
        Per joint, the fraction of steps with :math:`|u| > u^{max}` (``saturated``).
    both_saturated_fraction:
        Fraction of steps with every joint saturated.
    max_abs_u:
        Per joint, the max :math:`|u|` commanded [command unit].
    crossed_fraction, crossed_steps:
        Fraction and number of steps where the bounds (20)-(21) crossed (``crossed``).
    c_final, sigma_final:
        :math:`c` and :math:`\\sigma` at the last step.
    mean_sigma_dot:
        Mean path speed :math:`\\dot\\sigma` over the window [1/s].
    backward_fraction:
        Fraction of steps with :math:`\\dot\\sigma <` -:data:`BACKWARD_TOL` (moving back).
    finished:
        Whether a finite task reached :math:`s_f` and settled.
    finish_time, nominal_time:
        Time [s] :math:`\\sigma` reached :math:`s_f`, and time :math:`s(t)` reaches it
        (finite tasks; else ``None``).
    time_ratio:
        ``finish_time / nominal_time`` (``None`` unless both are known).
    progress:
        :math:`(\\sigma_{final} - s_0) / (s(t_{final}) - s_0)`; 1 if :math:`s` did not move.
    conflict_steps, rate_limited_steps:
        Steps where the look-ahead bound lay below the torque bound, and steps whose
        command change was clipped to the torque-rate limit.
    optimum_ratio:
        Mean :math:`\\dot\\sigma` over the optimum's (periodic), or :math:`T^*` /
        ``finish_time`` (finite); ``None`` if either is unknown (module doc).
    max_velocity_ratio, velocity_ratio:
        :math:`\\max |\\dot q_i| / v^{max}_i` over the run (true :math:`\\dot q`): over all
        joints, and per joint; ``None`` where no limit is known.
    position_excess:
        Per joint, the largest distance of the true :math:`q_i` outside its range [rad or m].
    final_error:
        :math:`\\|q_d(\\sigma) - q\\|` at the last recorded step [rad].
    """

    window: tuple[float, float]
    rms_error: float
    max_error: float
    saturation_fraction: tuple[float, ...]
    both_saturated_fraction: float
    max_abs_u: tuple[float, ...]
    crossed_fraction: float
    crossed_steps: int
    c_final: float
    sigma_final: float
    mean_sigma_dot: float
    backward_fraction: float
    finished: bool
    finish_time: float | None
    nominal_time: float | None
    time_ratio: float | None
    progress: float
    conflict_steps: int = 0
    rate_limited_steps: int = 0
    optimum_ratio: float | None = None
    max_velocity_ratio: float | None = None
    velocity_ratio: tuple[float | None, ...] = ()
    position_excess: tuple[float, ...] = ()
    final_error: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Result:
    """The recorded run of one controller on one plant: N steps of n joints (module doc).

    Parameters
    ----------
    t:
        Time of each step (N,) [s].
    q, v:
        The plant's (true) joint positions and velocities (N, n) [rad or m, rad/s or m/s].
    q_ref, v_ref:
        The reference :math:`q_d(\\sigma)` and :math:`q_d'(\\sigma)\\dot\\sigma` (N, n).
    u, u_applied:
        The command and :math:`\\mathrm{sat}(u)` the actuator delivered (N, n)
        [command unit].
    saturated:
        (N, n) bool: :math:`|u_i| > u_i^{max}` (relative tolerance 1e-9), or rate-limited.
    sigma, sigma_dot:
        :math:`\\sigma = c s` (11) and :math:`\\dot\\sigma` [1/s], (N,).
    c, c_dot, c_ddot:
        Time-scaling factor, its velocity [1/s] and the acceleration used [1/s²], (N,).
    c_ddot_min, c_ddot_max:
        The bounds (21), (20) [1/s²], (N,).
    r, crossed:
        (N,): the time-scaling reference (25), and whether the bounds crossed (bool).
    q_measured, v_measured:
        What the controller saw (N, n), with a measurement chain
        (:class:`tsctl.simulation.Sensing`); else ``None``.
    conflict:
        (N,) bool, the look-ahead controller's conflicts; ``None`` for the others.
    rate_limited:
        (N, n) bool, the steps clipped to the torque-rate limit, for a robot with one.
    controller, robot:
        Names of the controller and of the (estimated) robot.
    joint_names:
        The joints' names, in order.
    command_limit, command_unit:
        The plant's :math:`u^{max}` per joint [command unit], and that unit's name.
    velocity_limit:
        The plant's joint speed limits [rad/s or m/s] (its URDF's, or an override).
    position_limits:
        (lower, upper) joint ranges of the plant [rad or m].
    rate:
        Control rate [Hz].
    s_start, s_end:
        :math:`s_0` of the timing law and :math:`s_f` of the task (``inf``: periodic).
    s_nominal_final:
        :math:`s(t)` at the last step.
    nominal_time:
        Time [s] the timing law reaches :math:`s_f` (``inf``: never).
    finished:
        Whether a finite task reached :math:`s_f` and settled.
    optimum_mean_speed, optimum_time:
        The time-optimal mean :math:`\\dot s` [1/s] (periodic) and time from :math:`s_0`
        to :math:`s_f` [s] (finite), for the true plant (module doc); NaN if unknown.
    info:
        Settings of the run, JSON-ready (tsctl version, substeps, plant, sensing, ...).
    adaptation, hardware:
        See the attributes below; empty by default.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    saturated: np.ndarray
    sigma: np.ndarray
    sigma_dot: np.ndarray
    c: np.ndarray
    c_dot: np.ndarray
    c_ddot: np.ndarray
    c_ddot_min: np.ndarray
    c_ddot_max: np.ndarray
    r: np.ndarray
    crossed: np.ndarray
    q_measured: np.ndarray | None = None
    v_measured: np.ndarray | None = None
    conflict: np.ndarray | None = None
    rate_limited: np.ndarray | None = None
    controller: str = ""
    robot: str = ""
    joint_names: tuple[str, ...] = ()
    command_limit: tuple[float, ...] = ()
    command_unit: str = ""
    velocity_limit: tuple[float, ...] = ()
    position_limits: tuple[tuple[float, ...], ...] = ()
    rate: float = 1000.0
    s_start: float = 1.0
    s_end: float = math.inf
    s_nominal_final: float = math.nan
    nominal_time: float = math.inf
    finished: bool = False
    optimum_mean_speed: float = math.nan
    optimum_time: float = math.nan
    info: dict[str, Any] = field(default_factory=dict)

    adaptation: dict[str, np.ndarray] = field(default_factory=dict)
    """Identification history of an adaptive run (``tsctl.identification``), at the model
    update times: ``t``, ``theta`` (θ̂ used, projected), ``residual``, ``std`` [N·m] and
    ``margin``; saved as ``adaptation_<key>`` arrays. Empty otherwise."""

    hardware: dict[str, np.ndarray] = field(default_factory=dict)
    """The loop signals of a run on a robot (:mod:`tsctl.hardware`), one row per step:
    ``time`` (the robot's clock [s]), ``period`` and ``compute`` [s] (wall time since the
    last state; from the state to the command sent), ``missed`` (periods the robot
    reported lost before the step), ``tau_sent`` (the command sent [N·m], gravity taken
    out), ``gravity`` (the gravity taken out [N·m]) and ``tau_measured`` (the robot's
    measured joint torques [N·m]); saved as ``hardware_<key>`` arrays. Empty otherwise."""

    def __post_init__(self) -> None:
        if self.conflict is not None:  # the controller's diagnostics record it as 0.0 / 1.0
            object.__setattr__(self, "conflict", np.asarray(self.conflict) != 0)
        if self.rate_limited is not None:
            object.__setattr__(self, "rate_limited", np.asarray(self.rate_limited, dtype=bool))

    @property
    def e(self) -> np.ndarray:
        """Tracking error :math:`q_d(\\sigma) - q`, shape (N, n)."""
        return self.q_ref - self.q

    @property
    def error_norm(self) -> np.ndarray:
        """:math:`\\|q_d(\\sigma) - q\\|` per step [rad]."""
        return np.linalg.norm(self.e, axis=1)

    @property
    def duration(self) -> float:
        """Length of the run [s]."""
        return float(self.t[-1] - self.t[0]) + 1.0 / self.rate if self.t.size else 0.0

    def window_mask(self, last: float | None = None) -> np.ndarray:
        """Steps in the last ``last`` seconds (all steps if ``None``), a bool mask (N,).

        Parameters
        ----------
        last:
            Length of the window [s], > 0; a window shorter than a period is the last step.
        """
        if last is None:
            return np.ones(self.t.size, dtype=bool)
        if not (math.isfinite(last) and last > 0):
            raise ConfigError(f"metrics window must be > 0 s, got {last}")
        mask = self.t >= self.t[-1] - last + 0.5 / self.rate
        if self.t.size and not mask.any():  # shorter than a period: the last step
            mask[-1] = True
        return mask

    def metrics(self, last: float | None = None) -> Metrics:
        """Metrics, with the error and speed metrics over the last ``last`` seconds.

        Parameters
        ----------
        last:
            The window [s] (:meth:`window_mask`); ``None``: the whole run.
        """
        if self.t.size == 0:
            raise TsctlError("empty result: nothing was recorded")
        mask = self.window_mask(last)
        err = self.error_norm[mask]
        limit = np.asarray(self.command_limit)
        finish = None
        if math.isfinite(self.s_end):
            reached = np.flatnonzero(self.sigma >= self.s_end)
            finish = float(self.t[reached[0]]) if reached.size else None
        nominal = self.nominal_time if math.isfinite(self.nominal_time) else None
        advance = self.s_nominal_final - self.s_start
        return Metrics(
            window=(float(self.t[mask][0]), float(self.t[mask][-1])),
            rms_error=float(np.sqrt(np.mean(err**2))),
            max_error=float(err.max()),
            saturation_fraction=tuple(float(x) for x in self.saturated.mean(axis=0)),
            both_saturated_fraction=float(self.saturated.all(axis=1).mean()),
            max_abs_u=tuple(float(x) for x in np.abs(self.u).max(axis=0)) if limit.size else (),
            crossed_fraction=float(self.crossed.mean()),
            crossed_steps=int(self.crossed.sum()),
            c_final=float(self.c[-1]),
            sigma_final=float(self.sigma[-1]),
            mean_sigma_dot=float(self.sigma_dot[mask].mean()),
            backward_fraction=float((self.sigma_dot < -BACKWARD_TOL).mean()),
            finished=bool(self.finished),
            finish_time=finish,
            nominal_time=nominal,
            time_ratio=(finish / nominal) if (finish is not None and nominal) else None,
            progress=float((self.sigma[-1] - self.s_start) / advance) if advance > 0 else 1.0,
            **self._limit_metrics(),
            conflict_steps=int(self.conflict.sum()) if self.conflict is not None else 0,
            rate_limited_steps=(int(self.rate_limited.any(axis=1).sum())
                                if self.rate_limited is not None else 0),
            optimum_ratio=self._optimum_ratio(mask, finish),
            final_error=float(self.error_norm[-1]),
        )

    def _optimum_ratio(self, mask: np.ndarray, finish: float | None) -> float | None:
        """The run against the optimum (module docstring); ``None`` if either is unknown."""
        if math.isfinite(self.s_end):
            if finish is None or not (math.isfinite(self.optimum_time) and finish > 0):
                return None
            return float(self.optimum_time / finish)
        if not (math.isfinite(self.optimum_mean_speed) and self.optimum_mean_speed > 0):
            return None
        return float(self.sigma_dot[mask].mean() / self.optimum_mean_speed)

    def _limit_metrics(self) -> dict[str, Any]:
        """``max_velocity_ratio``, ``velocity_ratio`` and ``position_excess`` (whole run)."""
        out: dict[str, Any] = {}
        v_max = np.asarray(self.velocity_limit, dtype=float)
        if v_max.size == self.v.shape[1]:
            valid = np.isfinite(v_max) & (v_max > 0)
            peak = np.abs(self.v).max(axis=0)
            ratio = [float(p / x) if ok else None
                     for p, x, ok in zip(peak, v_max, valid, strict=True)]
            out["velocity_ratio"] = tuple(ratio)
            known = [x for x in ratio if x is not None]
            out["max_velocity_ratio"] = max(known) if known else None
        if len(self.position_limits) == 2:
            out["position_excess"] = tuple(float(x) for x in self.position_excess())
        return out

    def position_excess(self) -> np.ndarray:
        """Per joint, the largest distance of the true :math:`q_i` outside its range [rad or m]."""
        if len(self.position_limits) != 2:
            return np.zeros(self.q.shape[1])
        lower, upper = (np.asarray(x, dtype=float) for x in self.position_limits)
        below = np.max(lower - self.q, axis=0)
        above = np.max(self.q - upper, axis=0)
        return np.maximum(np.maximum(below, above), 0.0)

    def position_limit_messages(self) -> list[str]:
        """One line per joint that left its position range during the run."""
        excess = self.position_excess()
        out = []
        for i in np.flatnonzero(excess > 0):
            lower, upper = self.position_limits[0][i], self.position_limits[1][i]
            out.append(f"joint '{self.joint_names[i]}' left its range [{lower:.4g}, "
                       f"{upper:.4g}] by up to {excess[i]:.3g}")
        return out

    def meta(self) -> dict[str, Any]:
        """The scalar fields, JSON-ready."""
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ARRAYS + MEASURED + ("adaptation", "conflict", "rate_limited",
                                                      "hardware")}
        out["joint_names"] = list(self.joint_names)
        out["command_limit"] = list(self.command_limit)
        out["velocity_limit"] = list(self.velocity_limit)
        out["position_limits"] = [list(x) for x in self.position_limits]
        return out

    def save(self, path: str | Path, *, metrics_window: float | None = None,
             overwrite: bool = False) -> tuple[Path, Path]:
        """Write ``path`` (.npz) and ``<stem>.metrics.json`` beside it; return both paths.

        Raises :class:`~tsctl.TsctlError` if a file exists and ``overwrite`` is false.

        Parameters
        ----------
        path:
            The result file; its suffix is replaced by ``.npz``.
        metrics_window:
            The window [s] of the saved metrics (:meth:`metrics`); ``None``: the whole run.
        overwrite:
            Replace existing files.
        """
        npz = Path(path).with_suffix(".npz")
        js = npz.with_suffix(".metrics.json")
        for target in (npz, js):
            if target.exists() and not overwrite:
                raise TsctlError(f"{target} exists; pass overwrite=True to replace it")
        arrays = {name: getattr(self, name) for name in ARRAYS}
        arrays.update({name: getattr(self, name) for name in MEASURED
                       if getattr(self, name) is not None})
        arrays.update({f"adaptation_{k}": x for k, x in self.adaptation.items()})
        arrays["e"] = self.e
        if self.conflict is not None:
            arrays["conflict"] = self.conflict
        if self.rate_limited is not None:
            arrays["rate_limited"] = self.rate_limited
        arrays.update({f"hardware_{k}": x for k, x in self.hardware.items()})
        np.savez_compressed(npz, meta=np.array(json.dumps(jsonable(self.meta()))), **arrays)
        js.write_text(json.dumps(jsonable(self.metrics(metrics_window).to_dict()), indent=2)
                      + "\n")
        return npz, js

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result written by :meth:`save`.

        Parameters
        ----------
        path:
            The ``.npz`` file.
        """
        path = Path(path)
        head = read_bytes(path, "result file")[:4]  # missing, a folder, unreadable
        if head != b"PK\x03\x04":  # every .npz is a zip archive
            raise InputFileError(path, "corrupt", f"result file {path} is corrupt: not a "
                                 "tsctl result file (not an .npz archive)")
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in ARRAYS}
                for name in ("conflict", "rate_limited"):
                    if name in data.files:
                        arrays[name] = data[name]
                arrays.update({name: data[name] for name in MEASURED if name in data})
                adaptation = {k.removeprefix("adaptation_"): data[k] for k in data.files
                              if k.startswith("adaptation_")}
                hardware = {k.removeprefix("hardware_"): data[k] for k in data.files
                            if k.startswith("hardware_")}
                meta = json.loads(str(data["meta"]))
        except zipfile.BadZipFile as error:  # the zip directory at the end is missing
            raise InputFileError(path, "truncated", f"result file {path} is truncated: its "
                                 "archive directory is missing") from error
        except KeyError as error:
            raise InputFileError(path, "corrupt", f"result file {path} is corrupt: not a "
                                 f"tsctl result file (it lacks the array {error})") from error
        except ValueError as error:  # object arrays, or meta that is not JSON
            raise InputFileError(path, "corrupt", f"result file {path} is corrupt: its "
                                 "arrays or metadata are not those tsctl writes") from error
        except (OSError, EOFError, zlib.error) as error:  # a member that does not inflate
            raise InputFileError(path, "corrupt", f"result file {path} is corrupt: an array "
                                 "does not decompress") from error
        meta["joint_names"] = tuple(meta["joint_names"])
        meta["command_limit"] = tuple(meta["command_limit"])
        meta["velocity_limit"] = tuple(math.inf if x is None else x
                                       for x in meta.get("velocity_limit", ()))
        meta["position_limits"] = tuple(tuple(math.inf * (1 if k else -1) if x is None else x
                                              for x in row)
                                        for k, row in enumerate(meta.get("position_limits", ())))
        for key in ("s_end", "nominal_time", "s_nominal_final", "s_start"):
            meta[key] = float(meta[key]) if meta[key] is not None else math.inf
        for key in ("optimum_mean_speed", "optimum_time"):  # NaN when unknown or absent
            meta[key] = math.nan if meta.get(key) is None else float(meta[key])
        return cls(**arrays, **meta, adaptation=adaptation, hardware=hardware)


def jsonable(value: Any) -> Any:
    """Replace non-finite floats by ``None`` and numpy scalars by Python ones."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value
