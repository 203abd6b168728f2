"""A plant tsctl did not build: franky-sim's FR3 MJCF as the true plant, its URDF as the estimate.

The estimate is franky-sim's ``fr3.urdf`` (franka_description; fingers locked at 0), the
plant its ``fr3.xml`` (MuJoCo Menagerie's FR3 and Panda hand) integrated by MuJoCo
(``[model_error] plant_mjcf``, :mod:`tsctl.simulation.mujoco_engine`). The MJCF carries
what the URDF does not: armature 0.195 / 0.074 kg·m², damping 0.21 N·m·s/rad and
frictionloss 0.25-1.14 N·m. To show what each costs, the plant is built up from the
estimate's own URDF compiled by MuJoCo (``--plant-engine mujoco``) through the MJCF
without them, then with each added, and last the MJCF as written against an estimate
told the MJCF's armature (``[robot] armature``). Every row runs ``classical``,
``time-scaling`` and ``lookahead`` with the defaults, without and with ``--adapt``, on

- the default (torque-limited) circle of the FR3 around franky-sim's home posture, 10 s;
- the default point-to-point move on the circle's two joints (rest-to-rest, 2 s).

The gains are the estimate's own defaults (:meth:`tsctl.control.TrackingGains.for_robot`).

It prints the generated Markdown block of ``docs/results.md``; ``--write-docs``
rewrites it in place, ``--check`` runs everything, writes nothing and exits 1 with a
diff if the committed block differs from a fresh run. Needs ``tsctl[mujoco]`` and
``franky-sim`` (both in the test extra).

    python scripts/reproduce_plants.py --write-docs
    python scripts/reproduce_plants.py --check
"""

from __future__ import annotations

import argparse
import difflib
import logging
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from doc_block import current_block, splice

from tsctl import ModelError
from tsctl.exceptions import PositionLimitWarning, SimulationDiverged
from tsctl.result import Result
from tsctl.scenario import Scenario
from tsctl.scenario.defaults import resolve
from tsctl.scenario.run import load_estimate, run_scenario
from tsctl.scenario.spec import PathSpec, RobotSpec, TimingSpec

ROOT = Path(__file__).resolve().parents[1]
DOC_PATH = ROOT / "docs" / "results.md"
BEGIN, END = "<!-- BEGIN plants-table -->", "<!-- END plants-table -->"
JOINTS = tuple(f"fr3_joint{i}" for i in range(1, 8))
HOME = (0.0, 0.0, 0.0, -2.356, 0.0, 1.571, 0.785)  # [rad] franky-sim's keyframe 'home'
CONTROLLERS = ("classical", "time-scaling", "lookahead")
CIRCLE_SETTLE = 3.0  # [s] saturated steps are counted after this time on the circle
START_UP = 0.25  # [s] of the move: saturated steps are counted after it
MJCF_ARMATURE = (0.195,) * 4 + (0.074,) * 3  # [kg·m²] fr3.xml's joint armature
MJCF_DAMPING = 0.21  # [N·m·s/rad] fr3.xml's joint damping
MJCF_FRICTIONLOSS = (1.137,) * 4 + (0.763, 0.44, 0.248)  # [N·m] fr3.xml's frictionloss


ALL = ("armature", "damping", "frictionloss")


@dataclass(frozen=True)
class Plant:
    """One row's plant: what of the MJCF it keeps, or the estimate's own URDF.

    ``keep``: the MJCF joint attributes kept (the others zeroed on the arm's joints);
    ``None``: the estimate's own URDF, integrated by ``engine``. ``told``: what of the
    MJCF the estimate is given, ``armature`` through ``[robot] armature``, ``friction``
    (viscous = damping, Coulomb = frictionloss) through a sidecar.
    """

    label: str
    keep: tuple[str, ...] | None
    engine: str = "mujoco"
    told: tuple[str, ...] = ()


PLANTS = (
    Plant("fr3.urdf, Pinocchio (the estimate itself)", None, engine="pinocchio"),
    Plant("fr3.urdf in MuJoCo", None),
    Plant("fr3.xml without armature, damping, frictionloss", ()),
    Plant("fr3.xml with armature", ("armature",)),
    Plant("fr3.xml with armature, damping", ("armature", "damping")),
    Plant("fr3.xml as written", ALL),
    Plant("fr3.xml as written, estimate told its armature", ALL, told=("armature",)),
    Plant("fr3.xml as written, estimate told its armature and friction", ALL,
          told=("armature", "friction")),
)


def fr3_files() -> tuple[Path, Path]:
    """franky-sim's FR3 URDF and MJCF."""
    import franky_sim

    assets = Path(franky_sim.__file__).parent / "assets"
    return assets / "fr3.urdf", assets / "fr3.xml"


def mjcf_variant(source: Path, keep: tuple[str, ...], folder: Path) -> Path:
    """``source`` with the arm joints' armature, damping, frictionloss zeroed unless kept."""
    from tsctl.simulation.mujoco_engine.spec import mjcf_spec

    spec = mjcf_spec(source)
    for joint in spec.joints:
        if joint.name.startswith("fr3_joint"):
            for attribute in ("armature", "damping", "frictionloss"):
                if attribute not in keep:
                    setattr(joint, attribute, [0.0, 0.0, 0.0] if attribute == "damping"
                            else 0.0)
    path = folder / f"fr3_{'_'.join(keep) or 'bare'}.xml"
    path.write_text(spec.to_xml())
    return path


def told_friction(urdf: Path, folder: Path) -> Path:
    """A copy of ``urdf`` in ``folder`` with a sidecar of the MJCF's damping and friction."""
    copy = folder / "fr3_told.urdf"
    copy.write_text(urdf.read_text())
    lines = [f"[joints.{joint}]\nviscous = {MJCF_DAMPING}\ncoulomb_positive = {loss}\n"
             for joint, loss in zip(JOINTS, MJCF_FRICTIONLOSS, strict=True)]
    copy.with_name("fr3_told.tsctl.toml").write_text("\n".join(lines))
    return copy


def scenarios(plant: Plant, folder: Path) -> dict[str, Scenario]:
    """The circle and the move of ``plant``'s row, without ``--adapt``."""
    urdf, xml = fr3_files()
    armature = (tuple(zip(JOINTS, MJCF_ARMATURE, strict=True)) if "armature" in plant.told
                else None)
    if "friction" in plant.told:
        urdf = told_friction(urdf, folder)
    robot = RobotSpec(str(urdf), joints=JOINTS, armature=armature)
    if plant.keep is None:
        error = ModelError(plant_engine=plant.engine)
    else:
        error = ModelError(plant_mjcf=str(mjcf_variant(xml, plant.keep, folder)))
    circle = Scenario(name="fr3-circle", robot=robot, model_error=error,
                      path=PathSpec("circle", center=HOME), timing=TimingSpec("paper"),
                      controllers=CONTROLLERS, duration=10.0)
    resolved = resolve(circle, load_estimate(circle))
    i, j = (JOINTS.index(name) for name in resolved.path.joints or ())
    radius = float(resolved.path.radius or 0.0)
    start, goal = np.array(HOME), np.array(HOME)
    start[[i, j]] -= radius
    goal[[i, j]] += radius
    move = circle.replace(name="fr3-move", path=PathSpec(
        "point-to-point", start=tuple(start), goal=tuple(goal)), timing=TimingSpec(),
        duration=9.0)
    return {"circle": circle, "move": move}


def saturated_after(result: Result, time: float) -> int:
    """Steps at or after ``time`` [s] in which any joint saturated."""
    return int(np.count_nonzero(result.saturated[result.t >= time].any(axis=1)))


def cells(task: str, result: Result | None, scenario: Scenario) -> str:
    """The table cells of one run: saturated steps and RMS error, or the goal error."""
    if result is None:
        return "diverged | —"
    if task == "circle":
        rms = result.metrics(scenario.metrics_window).rms_error
        return f"{saturated_after(result, CIRCLE_SETTLE)} | {rms:.4f}"
    goal = np.asarray(scenario.path.goal)
    return (f"{saturated_after(result, START_UP)} | "
            f"{np.abs(result.q[-1] - goal).max():.1e}")


def run_row(plant: Plant, folder: Path) -> list[str]:
    """The table lines of one plant: a line per controller and adaptation."""
    lines = []
    runs: dict[tuple[str, bool], dict[str, Result]] = {}
    tasks = scenarios(plant, folder)
    for task, scenario in tasks.items():
        for adapt in (False, True):
            try:
                runs[task, adapt] = run_scenario(scenario.replace(adapt=adapt), figures=False)
            except SimulationDiverged:  # every controller failed
                runs[task, adapt] = {}
    for adapt in (False, True):
        for name in CONTROLLERS:
            label = name + (" --adapt" if adapt else "")
            row = [cells(task, runs[task, adapt].get(name), tasks[task]) for task in tasks]
            lines.append(f"| {plant.label} | {label} | {' | '.join(row)} |")
    return lines


def render_block(lines: list[str]) -> str:
    """The generated block of ``docs/results.md``."""
    head = ["| plant | controller | circle: saturated steps | circle: RMS e [rad] "
            "| move: saturated steps | move: goal error [rad] |",
            "|---|---|---:|---:|---:|---:|"]
    return "\n".join([
        BEGIN,
        "<!-- Generated by scripts/reproduce_plants.py --write-docs; do not edit. -->",
        "",
        "Table 8. franky-sim's FR3: the MJCF (`fr3.xml`) as the plant, its URDF (`fr3.urdf`,"
        " fingers locked) as the estimate, MuJoCo integrating (the first row: Pinocchio);"
        " every controller with its defaults, the gains the estimate's own "
        "(TrackingGains.for_robot). Circle: the default circle around the home posture, "
        f"10 s; saturated steps (any joint) at t ≥ {CIRCLE_SETTLE:g} s and RMS ‖e‖ over the "
        "last 3 s. "
        "Move: the default point-to-point move on the circle's two joints (rest-to-rest, "
        f"2 s); saturated steps at t ≥ {START_UP:g} s and the largest joint error at the "
        "goal when the run ends. diverged: the run stopped (a joint beyond 10x its speed "
        "limit).",
        "",
        *head, *lines, "", END])


def main(argv: list[str] | None = None) -> int:
    """Run every row; print, write or ``--check`` the block."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-docs", action="store_true", help="rewrite the block")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 with a diff if the block is stale")
    args = parser.parse_args(argv)
    logging.getLogger("tsctl").setLevel(logging.CRITICAL)  # a diverged run is a table cell
    warnings.simplefilter("ignore", PositionLimitWarning)  # the MJCF's ranges are tighter
    with tempfile.TemporaryDirectory() as folder:
        lines = [line for plant in PLANTS for line in run_row(plant, Path(folder))]
    block = render_block(lines)
    doc = DOC_PATH.read_text(encoding="utf-8")
    if args.check:
        old = current_block(doc, BEGIN, END)
        if old != block:
            sys.stdout.writelines(difflib.unified_diff(
                old.splitlines(True), block.splitlines(True), "docs/results.md", "fresh"))
            return 1
        print("docs/results.md: the plants table is up to date")
        return 0
    print(block)
    if args.write_docs:
        DOC_PATH.write_text(splice(doc, block, BEGIN, END, DOC_PATH), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

