"""Online identification (``--adapt``): the look-ahead controller learning its plant.

Runs ``lookahead`` with and without ``--adapt`` (:meth:`tsctl.control.Controller.adapt`,
:mod:`tsctl.identification`) on the paper's circle against plants whose masses and
inertias are the estimate's times 1.2, 0.7 and 1.5 (the estimate is not told), the
time-scaling controller with ``--adapt`` on the +20 % plant, the Panda on a
torque-limited circle with an unknown 3 kg payload at the tool, and the +20 % case
with the realistic measurement chain (with the fixed estimate, with the plant's
own model: what the chain leaves to any model, and with ``--adapt``; the last two
also through the state observer, ``--observer``, :mod:`tsctl.estimation`). It
prints the generated Markdown block of ``docs/results.md`` (between its own
markers) and writes ``docs/figures/identification.png``, and the table of
identifiable parameter combinations of every shipped robot in ``docs/method.md``;
``--write-docs`` rewrites both blocks in place, ``--check`` runs everything, writes
nothing and exits 1 with a diff if the committed block differs from a fresh run.

    python scripts/reproduce_identification.py --write-docs
    python scripts/reproduce_identification.py --check
"""

from __future__ import annotations

import argparse
import difflib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from doc_block import current_block, splice

import tsctl
from tsctl.control import CONTROLLERS, Controller
from tsctl.estimation import DEFAULT_BANDWIDTH, ObserverOptions, observed
from tsctl.identification import dynamic_parameters, model_with
from tsctl.paths import Circle
from tsctl.simulation import Sensing, sensing_preset
from tsctl.timing import PaperTiming

ROOT = Path(__file__).resolve().parents[1]
DOC_PATH = ROOT / "docs" / "results.md"
FIGURE = ROOT / "docs" / "figures" / "identification.png"
BEGIN, END = "<!-- BEGIN identification-table -->", "<!-- END identification-table -->"
METHOD_PATH = ROOT / "docs" / "method.md"
ID_BEGIN, ID_END = "<!-- BEGIN identifiability -->", "<!-- END identifiability -->"
DURATION = 10.0  # [s]
WINDOW = 3.0  # [s], error and speed metrics over the last 3 s
IDENTIFIED_BY = 3.0  # [s], time at which the identified M̂ is compared with the plant's
CONFIGURATIONS = 10  # random configurations of the M̂ comparison (seed 0)
SEEDS = 10  # runs of each chaotic row's distribution (Table 6c)
JITTER = 1e-6  # [rad] the encoders' white noise of those runs (their quantum is 3.1e-3)


@dataclass(frozen=True)
class Case:
    """One row: robot, plant error, controller, adaptation, sensing."""

    label: str
    robot: str
    error: tsctl.ModelError
    controller: str = "lookahead"
    adapt: bool = True
    sensing: str | None = None
    settle: float = 3.0  # [s], saturated steps are counted after this time
    told: bool = False  # the controller is given the plant's own model (a reference row)
    observer: bool = False  # the controller reads the chain through the state observer


CASES = (
    Case("paper, +20 %", "citedi_2dof", tsctl.ModelError(mass_scale=1.2), adapt=False,
         settle=2.0),
    Case("paper, +20 %", "citedi_2dof", tsctl.ModelError(mass_scale=1.2), settle=2.0),
    Case("paper, +20 %", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         controller="time-scaling", settle=2.0),
    Case("paper, ×0.7", "citedi_2dof", tsctl.ModelError(mass_scale=0.7), adapt=False),
    Case("paper, ×0.7", "citedi_2dof", tsctl.ModelError(mass_scale=0.7)),
    Case("paper, ×1.5", "citedi_2dof", tsctl.ModelError(mass_scale=1.5), adapt=False),
    Case("paper, ×1.5", "citedi_2dof", tsctl.ModelError(mass_scale=1.5)),
    Case("paper, +20 %, realistic sensing", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         adapt=False, sensing="realistic"),
    Case("paper, +20 %, realistic sensing", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         adapt=False, sensing="realistic", told=True),
    Case("paper, +20 %, realistic sensing", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         sensing="realistic"),
    Case("paper, +20 %, realistic sensing", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         adapt=False, sensing="realistic", told=True, observer=True),
    Case("paper, +20 %, realistic sensing", "citedi_2dof", tsctl.ModelError(mass_scale=1.2),
         sensing="realistic", observer=True),
    Case("Panda, 3 kg payload", "panda", tsctl.ModelError(payload_mass=3.0), adapt=False),
    Case("Panda, 3 kg payload", "panda", tsctl.ModelError(payload_mass=3.0)),
)


def reference(robot: tsctl.Robot) -> tsctl.Reference:
    """The paper's circle on the 2-DOF arm, a torque-limited circle on the Panda.

    The Panda's is in joints 1 and 3 around its initial configuration (radius 0.4 rad,
    v0 = 12), as scripts/compare_baselines.py's panda-payload case.
    """
    if robot.dof == 2:
        return tsctl.Reference(Circle(), PaperTiming())
    return tsctl.Reference(Circle(center=robot.q_initial, radius=0.4, speed=12.0,
                                  joints=(0, 2)), PaperTiming())


def run(case: Case, seed: int = 0) -> tuple[tsctl.Result, tsctl.Robot, tsctl.Robot]:
    """Simulate one case; return the result, the estimate and the plant.

    ``seed`` > 0: the sensing chain's encoders get a white noise of :data:`JITTER` rad of
    that seed (:data:`SEEDS`, the distribution of a chaotic row).
    """
    robot = tsctl.load_robot(case.robot)
    estimate, plant = tsctl.estimate_and_plant(robot, case.error)
    # the paper's gains (41)-(42) on its arm, those of compare_baselines.py's panda-payload
    # case on the Panda: the cases of this table, not the robots' defaults (Table 7)
    gains = tsctl.TrackingGains(kp=400.0, kv=40.0) if robot.dof > 2 else tsctl.TrackingGains()
    model = plant if case.told else estimate
    # the robot's joint speed limits kept, as tsctl run keeps them by default: the Panda's
    # circle reaches them (the paper arm's 20 rad/s are far above its circle)
    limits = {} if case.controller == "classical" else {"velocity_limit": True}
    controller = CONTROLLERS[case.controller](model, reference(robot), gains=gains, **limits)
    if case.adapt:
        controller.adapt()
    sensing = sensing_preset(case.sensing, plant, **(
        {"noise": JITTER, "seed": seed} if seed else {})) if case.sensing else None
    if case.observer:  # across the chain's own delay, default bandwidth
        controller = observed(controller, ObserverOptions(
            delay=int(sensing.delay) if sensing is not None else 0))
    return tsctl.simulate(controller, plant, duration=DURATION, sensing=sensing), estimate, plant


def mass_error(case: Case, result: tsctl.Result, estimate: tsctl.Robot,
               plant: tsctl.Robot) -> float:
    """Max over random configurations of ‖M̂ − M‖₂/‖M‖₂, M̂ the model in use at 3 s."""
    a = result.adaptation
    theta = dynamic_parameters((plant if case.told else estimate).model)
    if a:
        theta = a["theta"][np.flatnonzero(a["t"] <= IDENTIFIED_BY + 1e-9)[-1]]
    model = model_with(estimate.model, theta)
    data, plant_data = model.createData(), plant.model.createData()
    lower, upper = plant.position_limits
    rng = np.random.default_rng(0)
    qs = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi),
                     (CONFIGURATIONS, plant.dof))
    return max(np.linalg.norm(pin.crba(model, data, q) - (M := pin.crba(plant.model, plant_data,
                                                                        q)), 2)
               / np.linalg.norm(M, 2) for q in qs)


def row(case: Case, result: tsctl.Result, estimate: tsctl.Robot, plant: tsctl.Robot) -> str:
    """One Markdown row of the table."""
    m = result.metrics(WINDOW)
    late = int(result.saturated[result.t >= case.settle].any(axis=1).sum())
    margin = f"{result.adaptation['margin'][-1]:.3f}" if result.adaptation else "—"
    name = case.controller + (" --adapt" if case.adapt else "") + (
        " --observer" if case.observer else "") + (" (plant's model)" if case.told else "")
    ratio = f"{m.optimum_ratio:.3f}" if m.optimum_ratio is not None else "—"
    return (f"| {case.label} | {name} | {late} (t ≥ {case.settle:g} s) | "
            f"{100 * result.saturated.any(axis=1).mean():.1f} | {m.rms_error:.4f} | {ratio} | "
            f"{100 * mass_error(case, result, estimate, plant):.2f} | {margin} |")


def spread(values: list[float], digits: int) -> str:
    """``median [min, max]`` with ``digits`` decimals."""
    return (f"{np.median(values):.{digits}f} [{min(values):.{digits}f}, "
            f"{max(values):.{digits}f}]")


def distribution_rows() -> list[str]:
    """Table 6c: the adaptive rows through the realistic chain, over :data:`SEEDS` runs.

    The adaptive closed loop through a quantised chain is chaotic: a last-bit change (a
    BLAS kernel, before tsctl's identifier was compiled) gave another sequence of models
    and an optimum ratio 0.16 apart. Each run adds a white noise of :data:`JITTER` rad
    to the encoders, a thousandth of their quantum.
    """
    lines = []
    for case in CASES:
        if not (case.adapt and case.sensing):
            continue
        results = [run(case, seed)[0] for seed in range(1, SEEDS + 1)]
        m = [r.metrics(WINDOW) for r in results]
        late = [int(r.saturated[r.t >= case.settle].any(axis=1).sum()) for r in results]
        name = case.controller + " --adapt" + (" --observer" if case.observer else "")
        lines.append(f"| {case.label} | {name} | {max(late)} | "
                     f"{spread([x.rms_error for x in m], 4)} | "
                     f"{spread([x.optimum_ratio for x in m], 3)} | "
                     f"{spread([r.adaptation['margin'][-1] for r in results], 3)} |")
    return lines


def render_block(rows: list[str], distribution: list[str]) -> str:
    """The generated block of ``docs/results.md``, markers included."""
    return "\n".join([
        BEGIN,
        "<!-- Generated by scripts/reproduce_identification.py --write-docs; do not edit. -->",
        "",
        f"Table 6. Online identification. {DURATION:g} s runs; RMS ‖e‖ and the optimum ratio "
        f"over the last {WINDOW:g} s; saturated steps (any joint) after the time shown and "
        f"over the whole run; ‖M̂ − M‖/‖M‖ of the model in use at t = {IDENTIFIED_BY:g} s, "
        f"the largest over {CONFIGURATIONS} random configurations; μ the margin in use at "
        "the end. --observer: the controller reads the measurement through the state "
        f"observer of tsctl.estimation ({DEFAULT_BANDWIDTH:g} Hz, across the chain's delay).",
        "",
        "| case | controller | saturated steps | saturated [%] | RMS e [rad] | "
        "optimum ratio | M̂ error [%] | μ |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
        *rows,
        "",
        f"Table 6c. The rows through the realistic chain with --adapt are chaotic (a last-bit "
        f"change gives another sequence of models): their distribution over {SEEDS} runs, each "
        f"with a white noise of {JITTER:g} rad (seeds 1-{SEEDS}) on the encoders, a "
        "thousandth of their quantum; median [min, max].",
        "",
        "| case | controller | saturated steps after 3 s (largest) | RMS e [rad] | "
        "optimum ratio | μ at the end |",
        "|---|---|---:|---:|---:|---:|",
        *distribution,
        "",
        END,
    ])


CHAIN_BEGIN, CHAIN_END = "<!-- BEGIN sensing-error -->", "<!-- END sensing-error -->"
CHAIN_SPEED = 3.0  # [rad per unit of s], v0 of the slow circle: nothing saturates
CHAINS: tuple[tuple[str, dict[str, object] | None], ...] = (
    ("none (the plant's q, q̇)", None),
    ("one period of delay (exact q, raw difference)", {"delay": 1}),
    ("2000-count encoders (raw difference)", {"encoder_counts": 2000.0}),
    ("50 Hz low-pass (exact q)", {"cutoff": 50.0}),
    ("14-bit D/A over ±10 V", {"dac_bits": 14, "dac_range": 10.0}),
    ("encoders and low-pass", {"encoder_counts": 2000.0, "cutoff": 50.0}),
    ("realistic (all of them)", {}),
)
"""The measurement chains of the error breakdown: each element alone, then together."""


def chain_block() -> str:
    """Where the chain's error comes from: each element alone, without and with the observer.

    The paper's arm with its exact model under the classical controller on a slow
    circle (v0 = 3, no step saturates, so every controller computes the same command
    and the speed does not change with the chain), RMS over the last 3 s of 10 s.
    """
    robot = tsctl.load_robot("citedi_2dof")
    ref = tsctl.Reference(Circle(speed=CHAIN_SPEED), PaperTiming())
    lines = [CHAIN_BEGIN,
             "<!-- Generated by scripts/reproduce_identification.py --write-docs; do not edit."
             " -->", "",
             f"Table 6b. What the measurement chain costs, element by element: the paper's "
             f"arm with its exact model, classical controller, circle v0 = {CHAIN_SPEED:g} "
             f"(no step saturates), RMS ‖e‖ over the last {WINDOW:g} s of {DURATION:g} s, "
             "without and with the state observer (--observer, across the chain's delay).",
             "", "| measurement chain | RMS e [rad] | with --observer [rad] |",
             "|---|---:|---:|"]
    for label, fields in CHAINS:
        sensing = None if fields is None else (
            sensing_preset("realistic", robot) if not fields
            else Sensing(**fields))  # type: ignore[arg-type]
        rms = []
        for observer in (False, True):
            controller: Controller = CONTROLLERS["classical"](robot, ref,
                                                              gains=tsctl.TrackingGains())
            if observer:
                controller = observed(controller, ObserverOptions(
                    delay=int(sensing.delay) if sensing is not None else 0))
            result = tsctl.simulate(controller, robot, duration=DURATION, sensing=sensing)
            if result.saturated.any():  # the breakdown assumes an unsaturated run
                raise SystemExit(f"the slow circle saturates with the chain '{label}'")
            rms.append(result.metrics(WINDOW).rms_error)
        lines.append(f"| {label} | {rms[0]:.4f} | {rms[1]:.4f} |")
    return "\n".join(lines + ["", CHAIN_END])


def identifiability_block() -> str:
    """Base parameters of every shipped robot: the rank of the stacked regressor.

    Rank of :math:`[Y(q_k, \\dot q_k, \\ddot q_k)]_k` over 200 random states (seed 0),
    relative tolerance 1e-9, against the 10 parameters per body; friction adds 3n
    columns that are always identifiable from motion in both directions.
    """
    from tsctl.identification import torque_regressor
    from tsctl.robot.presets import PRESET_NAMES

    lines = [ID_BEGIN,
             "<!-- Generated by scripts/reproduce_identification.py --write-docs; do not edit."
             " -->", "",
             "| robot | joints | bodies | parameters 10·n_b | identifiable combinations |",
             "|---|---:|---:|---:|---:|"]
    for name in PRESET_NAMES:
        robot = tsctl.load_robot(name)
        model, data, n = robot.model, robot.model.createData(), robot.dof
        rng = np.random.default_rng(0)
        rows = [torque_regressor(model, data, robot.pin_q(rng.uniform(-np.pi, np.pi, n)),
                                 rng.normal(size=n), rng.normal(size=n)) for _ in range(200)]
        sv = np.linalg.svd(np.vstack(rows), compute_uv=False)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        bodies = model.njoints - 1
        lines.append(f"| {name} | {n} | {bodies} | {10 * bodies} | {rank} |")
    return "\n".join(lines + ["", ID_END])


def main(argv: list[str] | None = None) -> int:
    """Run every case; print, write or ``--check`` the block; write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-docs", action="store_true", help="rewrite the block")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 with a diff if the block is stale")
    args = parser.parse_args(argv)
    rows, figure_runs = [], {}
    for case in CASES:
        result, estimate, plant = run(case)
        rows.append(row(case, result, estimate, plant))
        if case.label == "paper, +20 %" and case.adapt:
            figure_runs[case.controller] = (result, estimate, plant)
    block = render_block(rows, distribution_rows())
    ident, chains = identifiability_block(), chain_block()
    doc, method = (path.read_text(encoding="utf-8") for path in (DOC_PATH, METHOD_PATH))
    if args.check:
        stale = [(old, new) for old, new in (
            (current_block(doc, BEGIN, END), block),
            (current_block(doc, CHAIN_BEGIN, CHAIN_END), chains),
            (current_block(method, ID_BEGIN, ID_END), ident)) if old != new]
        for old, new in stale:
            sys.stdout.writelines(difflib.unified_diff(
                (old + "\n").splitlines(keepends=True), (new + "\n").splitlines(keepends=True),
                "committed", "fresh run"))
        if not stale:
            print("docs/results.md and docs/method.md (identification) are up to date")
        else:
            print("the docs differ from a fresh run: first check that the difference is "
                  "intended (a change of the code you meant); one you did not mean is a bug "
                  "to fix, not a doc to regenerate with --write-docs", file=sys.stderr)
        return 1 if stale else 0
    print(block)
    print(chains)
    print(ident)
    if args.write_docs:
        from tsctl.plots import plot_identification

        _, estimate, plant = figure_runs["lookahead"]
        plot_identification({k: r for k, (r, _, _) in figure_runs.items()}, estimate, plant,
                            FIGURE)
        DOC_PATH.write_text(splice(splice(doc, block, BEGIN, END, DOC_PATH), chains,
                                   CHAIN_BEGIN, CHAIN_END, DOC_PATH),
                            encoding="utf-8")
        METHOD_PATH.write_text(splice(method, ident, ID_BEGIN, ID_END, METHOD_PATH),
                               encoding="utf-8")
        print(f"wrote {DOC_PATH}, {METHOD_PATH} and {FIGURE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
