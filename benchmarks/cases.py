"""What the benchmarks run: the robots, their circles and plants, and the repeat counts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tsctl import simulate
from tsctl.control import Controller
from tsctl.model_error import ModelError, make_plant
from tsctl.paths import Circle
from tsctl.reference import Reference
from tsctl.robot import Robot, load_robot
from tsctl.timing import PaperTiming


@dataclass(frozen=True)
class BenchRobot:
    """A robot of the benchmark and the circle it tracks.

    Attributes
    ----------
    label:
        Name in the report.
    spec:
        Argument of :func:`tsctl.load_robot`.
    joints:
        Controlled joints (``None``: the preset's).
    circle_joints:
        Indices of the two joints that trace the circle.
    """

    label: str
    spec: str
    joints: tuple[str, ...] | None
    circle_joints: tuple[int, int]

ROBOTS: tuple[BenchRobot, ...] = (
    BenchRobot("citedi_2dof", "citedi_2dof", None, (0, 1)),
    BenchRobot("ur5", "ur5", None, (1, 3)),
    BenchRobot("panda", "panda", None, (1, 3)),
)
"""The robots of part 1: the paper's arm, UR5 and Panda."""

LONG_CHAINS: tuple[BenchRobot, ...] = (
    BenchRobot("tiago_arm_8dof", "tiago_no_hand",
               ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8)), (2, 4)),
)
"""Longer serial chains from example-robot-data, for the scaling with the joint count."""

TARGET_STEP_NS = 15_000  # [ns] Panda time-scaling step, median
TARGET_STEP_FLOOR_RATIO = 6.0  # Panda time-scaling step / (RNEA + CRBA)
TARGET_REAL_TIME_FACTOR = 50.0  # 10-s Panda closed-loop run
TARGET_SCENARIO_REAL_TIME_FACTOR = 100.0  # every shipped scenario's closed loop
TARGET_SWEEP_WALL_S = 90.0  # [s] a 1,000-run paper sweep of 10-s runs on this machine
TARGET_PARALLEL_EFFICIENCY = 0.8  # sweep rate on 2 workers / (2 x rate on 1)
ROOT = Path(__file__).resolve().parents[1]
"""The source checkout the benchmarks run from."""
SCENARIOS = ROOT / "docs" / "scenarios"
"""The shipped scenario files (``docs/scenarios/*.toml``) of the closed-loop benchmark."""


@dataclass(frozen=True)
class Settings:
    """Repetition counts of a benchmark run.

    Attributes
    ----------
    number:
        Calls per sample (the sample is their mean).
    repeat:
        Samples per figure.
    run_repeat:
        Whole closed-loop runs per figure.
    duration:
        Length of the timed closed-loop run [s].
    durations:
        Lengths of the runs of the duration-scaling table [s].
    """

    number: int = 2000
    repeat: int = 15
    run_repeat: int = 5
    duration: float = 10.0
    durations: tuple[float, ...] = (1.0, 2.5, 5.0, 10.0)


FULL = Settings()
QUICK = Settings(number=20, repeat=3, run_repeat=1, duration=0.05, durations=(0.02, 0.04))
VIABLE_POINTS = 500  # grid points of the viable-set benchmark (Panda)


def load(bench: BenchRobot, **options: Any) -> tuple[Robot, Reference, Robot]:
    """The estimate, its circle reference and the true plant (masses +20 %).

    ``options``: more keyword arguments of :func:`tsctl.load_robot`.
    """
    if bench.joints:
        options["joints"] = bench.joints
    robot = load_robot(bench.spec, **options)
    path = Circle(center=robot.q_initial, radius=0.3, speed=2.0, joints=bench.circle_joints)
    if bench.spec == "citedi_2dof":  # the paper's scenario, section 5.2.1
        path = Circle()
    reference = Reference(path, PaperTiming())
    return robot, reference, make_plant(robot, ModelError(mass_scale=1.2))

def replay(make: Callable[[], Controller], plant: Robot, steps: int
            ) -> tuple[list[float], list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Times, states and commands of a closed-loop run, to replay in the benchmarks."""
    rate = make().rate
    result = simulate(make(), plant, duration=max(steps, 1) / rate)
    return (list(result.t), list(result.q), list(result.v), list(result.u))
