"""Named scenarios shared by the tests."""

from __future__ import annotations

import importlib.util
import math
import sys
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np

import tsctl
from tsctl.paths import Circle, CustomPath, PointToPoint, Spline
from tsctl.timing import ConstantSpeed, CustomTiming, PaperTiming, RestToRest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
PAPER_GAINS = tsctl.TrackingGains()
"""K_p = 70, K_v = 3.5 (41)-(42): the paper's experiment, not the robot's default gains."""


def load_script(name: str) -> ModuleType:
    """``scripts/<name>.py`` imported as the module ``name``.

    Registered in ``sys.modules``, where dataclasses look their module up by name.
    """
    if str(SCRIPTS) not in sys.path:  # as when run: their own folder first (doc_block)
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@cache
def robot(name: str) -> tsctl.Robot:
    """A robot loaded once per test session."""
    return tsctl.load_robot(name)


def paper_reference() -> tsctl.Reference:
    """The paper's circle (section 5.2.1) with timing law (39)."""
    return tsctl.Reference(Circle(), PaperTiming())


def circle_for(r: tsctl.Robot, joints: tuple[int, int], radius: float = 0.3,
               speed: float = 2.0) -> tsctl.Reference:
    """A circle in two joints around the robot's initial configuration, starting on it."""
    return tsctl.Reference(Circle(center=r.q_initial, radius=radius, speed=speed,
                                  joints=joints), PaperTiming())


def paths(dim: int = 3) -> dict[str, tsctl.paths.Path]:
    """One path of every kind, of dimension ``dim``."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=dim), rng.normal(size=dim)
    return {
        "circle": Circle(center=rng.normal(size=dim), radius=0.7, speed=3.0, joints=(0, 2)),
        "point-to-point": PointToPoint(a, b, 1.0, 2.5),
        "spline": Spline(rng.normal(size=(5, dim)), 0.5, 3.0),
        "custom": CustomPath(lambda s: np.sin(s * a) + b * s,
                             lambda s: a * np.cos(s * a) + b,
                             lambda s: -a * a * np.sin(s * a), 1.0, 3.0),
    }


def timing_laws() -> dict[str, tsctl.timing.TimingLaw]:
    """One timing law of every kind."""
    return {
        "paper": PaperTiming(),
        "paper-general": PaperTiming(s_start=0.5, ramp_time=0.7, speed=1.8),
        "constant": ConstantSpeed(0.8, 1.0, 3.0),
        "rest-to-rest": RestToRest(1.0, 2.5, 1.5),
        "custom": CustomTiming(lambda t: 1.0 + t + 0.1 * np.sin(t), lambda t: 1 + 0.1 * np.cos(t),
                               lambda t: -0.1 * np.sin(t), t_end=4.0),
    }


def hand_made_result(finite: bool) -> tsctl.Result:
    """Ten steps at 10 Hz of a 2-joint run whose every array is chosen by hand."""
    t = np.arange(10) / 10.0
    q = np.column_stack([np.linspace(0.0, 0.9, 10), np.zeros(10)])
    q_ref = q + np.column_stack([np.full(10, 0.3), np.full(10, 0.4)])  # |e| = 0.5
    q_ref[9] = q[9] + (0.6, 0.8)  # the last step |e| = 1.0
    v = np.column_stack([np.full(10, 1.0), np.array([0, 0, 0, 0, 0, -3.0, 0, 0, 0, 0])])
    u = np.tile([1.0, -0.5], (10, 1))
    u[2] = (3.0, 1.0)  # joint 0 saturated (limit 2)
    u[4] = (2.5, -1.5)  # both saturated (limits 2, 1)
    u[7] = (1.0, 1.2)  # joint 1 saturated
    saturated = np.abs(u) > np.array([2.0, 1.0])
    sigma = 1.0 + np.array([0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2, 1.4, 1.5])
    sigma_dot = np.array([0.0, 1.0, 2.0, -1.0, 2.0, 2.0, 1.0, 2.0, 2.0, 1.0])
    crossed = np.zeros(10, bool)
    crossed[[3, 4]] = True
    conflict = np.zeros(10, bool)
    conflict[5] = True
    rate_limited = np.zeros((10, 2), bool)
    rate_limited[1, 0] = rate_limited[6] = True  # two steps, one with both joints
    zeros = np.zeros(10)
    return tsctl.Result(
        t=t, q=q, v=v, q_ref=q_ref, v_ref=np.zeros((10, 2)), u=u,
        u_applied=np.clip(u, [-2.0, -1.0], [2.0, 1.0]), saturated=saturated, sigma=sigma,
        sigma_dot=sigma_dot, c=np.linspace(1.0, 0.7, 10), c_dot=zeros, c_ddot=zeros,
        c_ddot_min=zeros, c_ddot_max=zeros, r=zeros, crossed=crossed, conflict=conflict,
        rate_limited=rate_limited,
        command_limit=(2.0, 1.0), velocity_limit=(2.0, math.inf),
        position_limits=((-1.0, -0.2), (0.8, 1.0)), rate=10.0, s_start=1.0,
        s_end=2.15 if finite else math.inf, s_nominal_final=3.0, nominal_time=0.4 if finite
        else math.inf, finished=finite, optimum_mean_speed=math.nan if finite else 4.0,
        optimum_time=0.35 if finite else math.nan)
