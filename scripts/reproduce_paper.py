"""Reproduce the paper's circle experiment (section 5.2) on the simulated CITEDI arm.

Runs the classical computed-torque controller (35)-(36) and the time-scaling controller
(37)-(38) with (22)-(26) on the circular path and timing law (39), for 10 s, against
plants whose link masses and inertias are the estimate's times 1.0, 1.2 and 0.8
(plant errors 0 %, +20 %, -20 %). It also measures what crossings of the limits
(20)-(21) cost, in three experiments:

- the tracking error during crossings, in the 0.2 s after them and elsewhere;
- the same controllers (still bounding c̈ with u_max = 2 V) against an actuator that
  applies u unsaturated, so the only change is the command delivered while the limits
  cross;
- the voltage limit u_max of controller and plant raised to 3 V and 4 V;
- the main table again with the hardware's measurement chain in the loop
  (``tsctl.simulation.sensing_preset("realistic")``: 2000-count encoders, one period
  of delay, a 50 Hz filtered backward difference, a 14-bit D/A over ±10 V);
- the look-ahead controller (``tsctl.LookaheadController``, not in the paper) on the
  same plants, against the time-optimal traversal of each true plant.

It writes the equivalents of Figs. 4-9 (``tsctl.plots.paper_figures``, +20 % plant)
and three figures of its own to ``--out``, and prints the generated Markdown block of
``docs/results.md``. ``--write-docs`` rewrites that block in place; ``--check`` runs
the simulations, writes nothing, and exits 1 with a diff if the committed block
differs from a fresh run.
"""

from __future__ import annotations

import argparse
import difflib
import shutil
import sys
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from doc_block import current_block, splice

import tsctl
from tsctl.control import TrackingGains
from tsctl.paths import Circle, PointToPoint
from tsctl.planning.viable import DEFAULT_MARGIN, DEFAULT_POINTS
from tsctl.simulation import Sensing, sensing_preset
from tsctl.timing import PaperTiming, RestToRest

ROOT = Path(__file__).resolve().parents[1]
DOC_PATH = ROOT / "docs" / "results.md"
FIGURE_DIR = ROOT / "docs" / "figures"
BEGIN, END = "<!-- BEGIN results-table -->", "<!-- END results-table -->"

ROBOT = "citedi_2dof"
DURATION = 10.0  # [s], length of the paper's experiments (5.2.1)
LONG_DURATION = 30.0  # [s], to follow c(t) past the paper's 10 s
WINDOW = 3.0  # [s], error metrics over the last 3 s, as Fig. 8
AFTER = 0.2  # [s], window after a crossing ends that counts as "after crossing"
IDEAL_LIMIT_FACTOR = 1e3  # plant u_max of the unsaturated-actuator experiment, x 2 V
RAISED_LIMITS = (3.0, 4.0)  # [V], u_max of controller and plant in the limit sweep
FIGURE_ERROR = "+20 %"  # plant error shown in the Figs. 4-9 equivalents
# (label, mass and inertia scale of the plant); 0 % first, as the table reads.
PLANT_ERRORS = (("0 %", 1.0), ("+20 %", 1.2), ("-20 %", 0.8))
CONTROLLERS = {"classical": tsctl.ComputedTorque, "time-scaling": tsctl.TimeScalingController}


@dataclass(frozen=True)
class Study:
    """Every run the reproduction makes.

    Attributes
    ----------
    main:
        ``(plant error label, controller name) -> Result``, 10 s runs at u_max = 2 V.
    ideal:
        ``plant error label -> Result`` of the time-scaling controller against an
        actuator that does not saturate.
    raised:
        ``(u_max [V], controller name) -> Result`` at +20 % plant error.
    long:
        The time-scaling controller at +20 % plant error over ``LONG_DURATION``.
    sensed:
        As ``main``, with the realistic measurement chain.
    lookahead:
        ``plant error label -> Result`` of the look-ahead controller, as ``main``.
    acceptance:
        ``case -> Result`` of the look-ahead controller on the other tasks of its
        acceptance (:data:`ACCEPTANCE`), exact model.
    """

    main: Mapping[tuple[str, str], tsctl.Result]
    ideal: Mapping[str, tsctl.Result]
    raised: Mapping[tuple[float, str], tsctl.Result]
    long: tsctl.Result
    sensed: Mapping[tuple[str, str], tsctl.Result]
    lookahead: Mapping[str, tsctl.Result]
    acceptance: Mapping[str, tsctl.Result]


P2P_GOAL = (-1.0, 1.5)  # [rad] the point-to-point move of tests/test_finite_task.py, from (1, 0)
P2P_GAINS = TrackingGains(200.0, 20.0)  # K_p, K_v of the fast move's acceptance run
PAPER_GAINS = TrackingGains()  # (41)-(42): the paper's experiment, not the arm's defaults
TIGHT_JOINTS = {"panda": (1, 3), "ur5": (1, 2)}  # loaded joints of the tight circles
TIGHT_DURATION = 4.0  # [s]


def point_to_point(duration: float) -> tsctl.Reference:
    """The paper's arm from (1, 0) to (-1, 1.5) rad, rest to rest in ``duration`` [s].

    Its time optimum takes 0.443 s: 0.4 s saturates the classical controller; a 0.5-s
    timing (whose quintic saturates only at its peaks) caps the optimum ratio of any
    controller that keeps to it at 0.887.
    """
    return tsctl.Reference(PointToPoint([1.0, 0.0], list(P2P_GOAL)),
                           RestToRest(1.0, 2.0, duration))


def tight_circle(robot: tsctl.Robot) -> tuple[tsctl.Robot, tsctl.Reference]:
    """A circle in two loaded joints of ``robot`` whose limits are cut to 60 % of its peak.

    The construction of ``tests/test_other_robots.py``: radius 0.4 rad, speed 6, the
    command limit min(u_max, max(0.6 peak, 1.2 |u(0)|, 0.3 u_max)) of a 4-s classical
    run, so that the nominal timing is torque-limited.
    """
    ref = tsctl.Reference(Circle(center=robot.q_initial, radius=0.4, speed=6.0,
                                 joints=TIGHT_JOINTS[robot.name]), PaperTiming())
    nominal = tsctl.simulate(tsctl.ComputedTorque(robot, ref), duration=TIGHT_DURATION)
    peak = np.abs(nominal.u).max(axis=0)
    floor = np.maximum(1.2 * np.abs(nominal.u[0]), 0.3 * robot.command_limit)
    limit = np.minimum(robot.command_limit, np.maximum(0.6 * peak, floor))
    return robot.replace(command_limit=limit), ref


def run_acceptance(robot: tsctl.Robot) -> dict[str, tsctl.Result]:
    """The look-ahead runs of the acceptance beyond the paper's circle (exact model)."""
    out = {"p2p 0.4 s": tsctl.simulate(tsctl.LookaheadController(
               robot, point_to_point(0.4), gains=P2P_GAINS)),
           "p2p 0.5 s": tsctl.simulate(tsctl.LookaheadController(robot, point_to_point(0.5),
                                                                  gains=PAPER_GAINS))}
    for name in TIGHT_JOINTS:
        tight, ref = tight_circle(tsctl.load_robot(name))
        out[name] = tsctl.simulate(tsctl.LookaheadController(tight, ref),
                                   duration=TIGHT_DURATION)
    return out


def reference() -> tsctl.Reference:
    """Return the paper's circle (5.2.1) with the timing law (39)."""
    return tsctl.Reference(Circle(), PaperTiming())


def run(robot: tsctl.Robot, plant: tsctl.Robot, controller: str,
        duration: float = DURATION, sensing: Sensing | None = None) -> tsctl.Result:
    """One closed-loop run of ``controller`` (a key of ``CONTROLLERS``)."""
    return tsctl.simulate(CONTROLLERS[controller](robot, reference(), gains=PAPER_GAINS),
                          plant, duration=duration, sensing=sensing)


def run_study() -> Study:
    """Run every simulation of the reproduction (deterministic, about 15 s)."""
    robot = tsctl.load_robot(ROBOT)
    main, ideal, sensed, lookahead = {}, {}, {}, {}
    chain = sensing_preset("realistic", robot)
    for label, scale in PLANT_ERRORS:
        plant = tsctl.make_plant(robot, tsctl.ModelError(mass_scale=scale))
        for name in CONTROLLERS:
            main[label, name] = run(robot, plant, name)
            sensed[label, name] = run(robot, plant, name, sensing=chain)
        lookahead[label] = tsctl.simulate(
            tsctl.LookaheadController(robot, reference(), gains=PAPER_GAINS), plant,
            duration=DURATION)
        unsaturated = plant.replace(command_limit=plant.command_limit * IDEAL_LIMIT_FACTOR)
        ideal[label] = run(robot, unsaturated, "time-scaling")
    raised = {}
    for u_max in RAISED_LIMITS:
        strong = robot.replace(command_limit=np.full(robot.dof, u_max))
        plant = tsctl.make_plant(strong, tsctl.ModelError(mass_scale=1.2))
        for name in CONTROLLERS:
            raised[u_max, name] = run(strong, plant, name)
    plant = tsctl.make_plant(robot, tsctl.ModelError(mass_scale=1.2))
    long = run(robot, plant, "time-scaling", LONG_DURATION)
    return Study(main, ideal, raised, long, sensed, lookahead, run_acceptance(robot))


def sig(x: float, digits: int = 3) -> str:
    """Format ``x`` with ``digits`` significant digits, trailing zeros kept (``1.10``)."""
    text = f"{x:#.{digits}g}"
    return text.rstrip(".") if "e" not in text else text


def pct(fraction: float) -> str:
    """Format a fraction as a percentage with 3 significant digits."""
    return sig(100.0 * fraction)


def crossing_windows(result: tsctl.Result, after: float = AFTER
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks of the steps during crossings, within ``after`` [s] after one, and elsewhere."""
    during = result.crossed.astype(bool)
    follow = np.zeros_like(during)
    n_after = int(round(after * result.rate))
    ends = np.flatnonzero(during[:-1] & ~during[1:]) + 1
    for k in ends:
        follow[k:k + n_after] = True
    follow &= ~during
    return during, follow, ~(during | follow)


def authority(result: tsctl.Result) -> tuple[np.ndarray, np.ndarray]:
    """Recompute β1, β2 of (18)-(19) [V·s², V] at every recorded step of a time-scaling run.

    Uses the estimate (``ROBOT``) and the recorded q, q̇, c, ċ, as the controller did;
    the paper's gains (41)-(42).
    """
    import pinocchio as pin

    robot = tsctl.load_robot(ROBOT)
    ref, data = reference(), robot.model.createData()
    kp, kv = tsctl.TrackingGains().arrays(robot.dof)
    beta1, beta2 = np.empty_like(result.q), np.empty_like(result.q)
    for k, t in enumerate(result.t):
        s, s_dot, s_ddot = ref.timing.evaluate(float(t))
        c, c_dot = result.c[k], result.c_dot[k]
        qd, dqd, ddqd = ref.path.evaluate(c * s)
        sigma_dot = c_dot * s + c * s_dot
        gamma = 2.0 * c_dot * s_dot + c * s_ddot
        q, v = result.q[k], result.v[k]
        a = dqd * gamma + ddqd * sigma_dot**2 + kv * (dqd * sigma_dot - v) + kp * (qd - q)
        tau = pin.rnea(robot.model, data, q, v, a) + robot.friction.torque(v)
        beta2[k] = tau / robot.command_gain
        beta1[k] = pin.crba(robot.model, data, q) @ dqd * s / robot.command_gain
    return beta1, beta2


def main_table(study: Study, sensed: bool = False) -> list[str]:
    """Rows of the results table, one per plant error and controller (``sensed``: Table 4)."""
    lines = [
        "| plant error | controller | RMS ‖e‖ [rad] | max ‖e‖ [rad] | saturated q1 [%] "
        "| saturated q2 [%] | both saturated [%] | max \\|u1\\| [V] | max \\|u2\\| [V] "
        "| (20)-(21) crossed [%] | c(10 s) [-] | mean σ̇ [1/s] |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for (label, name), result in (study.sensed if sensed else study.main).items():
        m = result.metrics(last=WINDOW)
        lines.append(
            f"| {label} | {name} | {sig(m.rms_error)} | {sig(m.max_error)} | "
            f"{pct(m.saturation_fraction[0])} | {pct(m.saturation_fraction[1])} | "
            f"{pct(m.both_saturated_fraction)} | {sig(m.max_abs_u[0])} | "
            f"{sig(m.max_abs_u[1])} | {pct(m.crossed_fraction)} | {sig(m.c_final)} | "
            f"{sig(m.mean_sigma_dot)} |")
    return lines


def saturation_outside_crossings(result: tsctl.Result) -> int:
    """Count the steps with some |u_i| > u_max while (20)-(21) did not cross."""
    return int((result.saturated.any(axis=1) & ~result.crossed).sum())


def crossing_table(study: Study) -> list[str]:
    """Rows of the crossing-cost table of the time-scaling controller."""
    lines = [
        "| plant error | steps saturated outside crossings | crossings | mean length [ms] "
        "| mean ‖e‖ during [rad] | mean ‖e‖ ≤ 0.2 s after [rad] | mean ‖e‖ elsewhere [rad] "
        "| RMS ‖e‖, unsaturated actuator [rad] | c(10 s), unsaturated actuator [-] "
        "| median min_i \\|β1i\\| during / elsewhere [V·s²] "
        "| crossed steps where \\|β2i\\| > u_max at the i of least \\|β1i\\| [%] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, _ in PLANT_ERRORS:
        result = study.main[label, "time-scaling"]
        during, follow, rest = crossing_windows(result)
        starts = int((during[1:] & ~during[:-1]).sum() + during[0])
        length = 1e3 * during.sum() / result.rate / max(starts, 1)
        err = result.error_norm
        ideal = study.ideal[label].metrics(last=WINDOW)
        beta1, beta2 = authority(result)
        weakest = np.argmin(np.abs(beta1), axis=1)
        least = np.abs(beta1).min(axis=1)
        over = np.abs(beta2[np.arange(weakest.size), weakest]) > np.asarray(
            result.command_limit)[weakest]
        lines.append(
            f"| {label} | {saturation_outside_crossings(result)} | {starts} | {sig(length)} | "
            f"{sig(err[during].mean())} | {sig(err[follow].mean())} | "
            f"{sig(err[rest].mean())} | {sig(ideal.rms_error)} | {sig(ideal.c_final)} | "
            f"{sig(float(np.median(least[during])))} / {sig(float(np.median(least[~during])))} | "
            f"{pct(float(over[during].mean()))} |")
    return lines


def raised_table(study: Study) -> list[str]:
    """Rows of the voltage-limit sweep at +20 % plant error."""
    lines = [
        "| u_max [V] | controller | RMS ‖e‖ [rad] | saturated q1 [%] | saturated q2 [%] "
        "| (20)-(21) crossed [%] | c(10 s) [-] |",
        "|---:|---|---:|---:|---:|---:|---:|",
    ]
    rows = [((2.0, name), study.main["+20 %", name]) for name in CONTROLLERS]
    rows += list(study.raised.items())
    for (u_max, name), result in rows:
        m = result.metrics(last=WINDOW)
        lines.append(
            f"| {sig(u_max, 2)} | {name} | {sig(m.rms_error)} | "
            f"{pct(m.saturation_fraction[0])} | {pct(m.saturation_fraction[1])} | "
            f"{pct(m.crossed_fraction)} | {sig(m.c_final)} |")
    return lines


def sensing_lines(study: Study) -> list[str]:
    """Per plant error: RMS ratio classical / time-scaling and c(10 s), with and without."""
    lines = []
    for label, _ in PLANT_ERRORS:
        ratio = []
        for runs in (study.main, study.sensed):
            rms = {name: runs[label, name].metrics(last=WINDOW).rms_error
                   for name in CONTROLLERS}
            ratio.append(rms["classical"] / rms["time-scaling"])
        c_ideal = study.main[label, "time-scaling"].c[-1]
        c_real = study.sensed[label, "time-scaling"].c[-1]
        lines.append(f"- {label} plant: classical / time-scaling RMS ‖e‖ {sig(ratio[0])} "
                     f"without the chain, {sig(ratio[1])} with it; c(10 s) {sig(c_ideal)} "
                     f"and {sig(c_real)} (difference {c_real - c_ideal:+.4f}).")
    return lines


def lookahead_table(study: Study) -> list[str]:
    """Rows of the look-ahead table: look-ahead and time-scaling per plant error."""
    lines = [
        "| plant error | controller | RMS ‖e‖ [rad] | RMS ‖e‖, whole run [rad] "
        "| saturated [%] | (20)-(21) crossed [steps] | look-ahead conflicts [steps] "
        "| mean σ̇ [1/s] | optimum ratio |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, _ in PLANT_ERRORS:
        for name, result in (("lookahead", study.lookahead[label]),
                             ("time-scaling", study.main[label, "time-scaling"])):
            m, whole = result.metrics(last=WINDOW), result.metrics()
            lines.append(
                f"| {label} | {name} | {sig(m.rms_error)} | {sig(whole.rms_error)} | "
                f"{pct(float(result.saturated.any(axis=1).mean()))} | {m.crossed_steps} | "
                f"{m.conflict_steps} | {sig(m.mean_sigma_dot)} | {sig(m.optimum_ratio)} |")
    return lines


def _verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def acceptance_table(study: Study) -> list[str]:
    """Rows of the look-ahead acceptance table: each target, its setting, measured, met."""
    rows = ["| target (issue 12) | setting | measured | met |", "|---|---|---|---|"]
    exact, la20 = study.lookahead["0 %"], study.lookahead["+20 %"]
    ts20 = study.main["+20 %", "time-scaling"]
    m = exact.metrics(last=WINDOW)
    ok = (m.crossed_steps == 0 and not exact.saturated.any() and m.rms_error <= 0.005
          and m.optimum_ratio >= 0.95)
    rows.append(f"| paper's circle, exact: 0 crossed, 0 saturated, RMS (last {WINDOW:g} s) "
                f"≤ 0.005 rad, optimum ratio ≥ 0.95 | defaults, {DURATION:g} s | "
                f"{m.crossed_steps} crossed, {int(exact.saturated.any(axis=1).sum())} "
                f"saturated, RMS {sig(m.rms_error)}, ratio {sig(m.optimum_ratio)} | "
                f"{_verdict(ok)} |")
    ml, mt = la20.metrics(), ts20.metrics()
    sl, st = (float(r.saturated.any(axis=1).mean()) for r in (la20, ts20))
    ok = ml.rms_error <= 1.25 * mt.rms_error and sl <= 1.25 * st
    rows.append(f"| paper's circle, plant +20 %: RMS and saturated ≤ 1.25× time-scaling's "
                f"| defaults, {DURATION:g} s, whole run | RMS {sig(ml.rms_error)} "
                f"({sig(mt.rms_error)}), saturated {pct(sl)} % ({pct(st)} %) | "
                f"{_verdict(ok)} |")
    for case, setting in (("p2p 0.4 s", "timing 0.4 s, K_p = 200, K_v = 20"),
                          ("p2p 0.5 s", "timing 0.5 s, the paper's gains 70 / 3.5")):
        res = study.acceptance[case]
        err = float(np.abs(res.q[-1] - np.array(P2P_GOAL)).max())
        ratio = res.metrics().optimum_ratio
        ok = (res.finished and err <= 1e-3 and not res.saturated.any() and ratio >= 0.9)
        rows.append(f"| point-to-point, exact: at s_f within 1e-3 rad, 0 saturated, "
                    f"optimum ratio ≥ 0.9 | {setting} | final error {err:.2g} rad, "
                    f"{int(res.saturated.any(axis=1).sum())} saturated, ratio {sig(ratio)} "
                    f"| {_verdict(ok)} |")
    for name in TIGHT_JOINTS:
        res = study.acceptance[name]
        rms = res.metrics().rms_error
        ok = not res.saturated.any() and rms <= 0.005
        rows.append(f"| {name} tight circle, exact: 0 saturated, RMS ≤ 0.005 rad | "
                    f"defaults, {TIGHT_DURATION:g} s, whole run | "
                    f"{int(res.saturated.any(axis=1).sum())} saturated, RMS {sig(rms)} | "
                    f"{_verdict(ok)} |")
    return rows


def drift_line(study: Study) -> str:
    """Report c of the long +20 % time-scaling run every 10 s."""
    res = study.long
    times = np.arange(DURATION, LONG_DURATION + 1e-9, DURATION)
    values = [res.c[min(int(round(t * res.rate)), res.t.size - 1)] for t in times]
    text = ", ".join(f"c({t:g} s) = {sig(c)}" for t, c in zip(times, values, strict=True))
    return f"Time-scaling controller, +20 % plant, run for {LONG_DURATION:g} s: {text}."


def render_block(study: Study) -> str:
    """Render the generated block of ``docs/results.md``, markers included."""
    parts = [
        BEGIN,
        "<!-- Generated by scripts/reproduce_paper.py --write-docs; do not edit. -->",
        "",
        f"Table 1. Circle of section 5.2, timing law (39), {DURATION:g} s, u_max = 2 V. "
        f"Errors and mean σ̇ over the last {WINDOW:g} s; saturation, max |u| "
        f"(commanded) and crossings over the whole run.",
        "",
        *main_table(study),
        "",
        "Table 2. Time-scaling controller: what crossings of (20)-(21) cost. Mean ‖e‖ "
        f"over the whole run; the unsaturated-actuator run keeps u_max = 2 V in "
        f"(20)-(21) but applies u as commanded (RMS over the last {WINDOW:g} s).",
        "",
        *crossing_table(study),
        "",
        "Table 3. +20 % plant: the voltage limit u_max of controller and plant raised.",
        "",
        *raised_table(study),
        "",
        drift_line(study),
        "",
        "Table 4. Table 1 with the hardware's measurement chain between plant and "
        "controllers (sensing preset realistic: 2000 counts/rev, one period of delay, "
        "backward difference through a 50 Hz first-order low-pass, 14-bit D/A over ±10 V; "
        "errors on the true q).",
        "",
        *main_table(study, sensed=True),
        "",
        *sensing_lines(study),
        "",
        "Table 5. The look-ahead controller (not in the paper; docs/method.md) on the "
        f"plants of Table 1, defaults (margin {DEFAULT_MARGIN:g}, {DEFAULT_POINTS} grid "
        "points). RMS ‖e‖, mean σ̇ "
        f"and the optimum ratio (mean σ̇ over the true plant's time-optimal mean ṡ) over "
        f"the last {WINDOW:g} s; saturated (any joint), crossings and conflicts over the "
        "whole run.",
        "",
        *lookahead_table(study),
        "",
        "Table 5b. The look-ahead controller's acceptance targets (issue 12), met or "
        "missed, with the settings used. The point-to-point move (from (1, 0) to "
        "(-1, 1.5) rad) and the Panda and UR5 circles (radius 0.4 rad, speed 6, command "
        "limits cut to 60 % of the classical run's peak) are point_to_point and "
        "tight_circle of scripts/reproduce_paper.py; tests/test_lookahead.py asserts "
        "the rows marked met.",
        "",
        *acceptance_table(study),
        "",
        END,
    ]
    return "\n".join(parts)


# --------------------------------------------------------------------------- figures

def figure_scaling(study: Study, path: Path) -> Path:
    """c(t) of the time-scaling controller for the three plant errors."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.6), constrained_layout=True)
    for label, _ in PLANT_ERRORS:
        res = study.main[label, "time-scaling"]
        ax.plot(res.t, res.c, label=f"plant {label}")
    ax.axhline(0.72, color="k", ls="--", lw=0.8, label="paper, Fig. 9: c → 0.72")
    ax.set(xlabel="t [s]", ylabel="c [-]", title="Time-scaling factor c(t), u_max = 2 V")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_crossing(study: Study, path: Path) -> Path:
    """‖e‖ with crossings shaded, and the bounds of c̈, at +20 % plant error."""
    import matplotlib.pyplot as plt

    res = study.main[FIGURE_ERROR, "time-scaling"]
    ideal = study.ideal[FIGURE_ERROR]
    during = res.crossed.astype(bool)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7.0, 5.6), sharex=True,
                                   constrained_layout=True)
    for ax in (ax0, ax1):
        ax.fill_between(res.t, 0, 1, where=during, transform=ax.get_xaxis_transform(),
                        color="tab:red", alpha=0.2, lw=0, label="(20)-(21) crossed")
        ax.grid(alpha=0.3)
    ax0.plot(res.t, res.error_norm, label="actuator saturates (u_max = 2 V)")
    ax0.plot(ideal.t, ideal.error_norm, label="actuator applies u unsaturated")
    ax0.set(ylabel="‖e‖ [rad]", title=f"Time-scaling controller, plant {FIGURE_ERROR}")
    ax0.legend(loc="upper right", fontsize=8)
    ax1.plot(res.t, res.c_ddot_min, lw=0.8, label="c̈_min (21)")
    ax1.plot(res.t, res.c_ddot_max, lw=0.8, label="c̈_max (20)")
    ax1.plot(res.t, res.c_ddot, lw=0.8, color="k", label="c̈ (26)")
    ax1.set(xlabel="t [s]", ylabel="c̈ [1/s²]", ylim=(-8.0, 8.0))
    ax1.legend(loc="upper right", fontsize=8, ncol=2)
    ax1.set_xlim(6.0, 9.0)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def figure_table(study: Study, path: Path) -> Path:
    """Bar chart of Table 1's RMS error, per plant error and controller."""
    import matplotlib.pyplot as plt

    labels = [label for label, _ in PLANT_ERRORS]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(6.0, 3.4), constrained_layout=True)
    for k, name in enumerate(CONTROLLERS):
        rms = [study.main[label, name].metrics(last=WINDOW).rms_error for label in labels]
        ax.bar(x + (k - 0.5) * 0.38, rms, 0.38, label=name)
    ax.set_xticks(x, [f"plant {label}" for label in labels])
    ax.set(ylabel=f"RMS ‖e‖, last {WINDOW:g} s [rad]", title="Tracking error, u_max = 2 V")
    ax.grid(axis="y", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_figures(study: Study, out: Path) -> list[Path]:
    """Write the Figs. 4-9 equivalents and the reproduction's own figures to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    results = {name: study.main[FIGURE_ERROR, name] for name in CONTROLLERS}
    written = []
    try:
        from tsctl.plots import paper_figures
    except ImportError as error:
        print(f"skipping the Figs. 4-9 equivalents: {error}", file=sys.stderr)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            for source in paper_figures(results, Path(tmp)):
                target = out / f"paper_{Path(source).name}"
                shutil.move(str(source), target)
                written.append(target)
    written.append(figure_scaling(study, out / "paper_scaling_errors.png"))
    written.append(figure_crossing(study, out / "paper_crossing.png"))
    written.append(figure_table(study, out / "paper_rms.png"))
    return written


INTENDED = ("first check that the difference is intended (a change of the code you "
            "meant); one you did not mean is a bug to fix, not a doc to regenerate with "
            "--write-docs")


def main(argv: list[str] | None = None) -> int:
    """Run the reproduction; write figures, print, write or ``--check`` the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURE_DIR,
                        help="folder for the figures (default docs/figures)")
    parser.add_argument("--write-docs", action="store_true",
                        help="rewrite the generated table block of docs/results.md")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 with a diff if docs/results.md is stale")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    args = parser.parse_args(argv)
    study = run_study()
    block = render_block(study)
    doc = DOC_PATH.read_text(encoding="utf-8") if DOC_PATH.exists() else ""
    if args.check:
        old = current_block(doc, BEGIN, END)
        if old == block:
            print(f"{DOC_PATH.relative_to(ROOT)} is up to date")
            return 0
        sys.stdout.writelines(difflib.unified_diff(
            (old + "\n").splitlines(keepends=True), (block + "\n").splitlines(keepends=True),
            "docs/results.md (committed)", "docs/results.md (fresh run)"))
        print(f"docs/results.md differs from a fresh run: {INTENDED}", file=sys.stderr)
        return 1
    print(block)
    if not args.no_figures:
        for path in write_figures(study, args.out):
            print(f"wrote {path}")
    if args.write_docs:
        DOC_PATH.parent.mkdir(parents=True, exist_ok=True)
        DOC_PATH.write_text(splice(doc, block, BEGIN, END, DOC_PATH), encoding="utf-8")
        print(f"wrote {DOC_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
