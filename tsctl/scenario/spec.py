"""The scenario records: one run described reproducibly, and the key tables of its TOML.

A :class:`Scenario` names the robot (and its limit overrides), the path, the timing
law, the controllers, their gains, the model error and the run's length and rate. It
is read from TOML by :func:`tsctl.scenario.parse.from_toml`, written back by
:meth:`Scenario.to_toml` and run by :func:`tsctl.scenario.run.run_scenario`, the one
call behind ``tsctl run``. A key left out takes the value of the main job,
:meth:`Scenario.paper`, except the path and timing values that depend on the robot:
:func:`tsctl.scenario.defaults.resolve` chooses those for the loaded robot, and every
run writes them into its resolved scenario. The file format is documented in
``docs/cli.md``; :mod:`tsctl.scenario.parse` checks it. This module imports nothing
of the layers that read, resolve or run a scenario.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..control.gains import ScalingGains, TrackingGains
from ..exceptions import ConfigError
from ..hardware.limits import START_TOLERANCE
from ..model_error import ModelError
from ..planning.viable import DEFAULT_MARGIN, DEFAULT_POINTS
from .toml import PerJoint, dumps

PATH_KINDS: dict[str, tuple[str, ...]] = {
    "circle": ("joints", "center", "radius", "speed"),
    "point-to-point": ("start", "goal", "s_end"),
    "waypoints": ("points", "file", "s_end"),
}
"""Path kinds and the keys each takes (besides ``kind``)."""

TIMING_KINDS: dict[str, tuple[str, ...]] = {
    "paper": ("s_start", "ramp_time", "speed"),
    "constant": ("s_start", "speed"),
    "rest-to-rest": ("s_start", "move_time"),
}
"""Timing-law kinds and the keys each takes (besides ``kind``)."""

TIMING_ROLES: dict[str, str] = {
    "ramp_time": "the ramp time T of the paper law (39)",
    "speed": "the final path speed of the paper and constant laws",
    "move_time": "the duration of the rest-to-rest law",
}
"""What each timing key sets, for the error naming a key of another timing law."""

ROBOT_KEYS = ("spec", "joints", "torque_limits", "command_gain", "command_limits",
              "velocity_limits", "armature", "torque_rate_limit")
RUN_KEYS = ("controllers", "duration", "rate", "substeps", "metrics_window", "adapt",
            "velocity_limits", "observer", "observer_bandwidth", "observer_delay")
GAIN_KEYS = ("kp", "kv", "kpc", "kvc", "kr", "margin", "lookahead_margin", "lookahead_points")
ERROR_KEYS = ("mass_scale", "payload_mass", "payload_frame", "payload_offset", "friction_scale",
              "plant_urdf", "armature_scale", "plant_armature", "plant_engine", "plant_mjcf",
              "plant_joints", "plant_actuators")
SENSING_KEYS = ("preset", "encoder_counts", "velocity", "cutoff", "filter_order", "noise",
                "seed", "delay", "dac_bits", "dac_range", "lag")
HARDWARE_KEYS = ("host", "arm", "gravity", "realtime", "start_tolerance", "approach",
                 "stop_time", "missed_limit")
SECTIONS = ("robot", "path", "timing", "gains", "model_error", "sensing", "run", "hardware")


@dataclass(frozen=True)
class RobotSpec:
    """The estimated robot: :func:`tsctl.load_robot` arguments (limits in N·m or command unit)."""

    spec: str = "citedi_2dof"
    joints: tuple[str, ...] | None = None
    torque_limits: PerJoint = None  # tau_max [N·m] (2)
    command_gain: PerJoint = None  # K [N·m per command unit] (27)
    command_limits: PerJoint = None  # u_max [command unit] (40)
    velocity_limits: PerJoint = None  # v_max [rad/s]; overrides <limit velocity>
    armature: PerJoint = None  # rotor inertia [kg·m²], M + diag(armature); overrides sidecar
    torque_rate_limit: PerJoint = None  # |dtau/dt| max [N·m/s]; overrides the sidecar's


@dataclass(frozen=True)
class PathSpec:
    """A path :math:`q_d(s)` (4); ``None`` values are chosen for the robot at run time.

    ``joints`` names the two joints of a circle; ``center``, ``start``, ``goal`` and the
    rows of ``points`` are joint values [rad or m]; ``radius`` :math:`r_0` [rad];
    ``speed`` :math:`v_0` [rad per unit of s]; ``s_end`` :math:`s_f` of a finite path;
    ``file`` a CSV or JSON file of waypoints.
    """

    kind: str = "circle"
    joints: tuple[str, str] | None = None
    center: tuple[float, ...] | None = None
    radius: float | None = None
    speed: float | None = None
    start: tuple[float, ...] | None = None
    goal: tuple[float, ...] | None = None
    points: tuple[tuple[float, ...], ...] | None = None
    file: str | None = None
    s_end: float | None = None


@dataclass(frozen=True)
class TimingSpec:
    """A timing law :math:`s(t)` (5); ``kind = None`` picks paper (39) or rest-to-rest.

    ``s_start`` :math:`s_0 > 0` (6); ``ramp_time`` [s] and ``speed`` [1/s] of (39) or
    of a constant speed; ``move_time`` [s] of a rest-to-rest motion.
    """

    kind: str | None = None
    s_start: float = 1.0
    ramp_time: float | None = None
    speed: float | None = None
    move_time: float | None = None


@dataclass(frozen=True)
class GainSpec:
    r""":math:`K_p` [1/s²], :math:`K_v` [1/s] (41)-(42), :math:`k_{pc}, k_{vc}, k_r` (24)-(25).

    ``kp = kv = None``: the robot's own gains,
    :meth:`tsctl.control.TrackingGains.for_robot` (chosen when the scenario is resolved
    for the loaded robot, and written into the resolved scenario); one of them given:
    the other critically damped, :math:`K_v = 2\sqrt{K_p}` per joint.
    ``kvc = None`` means :math:`2\sqrt{k_{pc}}`, ``kr = None`` means :math:`k_{pc}/2`.
    ``margin`` is the fraction of the limits the TOPP-RA baseline (``toppra``) plans for;
    ``lookahead_margin`` the fraction the look-ahead controller's viable set keeps
    (:math:`\mu`, the rest is left to the feedback terms), on a grid of
    ``lookahead_points`` points (:class:`tsctl.control.LookaheadController`).
    """

    kp: float | tuple[float, ...] | None = None  # None: the robot's (TrackingGains.for_robot)
    kv: float | tuple[float, ...] | None = None
    kpc: float = ScalingGains.kpc  # section 5.2.3
    kvc: float | None = None
    kr: float | None = None
    margin: float = 0.9
    lookahead_margin: float = DEFAULT_MARGIN
    lookahead_points: int = DEFAULT_POINTS


@dataclass(frozen=True)
class SensingSpec:
    """The measurement chain (:class:`tsctl.simulation.Sensing`); all ``None``: none.

    ``preset`` (``ideal`` or ``realistic``, :func:`tsctl.simulation.sensing_preset`)
    gives the starting values; each other key, set, replaces the preset's. Units:
    ``encoder_counts`` [counts/rev, quadrature included], ``cutoff`` [Hz], ``noise``
    [rad], ``delay`` [periods], ``dac_bits`` [bits], ``dac_range`` [command unit],
    ``lag`` [s].
    """

    preset: str | None = None
    encoder_counts: float | tuple[float, ...] | None = None
    velocity: str | None = None
    cutoff: float | None = None
    filter_order: int | None = None
    noise: float | None = None
    seed: int | None = None
    delay: float | None = None
    dac_bits: int | None = None
    dac_range: float | tuple[float, ...] | None = None
    lag: float | None = None

    def overrides(self) -> dict[str, Any]:
        """The keys set, but ``preset``, as :class:`tsctl.simulation.Sensing` fields."""
        return {k: getattr(self, k) for k in SENSING_KEYS[1:] if getattr(self, k) is not None}


@dataclass(frozen=True)
class HardwareSpec:
    """A run on a real arm (``[hardware]``, :mod:`tsctl.hardware`); no ``host``: simulated.

    ``host`` the arm's address (``--robot-host``); ``arm`` the arm whose limits are
    checked (``fr3``, ``panda``; default the robot's preset); ``gravity`` the gravity
    taken out of the command (``robot``: libfranka's model, ``estimate``: the
    controllers'); ``realtime`` libfranka's real-time check (``enforce``, ``ignore``);
    ``start_tolerance`` [rad] the largest distance from the path's start at which a run
    starts; ``approach`` move there slowly first; ``stop_time`` [s] the braking time of a
    stop on the path; ``missed_limit`` the missed periods within one second that stop it.
    """

    host: str | None = None
    arm: str | None = None
    gravity: str = "robot"
    realtime: str = "enforce"
    start_tolerance: float = START_TOLERANCE
    approach: bool = False
    stop_time: float = 0.5
    missed_limit: int = 20


@dataclass(frozen=True)
class Scenario:
    """One run: robot, path, timing, controllers, gains, model error, duration and rate.

    Parameters
    ----------
    name:
        The scenario's name (``tsctl run`` names its default results folder after it).
    robot, path, timing, gains:
        The sections ``[robot]`` (:class:`RobotSpec`), ``[path]`` (:class:`PathSpec`),
        ``[timing]`` (:class:`TimingSpec`) and ``[gains]`` (:class:`GainSpec`).
    model_error:
        How the plant differs from the estimate (:class:`tsctl.ModelError`); default
        masses and inertias +20 %.
    controllers:
        Names from :data:`tsctl.control.CONTROLLERS`, run in this order.
    duration:
        Length of the run [s] (a cap for a finite task, see :func:`tsctl.simulate`).
    rate:
        Control rate [Hz].
    substeps:
        Plant integration steps per control period.
    metrics_window:
        The error metrics cover the last this many seconds; ``None`` the whole run.
    adapt:
        Every controller identifies the plant online and updates its estimated model
        (:meth:`tsctl.control.Controller.adapt`, :mod:`tsctl.identification`).
    velocity_limits:
        The controllers that can (``time-scaling``, ``lookahead``, ``toppra``) keep the
        joint speeds within the robot's velocity limits, and their optimum
        (``optimum_ratio``) keeps them too (``run.velocity_limits``; default true;
        ``false`` or ``--no-velocity-limits``: torque limits only, as in the paper).
    observer:
        Every controller reads the measurement through a model-based state observer
        with delay compensation (:func:`tsctl.estimation.observed`).
    observer_bandwidth:
        Its bandwidth [Hz]; ``None``: :data:`tsctl.estimation.DEFAULT_BANDWIDTH`.
    observer_delay:
        The delay [control periods] it predicts across; ``None``: the sensing chain's.
    sensing:
        The measurement chain between plant and controllers (``[sensing]``).
    hardware:
        A run on a real arm (``[hardware]``): with a ``host``, the controllers drive that
        arm instead of a simulated plant (:mod:`tsctl.hardware`).
    base_dir:
        Folder that relative file names in the scenario start from (not written).
    """

    name: str = "paper"
    robot: RobotSpec = field(default_factory=RobotSpec)
    path: PathSpec = field(default_factory=PathSpec)
    timing: TimingSpec = field(default_factory=TimingSpec)
    gains: GainSpec = field(default_factory=GainSpec)
    model_error: ModelError = field(default_factory=lambda: ModelError(mass_scale=1.2))
    controllers: tuple[str, ...] = ("classical", "time-scaling")
    duration: float = 10.0
    rate: float = 1000.0
    substeps: int = 1
    metrics_window: float | None = 3.0
    adapt: bool = False
    velocity_limits: bool = True
    observer: bool = False
    observer_bandwidth: float | None = None
    observer_delay: int | None = None
    sensing: SensingSpec = field(default_factory=SensingSpec)
    hardware: HardwareSpec = field(default_factory=HardwareSpec)
    base_dir: Path | None = field(default=None, compare=False)

    @classmethod
    def paper(cls) -> Scenario:
        """Return the main job: section 5 of the paper, with plant masses and inertias +20 %.

        The 2-DOF arm follows the circle of radius 1 rad, :math:`v_0 = 7.5` (section
        5.2.1) with the timing law (39) for 10 s at 1 kHz, under the classical (35)-(36)
        and the time-scaling (37)-(38) controllers with the gains (41)-(42).
        """
        return cls(
            name="paper",
            robot=RobotSpec("citedi_2dof", joints=("joint1", "joint2")),
            path=PathSpec("circle", joints=("joint1", "joint2"), center=(0.0, 0.0),
                          radius=1.0, speed=7.5),
            timing=TimingSpec("paper", s_start=1.0, ramp_time=1.0, speed=1.0),
            gains=GainSpec(kp=TrackingGains.kp, kv=TrackingGains.kv),  # (41)-(42)
        )

    def to_dict(self) -> dict[str, Any]:
        """Return the TOML layout of this scenario (unset values left out)."""
        def table(record: Any, keys: tuple[str, ...]) -> dict[str, Any]:
            out = {}
            for key in keys:
                value = getattr(record, key)
                if isinstance(value, tuple) and value and isinstance(value[0], tuple) \
                        and isinstance(value[0][0], str):
                    value = dict(value)
                if value is not None:
                    out[key] = value
            return out

        error = table(self.model_error, ERROR_KEYS)
        if error.get("payload_offset") == (0.0, 0.0, 0.0):
            del error["payload_offset"]
        if self.model_error.plant_mjcf is None:
            del error["plant_actuators"]  # an MJCF's key, written only with one
        run = table(self, RUN_KEYS)
        if not self.adapt:
            del run["adapt"]  # written only when set
        if self.velocity_limits:
            del run["velocity_limits"]  # written only when off
        if not self.observer:
            del run["observer"]  # written only when set
        sensing = table(self.sensing, SENSING_KEYS)
        hardware = table(self.hardware, HARDWARE_KEYS) if self.hardware.host else {}
        return {
            "name": self.name,
            "robot": table(self.robot, ROBOT_KEYS),
            "path": table(self.path, ("kind",) + PATH_KINDS[self.path.kind]),
            "timing": table(self.timing, ("kind",) + timing_keys(self.timing.kind)),
            "gains": table(self.gains, GAIN_KEYS),
            "model_error": error,
            **({"sensing": sensing} if sensing else {}),
            "run": run if self.metrics_window is not None else {**run, "metrics_window": 0.0},
            **({"hardware": hardware} if hardware else {}),
        }

    def to_toml(self, header: tuple[str, ...] = ()) -> str:
        """TOML text that :func:`tsctl.scenario.parse.from_toml` reads back to this scenario.

        Parameters
        ----------
        header:
            Lines written first, as TOML comments (``""``: a bare ``#``).
        """
        return dumps(self.to_dict(), header)

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with some fields replaced (:func:`dataclasses.replace`).

        Parameters
        ----------
        **changes:
            New values of fields, by name.
        """
        return dataclasses.replace(self, **changes)


def default_timing(path_kind: str) -> str:
    """The timing law a path of kind ``path_kind`` gets when ``timing.kind`` is left out."""
    return "paper" if path_kind == "circle" else "rest-to-rest"


def check_timing_keys(keys: Iterable[str], kind: str | None, path_kind: str,
                      label: Callable[[str], str] = str) -> None:
    """Raise if a key in ``keys`` belongs to another timing law than the one chosen.

    The law is ``kind``, or :func:`default_timing` of ``path_kind`` when ``kind`` is
    ``None``. ``label`` maps a key (``"timing.ramp_time"``) to the name the message
    uses (``"--ramp-time"`` for a value given on the command line).
    """
    law = kind or default_timing(path_kind)
    for key in keys:
        if key in TIMING_KINDS[law] or key not in TIMING_ROLES:
            continue
        where = f", the default on a {path_kind} path" if kind is None else ""
        own = [label(f"timing.{k}") for k in TIMING_KINDS[law] if k != "s_start"]
        setting = label("timing.kind")
        owners = [k for k, keys_of in TIMING_KINDS.items() if key in keys_of]
        choose = " or ".join(f"{setting} {k}" if setting.startswith("-")
                             else f'{setting} = "{k}"' for k in owners)
        raise ConfigError(f"{label(f'timing.{key}')} does not apply to the {law} timing "
                          f"law{where}: it sets {TIMING_ROLES[key]}; use "
                          f"{' or '.join(own)}, or choose {choose}")


def timing_keys(kind: str | None) -> tuple[str, ...]:
    """Keys of timing kind ``kind``; for ``None`` (chosen later) those of every kind."""
    if kind is None:
        return tuple(dict.fromkeys(k for keys in TIMING_KINDS.values() for k in keys))
    return TIMING_KINDS[kind]
