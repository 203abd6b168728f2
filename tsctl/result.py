"""Results of a run: the recorded arrays, their metrics, and their files.

A :class:`Result` holds one row per control step. Saved as ``.npz`` (every array
below plus ``meta``, a JSON string of the scalar fields) and a metrics ``.json``:

=================  ========  ===============================================
array              shape     meaning
=================  ========  ===============================================
``t``              (N,)      time of the step [s]
``q``, ``v``       (N, n)    measured joint positions and velocities
``q_ref``          (N, n)    reference :math:`q_d(\\sigma)` (classical: :math:`q_d(s)`)
``v_ref``          (N, n)    reference velocity :math:`q_d'(\\sigma)\\dot\\sigma`
``e``              (N, n)    tracking error :math:`q_d(\\sigma) - q`
``u``              (N, n)    commanded :math:`u` [command unit]
``u_applied``      (N, n)    :math:`\\mathrm{sat}(u)` delivered by the actuator
``saturated``      (N, n)    :math:`|u_i| > u_i^{max}` (relative tolerance 1e-9)
``sigma``          (N,)      :math:`\\sigma = c s` (11)
``sigma_dot``      (N,)      :math:`\\dot\\sigma`
``c``, ``c_dot``   (N,)      time-scaling factor and velocity (22)
``c_ddot``         (N,)      time-scaling acceleration used (23), (26)
``c_ddot_min/max`` (N,)      bounds (21), (20)
``r``              (N,)      time-scaling reference (25)
``crossed``        (N,)      the bounds crossed, :math:`\\ddot c^{max} < \\ddot c^{min}`
=================  ========  ===============================================
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigError, TsctlError

ARRAYS = ("t", "q", "v", "q_ref", "v_ref", "u", "u_applied", "saturated", "sigma",
          "sigma_dot", "c", "c_dot", "c_ddot", "c_ddot_min", "c_ddot_max", "r", "crossed")


@dataclass(frozen=True)
class Metrics:
    """Summary numbers of a :class:`Result` (see :meth:`Result.metrics`)."""

    window: tuple[float, float]  # [s] time window of the error metrics
    rms_error: float  # RMS of ||q_d(sigma) - q|| over the window [rad]
    max_error: float  # max of ||q_d(sigma) - q|| over the window [rad]
    saturation_fraction: tuple[float, ...]  # per joint, fraction of steps with |u| > u_max
    both_saturated_fraction: float  # fraction of steps with every joint saturated
    max_abs_u: tuple[float, ...]  # per joint, max |u| commanded [command unit]
    crossed_fraction: float  # fraction of steps where (20)-(21) crossed
    crossed_steps: int  # number of such steps
    c_final: float  # c at the end
    sigma_final: float  # sigma at the end
    mean_sigma_dot: float  # mean path speed over the window [1/s]
    backward_fraction: float  # fraction of steps with sigma_dot < 0 (moving back along the path)
    finished: bool  # a finite task reached s_f and settled
    finish_time: float | None  # time sigma reached s_f [s] (finite tasks)
    nominal_time: float | None  # time s(t) reaches s_f [s] (finite tasks)
    time_ratio: float | None  # finish_time / nominal_time
    progress: float  # (sigma_final - s0) / (s(t_final) - s0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Result:
    """The recorded run of one controller on one plant."""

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
    controller: str = ""
    robot: str = ""
    joint_names: tuple[str, ...] = ()
    command_limit: tuple[float, ...] = ()
    command_unit: str = ""
    rate: float = 1000.0
    s_start: float = 1.0
    s_end: float = math.inf
    s_nominal_final: float = math.nan  # s(t) at the last step
    nominal_time: float = math.inf
    finished: bool = False
    info: dict[str, Any] = field(default_factory=dict)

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
        """Steps in the last ``last`` seconds (all steps if ``None``)."""
        if last is None:
            return np.ones(self.t.size, dtype=bool)
        if not (math.isfinite(last) and last > 0):
            raise ConfigError(f"metrics window must be > 0 s, got {last}")
        return self.t >= self.t[-1] - last + 0.5 / self.rate

    def metrics(self, last: float | None = None) -> Metrics:
        """Metrics, with the error and speed metrics over the last ``last`` seconds."""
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
            backward_fraction=float((self.sigma_dot < 0).mean()),
            finished=bool(self.finished),
            finish_time=finish,
            nominal_time=nominal,
            time_ratio=(finish / nominal) if (finish is not None and nominal) else None,
            progress=float((self.sigma[-1] - self.s_start) / advance) if advance > 0 else 1.0,
        )

    def meta(self) -> dict[str, Any]:
        """The scalar fields, JSON-ready."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ARRAYS}
        out["joint_names"] = list(self.joint_names)
        out["command_limit"] = list(self.command_limit)
        return out

    def save(self, path: str | Path, *, metrics_window: float | None = None,
             overwrite: bool = False) -> tuple[Path, Path]:
        """Write ``path`` (.npz) and ``<stem>.metrics.json`` beside it; return both paths.

        Raises :class:`~tsctl.TsctlError` if a file exists and ``overwrite`` is false.
        """
        npz = Path(path).with_suffix(".npz")
        js = npz.with_suffix(".metrics.json")
        for target in (npz, js):
            if target.exists() and not overwrite:
                raise TsctlError(f"{target} exists; pass overwrite=True to replace it")
        arrays = {name: getattr(self, name) for name in ARRAYS}
        arrays["e"] = self.e
        np.savez_compressed(npz, meta=np.array(json.dumps(jsonable(self.meta()))), **arrays)
        js.write_text(json.dumps(jsonable(self.metrics(metrics_window).to_dict()), indent=2)
                      + "\n")
        return npz, js

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result written by :meth:`save`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in ARRAYS}
                meta = json.loads(str(data["meta"]))
        except (OSError, KeyError, ValueError) as error:
            raise TsctlError(f"{path} is not a tsctl result file: {error}") from error
        meta["joint_names"] = tuple(meta["joint_names"])
        meta["command_limit"] = tuple(meta["command_limit"])
        for key in ("s_end", "nominal_time", "s_nominal_final", "s_start"):
            meta[key] = float(meta[key]) if meta[key] is not None else math.inf
        return cls(**arrays, **meta)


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
