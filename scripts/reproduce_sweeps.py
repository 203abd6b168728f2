"""The acceptance sweeps: every robot's defaults over seeded random plants, paths and moves.

Runs the sweep files ``docs/sweeps/{paper,panda,ur5}-{random,p2p}.toml`` (each with
``tsctl.sweep.run_sweep`` on a local Dask cluster) and writes the success table of
``docs/results.md`` (between its markers), then the robots beyond them
(``docs/sweeps/others/NAME-{random,p2p}.toml``: a circle and a point-to-point move each,
a block of their own, without targets): per
sweep and controller, the fraction of
runs that succeed by the sweep's ``[success]`` rule, the median and worst RMS error, the
optimum ratio and the largest joint speed over its limit; then the targets, met or
missed. The look-ahead controller with ``--adapt`` is the one with targets; the others
are reported beside it. Every run is a pure function of its scenario and seed, so the
table is the same on every machine.

    python scripts/reproduce_sweeps.py --write-docs     # about 7 min on 2 cores
    python scripts/reproduce_sweeps.py --check          # exit 1 with a diff if stale
    python scripts/reproduce_sweeps.py --only paper-random --out runs/acceptance
"""

from __future__ import annotations

import argparse
import difflib
import math
import statistics
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from doc_block import current_block, splice

from tsctl.sweep import TABLE_NAME, load_sweep, plan, read_rows, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "docs" / "sweeps"
DOC = ROOT / "docs" / "results.md"
BEGIN, END = "<!-- BEGIN acceptance-sweeps -->", "<!-- END acceptance-sweeps -->"
NAMES = ("paper-random", "paper-p2p", "panda-random", "panda-p2p", "ur5-random", "ur5-p2p")
OTHERS_BEGIN, OTHERS_END = "<!-- BEGIN other-robots -->", "<!-- END other-robots -->"
# docs/sweeps/others/NAME-FAMILY.toml
OTHERS = ("xarm7", "ur10", "ur3", "kinova", "z1", "fr3", "talos_arm")
FAMILIES = {"random": "circle", "p2p": "point-to-point"}
TARGETED = ("lookahead", "true")  # controller, run.adapt (as the table writes it) with targets


@dataclass(frozen=True)
class Target:
    """The acceptance targets of one sweep's look-ahead --adapt rows."""

    success: float  # fraction of successful runs, at least
    rms: float  # [rad] no run above
    optimum: float  # median optimum_ratio, at least
    speed: float | None  # largest max_velocity_ratio, at most (None: not a target)


TARGETS = {
    "paper-random": Target(0.97, 0.05, 0.95, None),
    "panda-random": Target(0.95, 0.05, 0.9, 1.02),
    "ur5-random": Target(0.95, 0.05, 0.9, 1.02),
}
"""The targets of the random circles (docs/results.md, Table 7b); the point-to-point
family is reported beside them, without targets of its own."""


def number(row: dict[str, str], key: str) -> float:
    """A metric of a row as a float (NaN where missing)."""
    try:
        return float(row.get(key) or "nan")
    except ValueError:
        return math.nan


def fmt(x: float, digits: int = 3) -> str:
    """``digits`` significant digits (``—`` for a missing value)."""
    return "—" if not math.isfinite(x) else f"{x:.{digits}g}"


def finite(values: list[float]) -> list[float]:
    return [v for v in values if math.isfinite(v)]


def groups(rows: list[dict[str, str]]) -> dict[tuple[str, str], list[dict[str, str]]]:
    """The rows by (controller, run.adapt), in the sweep's order."""
    out: dict[tuple[str, str], list[dict[str, str]]] = {}
    for row in rows:
        out.setdefault((row["controller"], row.get("run.adapt", "false").lower()), []
                       ).append(row)
    return out


def label(controller: str, adapt: str) -> str:
    return controller + (" --adapt" if adapt == "true" else "")


def summary(rows: list[dict[str, str]]) -> dict[str, float]:
    """Success fraction, RMS median and worst, optimum ratio median and min, worst speed."""
    rms = finite([number(r, "rms_error") for r in rows])
    opt = finite([number(r, "optimum_ratio") for r in rows])
    speed = finite([number(r, "max_velocity_ratio") for r in rows])
    final = finite([number(r, "final_error") for r in rows])
    return {"runs": len(rows), "success": sum(r["success"] == "true" for r in rows) / len(rows),
            "ok": sum(r["status"] == "ok" for r in rows),
            "rms_median": statistics.median(rms) if rms else math.nan,
            "rms_max": max(rms) if len(rms) == len(rows) else math.inf,
            "opt_median": statistics.median(opt) if opt else math.nan,
            "opt_min": min(opt) if opt else math.nan,
            "speed_max": max(speed) if speed else math.nan,
            "final_median": statistics.median(final) if final else math.nan,
            "final_max": max(final) if len(final) == len(rows) else math.inf,
            "saturated": sum(number(r, "saturated_steps") > 0 for r in rows)}


def block(results: dict[str, list[dict[str, str]]]) -> str:
    """The Markdown block of ``docs/results.md`` for the sweeps' tables."""
    lines = [BEGIN, "<!-- Generated by scripts/reproduce_sweeps.py --write-docs; do not "
             "edit. -->", "",
             "Table 7. The acceptance sweeps (docs/sweeps/), each robot with its default "
             "settings: no gains, margins or rates given. Success by each sweep's "
             "[success] rule; RMS ‖e‖ and the optimum ratio over the last 3 s (a move's "
             "ratio is the optimum's time over its own: its timing law, not the optimum, sets "
             "its pace); the error at the end (a move's distance to its goal); the largest "
             "|q̇_i|/v_max,i over the whole run; runs with a saturated step after the "
             "start-up.", "",
             "| sweep | controller | runs | success | RMS median [rad] | RMS worst [rad] | "
             "final error median [worst] [rad] | optimum ratio median [min] | "
             "max speed / limit | runs saturated |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    checks = []
    for name, rows in results.items():
        for (controller, adapt), mine in groups(rows).items():
            s = summary(mine)
            lines.append(
                f"| {name} | {label(controller, adapt)} | {s['runs']} | "
                f"{100 * s['success']:.0f} % | {fmt(s['rms_median'])} | {fmt(s['rms_max'])} | "
                f"{fmt(s['final_median'])} [{fmt(s['final_max'])}] | "
                f"{fmt(s['opt_median'])} [{fmt(s['opt_min'])}] | {fmt(s['speed_max'])} | "
                f"{s['saturated']} |")
            if (controller, adapt) == TARGETED and name in TARGETS:
                checks += target_rows(name, s)
    lines += ["", "Table 7b. Targets of `lookahead --adapt` on these sweeps, met or missed.",
              "", "| sweep | target | measured | met |", "|---|---|---|---|"]
    lines += checks
    return "\n".join(lines + ["", END])


def target_rows(name: str, s: dict[str, float]) -> list[str]:
    """Rows of Table 7b for one sweep's look-ahead --adapt summary."""
    t = TARGETS[name]
    rows = [("success ≥ " + f"{100 * t.success:.0f} %", f"{100 * s['success']:.0f} %",
             s["success"] >= t.success),
            (f"no run above {t.rms:g} rad RMS", f"worst {fmt(s['rms_max'])} rad",
             s["rms_max"] <= t.rms)]
    if t.optimum > 0:
        rows.append((f"median optimum ratio ≥ {t.optimum:g}", fmt(s["opt_median"]),
                     s["opt_median"] >= t.optimum))
    if t.speed is not None:
        rows.append((f"max speed / limit ≤ {t.speed:g} in every run", fmt(s["speed_max"]),
                     s["speed_max"] <= t.speed))
    return [f"| {name} | {text} | {value} | {'met' if met else '**missed**'} |"
            for text, value, met in rows]


def others_block(results: dict[str, list[dict[str, str]]]) -> str:
    """The Markdown block of the robots beyond the acceptance sweeps (no targets).

    ``results``: the rows of each sweep ``NAME-FAMILY`` of docs/sweeps/others/, a line
    each, by robot and then by family (:data:`FAMILIES`).
    """
    lines = [OTHERS_BEGIN, "<!-- Generated by scripts/reproduce_sweeps.py --write-docs; do not "
             "edit. -->", "",
             "| robot | path | payload up to | success | RMS median [worst] [rad] | "
             "optimum ratio median | max speed / limit | over the speed limit | "
             "saturated after the start-up | diverged |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for sweep, rows in results.items():
        name, _, family = sweep.rpartition("-")
        s = summary(rows)
        spec = load_sweep(SWEEPS / "others" / f"{sweep}.toml")
        payload = next(d.b for d in spec.random if d.key == "model_error.payload_mass")
        rule = spec.success.velocity_ratio
        over = sum(number(r, "max_velocity_ratio") > rule for r in rows)
        diverged = sum(r["status"] != "ok" for r in rows)
        lines.append(
            f"| {name} | {FAMILIES[family]} | {payload:g} kg | "
            f"{round(s['success'] * s['runs'])}/{s['runs']} | {fmt(s['rms_median'])} "
            f"[{fmt(s['rms_max'])}] | {fmt(s['opt_median'])} | {fmt(s['speed_max'])} | "
            f"{over} | {s['saturated']} | {diverged} |")
    return "\n".join(lines + ["", OTHERS_END])


def run(names: tuple[str, ...], out: Path | None, workers: int | None,
        source: Path = SWEEPS) -> dict[str, list[dict[str, str]]]:
    """Run the sweeps ``source/NAME.toml``; their rows by sweep name."""
    results = {}
    with tempfile.TemporaryDirectory() as scratch:
        for name in names:
            path = source / f"{name}.toml"
            folder = (out or Path(scratch)) / name
            print(f"sweep {name}: {len(plan(path))} runs ...", file=sys.stderr, flush=True)
            run_sweep(path, folder, workers=workers, figures=False)
            results[name] = read_rows(folder / TABLE_NAME)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write-docs", action="store_true", help="rewrite the block")
    mode.add_argument("--check", action="store_true",
                      help="exit 1 with a diff if the committed block differs")
    parser.add_argument("--only", action="append", choices=NAMES,
                        help="run only this sweep (repeatable; no --write-docs/--check)")
    parser.add_argument("--out", type=Path, help="keep the sweep folders here")
    parser.add_argument("--workers", type=int, help="local Dask workers (default: cores)")
    args = parser.parse_args(argv)
    if args.only and (args.write_docs or args.check):
        parser.error("--only runs part of the table: it cannot --write-docs or --check")
    doc = DOC.read_text(encoding="utf-8")
    for begin, end in ((BEGIN, END), (OTHERS_BEGIN, OTHERS_END)):
        if begin not in doc or end not in doc.partition(begin)[2]:
            print(f"error: {DOC} has no {begin} ... {end} block", file=sys.stderr)
            return 2
    blocks = [(BEGIN, END, block(run(tuple(args.only or NAMES), args.out, args.workers)))]
    if not args.only:
        others = run(tuple(f"{name}-{family}" for name in OTHERS for family in FAMILIES),
                     args.out, args.workers, SWEEPS / "others")
        blocks.append((OTHERS_BEGIN, OTHERS_END, others_block(others)))
    stale = [(begin, end, fresh) for begin, end, fresh in blocks
             if current_block(doc, begin, end) != fresh]
    if args.check:
        if not stale:
            print("docs/results.md: the sweep blocks are up to date")
            return 0
        for begin, end, fresh in stale:
            sys.stdout.writelines(difflib.unified_diff(
                current_block(doc, begin, end).splitlines(True), fresh.splitlines(True),
                "committed", "fresh run"))
        print("\nThe committed block differs from a fresh run. If a change of tsctl "
              "moved these numbers on purpose, check the new ones (worst runs included) "
              "before writing them with --write-docs.")
        return 1
    if args.write_docs:
        for begin, end, fresh in blocks:
            doc = splice(doc, fresh, begin, end, DOC)
        DOC.write_text(doc, encoding="utf-8")
        print(f"wrote {DOC}")
    else:
        print("\n\n".join(fresh for _, _, fresh in blocks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
