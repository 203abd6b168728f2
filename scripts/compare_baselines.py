"""Classical, online time-scaling, TOPP-RA-planned-plus-tracked and look-ahead, on one plant.

For one task (robot, path, timing law, model error) this runs the four controllers
against the same true plant with the same limits and prints one table:

* tracking RMS and max of ||q_d(sigma) - q|| over the whole run [rad];
* fraction of steps with some joint saturated, max |u| / u_max, max |q̇_i| / v_max,i;
* traversal time: one lap in steady state (periodic path, from the mean sigma_dot over
  the last 3 s) or the time sigma reaches s_f (finite path); for a finite path also the
  arm's arrival, from when ||q - q_d(s_f)|| stays below 0.05 rad (static friction may
  hold the arm a little off the goal);
* progress ratio: mean sigma_dot over the optimal mean s_dot, i.e. optimal lap (or
  traversal) time over the controller's. The optimum is TOPP-RA with the TRUE plant's model
  and limits (margin 1), torque and joint speed limits;
* computation time per control step, and the planner's own time (not deterministic:
  printed in a separate table, kept out of ``--check``);
* a run whose plant diverges (a joint past the simulator's speed bound) is a row that
  says when, with no metrics.

Every controller that can keeps the robot's URDF velocity limits (``velocity_limit``:
time-scaling, TOPP-RA, look-ahead), as ``tsctl run`` does by default; the classical
controller cannot (no time scaling).

It writes one figure per case overlaying the four joint-space paths, and with
``--write-docs`` replaces the tables in docs/baselines.md between their markers.
``--check`` fails if the docs table differs from what the script produces.

    python scripts/compare_baselines.py --case paper-20
    python scripts/compare_baselines.py --all --write-docs
    python scripts/compare_baselines.py --all --check
    python scripts/compare_baselines.py --robot panda --path circle --joints 0 2 \
        --radius 0.4 --speed 12 --payload 3
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import tsctl
from tsctl.control import TrackingGains
from tsctl.control.toppra_tracking import ToppraTracking
from tsctl.exceptions import SimulationDiverged
from tsctl.paths import Circle, PointToPoint
from tsctl.planning import plan_toppra
from tsctl.timing import PaperTiming, RestToRest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "baselines.md"
FIGURES = ROOT / "docs" / "figures"
CONTROLLERS = {"classical": tsctl.ComputedTorque, "time-scaling": tsctl.TimeScalingController,
               "toppra": ToppraTracking, "lookahead": tsctl.LookaheadController}
ARRIVAL_TOL = 5e-2  # [rad] distance to the goal that counts as arrived
STEADY = 3.0  # [s] window of the steady-state speed on a periodic path
MARKS = {"table": ("<!-- baselines:table:begin -->", "<!-- baselines:table:end -->"),
         "timing": ("<!-- baselines:timing:begin -->", "<!-- baselines:timing:end -->")}


@dataclass(frozen=True)
class Case:
    """One comparison task: robot, path, timing law, model error and run length."""

    name: str
    robot: str
    path: str  # "circle" or "p2p"
    error: tsctl.ModelError
    duration: float = 10.0
    joints: tuple[int, int] = (0, 1)
    radius: float = 1.0
    speed: float = 7.5
    start: tuple[float, ...] = (-1.0, 0.5)
    goal: tuple[float, ...] = (1.5, -1.0)
    move_time: float = 0.6
    kp: float = 70.0  # [1/s²] (41)
    kv: float = 3.5  # [1/s] (42)

    def build(self, robot: tsctl.Robot) -> tsctl.Reference:
        """Build the task's reference for ``robot`` (circle centred at q_initial if n > 2)."""
        if self.path == "circle":
            center = robot.q_initial if robot.dof > 2 else np.zeros(robot.dof)
            path = Circle(center=center, radius=self.radius, speed=self.speed,
                          joints=self.joints)
            return tsctl.Reference(path, PaperTiming())
        start = np.array(robot.q_initial, dtype=float)
        goal = start.copy()
        start[list(self.joints)] = self.start
        goal[list(self.joints)] = self.goal
        return tsctl.Reference(PointToPoint(start, goal), RestToRest(1.0, 2.0, self.move_time))


CASES = {c.name: c for c in (
    Case("paper-0", "citedi_2dof", "circle", tsctl.ModelError()),
    Case("paper-20", "citedi_2dof", "circle", tsctl.ModelError(mass_scale=1.2)),
    Case("paper-p2p-20", "citedi_2dof", "p2p", tsctl.ModelError(mass_scale=1.2), duration=3.0),
    Case("panda-payload", "panda", "circle", tsctl.ModelError(payload_mass=3.0),
         joints=(0, 2), radius=0.4, speed=12.0, kp=400.0, kv=40.0),
)}


@dataclass(frozen=True)
class Row:
    """One controller's numbers in the table."""

    controller: str
    rms: float
    max: float
    saturated: float
    max_u: float
    max_v: float
    time: float | None
    arrival: float | None
    ratio: float | None
    step_us: float
    planning_ms: float | None
    diverged: str | None = None  # why the run stopped (the plant diverged), else None


def _timed(controller: tsctl.control.Controller) -> list[float]:
    """Wrap ``controller.step_into`` (what ``simulate`` calls) to time each call [s].

    The median is reported: the first call of a process also loads (or compiles) the
    step's numba kernel, which is no part of a step's cost.
    """
    acc: list[float] = []
    inner = controller.step_into

    def step_into(t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray, q_ref: np.ndarray,
                  v_ref: np.ndarray) -> None:
        start = time.perf_counter()
        inner(t, q, v, u, q_ref, v_ref)
        acc.append(time.perf_counter() - start)

    controller.step_into = step_into  # type: ignore[method-assign]
    return acc


def _arrival(res: tsctl.Result, goal: np.ndarray) -> float | None:
    far = np.flatnonzero(np.linalg.norm(res.q - goal, axis=1) > ARRIVAL_TOL)
    if far.size and far[-1] == res.t.size - 1:
        return None
    return float(res.t[far[-1] + 1]) if far.size else 0.0


def run_case(case: Case, margin: float = 0.9) -> tuple[list[Row], dict, dict]:
    """Run the four controllers and the optimum; return rows, optimum, results."""
    robot = tsctl.load_robot(case.robot)
    plant = tsctl.make_plant(robot, case.error)
    reference = case.build(robot)
    path = reference.path
    s0 = reference.timing.s_start
    s_end = None if path.periodic else reference.s_end
    best = plan_toppra(plant, path, s0, s_end, margin=1.0,  # the yardstick: true model
                       velocity_limit=True)
    period = best.timing.period if path.periodic else None
    optimum = {"mean_speed": best.mean_speed,
               "time": period / best.mean_speed if period else best.duration}
    goal = None if path.periodic else path.evaluate(reference.s_end)[0]
    rows, results = [], {}
    for name, cls in CONTROLLERS.items():
        kwargs = {"margin": margin} if cls is ToppraTracking else {}
        if cls is not tsctl.ComputedTorque:  # the robot's joint speed limits, kept
            kwargs["velocity_limit"] = robot.velocity_limit
        ctl = cls(robot, reference, gains=TrackingGains(case.kp, case.kv), **kwargs)
        acc = _timed(ctl)
        try:
            res = tsctl.simulate(ctl, plant, duration=case.duration)
        except SimulationDiverged as error:  # a row of its own: the baseline did not hold
            nan = float("nan")
            rows.append(Row(name, nan, nan, nan, nan, nan, None, None, None,
                            1e6 * float(np.median(acc)),
                            1e3 * ctl.planning_time if isinstance(ctl, ToppraTracking) else None,
                            diverged=f"diverged at {error.time:.3f} s"))
            continue
        whole = res.metrics()
        arrival = None
        if path.periodic:
            speed = res.metrics(last=STEADY).mean_sigma_dot
            traversal, ratio = period / speed, speed / best.mean_speed
        else:
            traversal, arrival = whole.finish_time, _arrival(res, goal)
            ratio = best.duration / traversal if traversal else None
        limit = np.asarray(res.command_limit)
        rows.append(Row(
            controller=name, rms=whole.rms_error, max=whole.max_error,
            saturated=float(res.saturated.any(axis=1).mean()),
            max_u=float(np.max(np.abs(res.u).max(axis=0) / limit)),
            max_v=whole.max_velocity_ratio,
            time=traversal, arrival=arrival, ratio=ratio, step_us=1e6 * float(np.median(acc)),
            planning_ms=1e3 * ctl.planning_time if isinstance(ctl, ToppraTracking) else None))
        results[name] = res
    optimum["planning_ms"] = 1e3 * best.planning_time
    return rows, optimum, {"results": results, "reference": reference, "robot": robot}


def _num(x: float | None, fmt: str) -> str:
    return "—" if x is None else format(x, fmt)


def table(blocks: list[tuple[Case, list[Row], dict]]) -> str:
    """Format the deterministic table in Markdown."""
    lines = ["| case | controller | RMS e [rad] | max e [rad] | saturated [%] | "
             "max \\|u\\|/u_max | max \\|q̇\\|/v_max | lap or traversal [s] | arrival [s] | "
             "progress ratio |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for case, rows, optimum in blocks:
        for r in rows:
            if r.diverged:  # the plant left its speed bound: no metrics
                lines.append(f"| {case.name} | {r.controller} | {r.diverged} | — | — | — | "
                             "— | — | — | — |")
                continue
            lines.append(f"| {case.name} | {r.controller} | {r.rms:.4f} | {r.max:.4f} | "
                         f"{100 * r.saturated:.1f} | {r.max_u:.2f} | {r.max_v:.2f} | "
                         f"{_num(r.time, '.3f')} | "
                         f"{_num(r.arrival, '.3f')} | {_num(r.ratio, '.3f')} |")
        lines.append(f"| {case.name} | *optimum (true model)* | — | — | — | 1.00 | — | "
                     f"{optimum['time']:.3f} | — | 1.000 |")
    return "\n".join(lines)


def timing_table(blocks: list[tuple[Case, list[Row], dict]]) -> str:
    """Format the computation times (machine-dependent) in Markdown."""
    lines = ["| case | controller | per control step [µs] | planning [ms] |",
             "|---|---|---:|---:|"]
    for case, rows, optimum in blocks:
        for r in rows:
            lines.append(f"| {case.name} | {r.controller} | {r.step_us:.0f} | "
                         f"{_num(r.planning_ms, '.0f')} |")
        lines.append(f"| {case.name} | *optimum (true model)* | — | "
                     f"{optimum['planning_ms']:.0f} |")
    return "\n".join(lines)


def figure(case: Case, run: dict, folder: Path) -> Path:
    """Joint-space paths of the four controllers over the desired path; returns the file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    i, j = case.joints
    ref, robot = run["reference"], run["robot"]
    s = np.linspace(ref.timing.s_start, ref.timing.s_start + 2 * np.pi / case.speed
                    if ref.path.periodic else ref.s_end, 400)
    qd = ref.path.positions(s)
    fig, ax = plt.subplots(figsize=(5.2, 5.0))
    ax.plot(qd[:, i], qd[:, j], "k--", lw=1.2, label="desired path $q_d(s)$")
    for name, color in zip(CONTROLLERS, ("C3", "C0", "C2", "C1"), strict=True):
        res = run["results"].get(name)
        if res is not None:  # a diverged run has no result
            ax.plot(res.q[:, i], res.q[:, j], color=color, lw=0.9, label=name)
    ax.set_xlabel(f"{robot.joint_names[i]} [rad]")
    ax.set_ylabel(f"{robot.joint_names[j]} [rad]")
    ax.set_title(f"{case.name}: joint-space paths")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"baselines_{case.name}.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _replace(text: str, key: str, body: str) -> str:
    begin, end = MARKS[key]
    if begin not in text or end not in text:
        raise SystemExit(f"{DOCS} lacks the markers {begin} ... {end}")
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + body + "\n" + end + rest.split(end, 1)[1]


def _block(text: str, key: str) -> str:
    begin, end = MARKS[key]
    return text.split(begin, 1)[1].split(end, 1)[0].strip() if begin in text else ""


def _custom(args: argparse.Namespace) -> Case:
    error = tsctl.ModelError(mass_scale=args.mass_scale, payload_mass=args.payload)
    extra = {} if args.path == "circle" else {"start": tuple(args.start),
                                              "goal": tuple(args.goal)}
    return Case("custom", args.robot, args.path, error, duration=args.duration,
                joints=tuple(args.joints), radius=args.radius, speed=args.speed,
                move_time=args.move_time, kp=args.kp, kv=args.kv, **extra)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", action="append", choices=sorted(CASES), default=[])
    parser.add_argument("--all", action="store_true", help="every preset case")
    parser.add_argument("--robot", help="custom task: robot name or URDF")
    parser.add_argument("--path", choices=("circle", "p2p"), default="circle")
    parser.add_argument("--joints", type=int, nargs=2, default=(0, 1))
    parser.add_argument("--radius", type=float, default=1.0)
    parser.add_argument("--speed", type=float, default=7.5, help="circle v0 [rad]")
    parser.add_argument("--start", type=float, nargs=2, default=(-1.0, 0.5))
    parser.add_argument("--goal", type=float, nargs=2, default=(1.5, -1.0))
    parser.add_argument("--move-time", type=float, default=0.6, help="p2p nominal [s]")
    parser.add_argument("--mass-scale", type=float, default=1.0)
    parser.add_argument("--payload", type=float, default=0.0, help="unknown mass [kg]")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--kp", type=float, default=70.0, help="K_p [1/s²] (41)")
    parser.add_argument("--kv", type=float, default=3.5, help="K_v [1/s] (42)")
    parser.add_argument("--margin", type=float, default=0.9, help="TOPP-RA limit fraction")
    parser.add_argument("--figures", type=Path, default=FIGURES)
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument("--write-docs", action="store_true")
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args(argv)
    cases = list(CASES.values()) if args.all else [CASES[c] for c in args.case]
    if args.robot:
        cases.append(_custom(args))
    if not cases:
        parser.error("give --case, --all or --robot")
    blocks = []
    for case in cases:
        rows, optimum, run = run_case(case, args.margin)
        blocks.append((case, rows, optimum))
        if not (args.check or args.no_figures):
            print(f"wrote {figure(case, run, args.figures)}", file=sys.stderr)
    text, timing = table(blocks), timing_table(blocks)
    print(text + "\n\n" + timing)
    if args.check:
        if args.margin != 0.9 or args.robot:
            parser.error("--check compares the preset cases with the default margin")
        if _block(DOCS.read_text(), "table") != text:
            print(f"{DOCS.relative_to(ROOT)} differs from a fresh run: first check that the "
                  "difference is intended (a change of the code you meant); one you did not "
                  "mean is a bug to fix, not a doc to regenerate with --all --write-docs",
                  file=sys.stderr)
            return 1
        return 0
    if args.write_docs:
        if args.margin != 0.9 or args.robot:
            parser.error("--write-docs writes the preset cases with the default margin")
        DOCS.write_text(_replace(_replace(DOCS.read_text(), "table", text), "timing", timing))
    return 0


if __name__ == "__main__":
    sys.exit(main())
