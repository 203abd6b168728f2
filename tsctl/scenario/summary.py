"""The summary of a run: ``summary.json`` and the table ``tsctl run`` prints.

:func:`summary` gathers the resolved scenario, the metrics of every controller over the
scenario's metrics window, the warnings and the files written; ``tsctl run --json``
prints it. :func:`format_summary` turns it into the terminal table.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .._version import __version__
from ..result import Result
from ..robot.units import REVOLUTE
from ..robot.units import label as unit_label
from .spec import Scenario


def summary(scenario: Scenario, results: dict[str, Result], notes: Sequence[str] = (),
            files: dict[str, list[str]] | None = None,
            failed: dict[str, str] | None = None) -> dict[str, Any]:
    """Gather the content of ``summary.json``: scenario, metrics by controller, warnings, files."""
    window = scenario.metrics_window
    first = next(iter(results.values()))
    robot_runs = {name: {"loop": res.info["loop"], "stop": res.info.get("stop"),
                         "adaptation_late": res.info.get("adaptation_late")}
                  for name, res in results.items() if "loop" in res.info}
    return {
        "tsctl": __version__,
        "scenario": scenario.to_dict(),
        "robot": first.robot,
        "joint_names": list(first.joint_names),
        "joint_kinds": list(first.info.get("joint_kinds") or []),
        "command_unit": first.command_unit,
        "command_limit": list(first.command_limit),
        "metrics_window": window,
        "controllers": {name: res.metrics(window).to_dict() for name, res in results.items()},
        "warnings": list(notes),
        "failed": dict(failed or {}),  # controller name -> why its run failed
        "files": files or {},
        **({"robot_runs": robot_runs} if robot_runs else {}),  # tsctl.hardware: the loop
    }


def format_summary(summary: dict[str, Any]) -> str:
    """Format a ``summary.json`` as the terminal table, one row per controller."""
    finite = any(m["nominal_time"] is not None for m in summary["controllers"].values())
    head = _head(summary, finite)
    e_unit = unit_label(summary.get("joint_kinds") or [REVOLUTE], "position")
    cols = ["controller", f"RMS e [{e_unit}]", f"max e [{e_unit}]", "saturated [%]",
            "max|u|/u_max",
            "crossed [%]", "c final"] + (["finish [s]", "time ratio"] if finite else [])
    speed = any(m.get("max_velocity_ratio") is not None for m in summary["controllers"].values())
    cols += ["max|v|/v_max"] if speed else []
    limit = summary["command_limit"]
    rows = []
    for name, m in summary["controllers"].items():
        peak = max(u / lim for u, lim in zip(m["max_abs_u"], limit, strict=True))
        row = [name, f"{m['rms_error']:.3f}", f"{m['max_error']:.3f}",
               f"{100 * max(m['saturation_fraction']):.1f}", f"{peak:.2f}",
               f"{100 * m['crossed_fraction']:.1f}", f"{m['c_final']:.3f}"]
        if finite:
            row += [_opt(m["finish_time"], ".2f"), _opt(m["time_ratio"], ".2f")]
        if speed:  # the URDF's velocity limits, on the plant's true speed
            row.append(_opt(m.get("max_velocity_ratio"), ".2f"))
        rows.append(row)
    widths = [max(len(r[k]) for r in [cols] + rows) for k in range(len(cols))]
    lines = [head, ""]
    for row in [cols] + rows:
        lines.append("  ".join(c.ljust(w) if k == 0 else c.rjust(w)
                               for k, (c, w) in enumerate(zip(row, widths, strict=True))))
    lines += ["", f"errors over {_span(summary)}; saturated: the joint most often at its "
              "limit",
              f"results: {summary['out']}"]
    lines += [_loop_line(name, run) for name, run in summary.get("robot_runs", {}).items()]
    lines += [f"warning: {w}" for w in summary.get("warnings", [])]
    lines += [f"FAILED: {name}: {why}" for name, why in summary.get("failed", {}).items()]
    return "\n".join(lines)


def _loop_line(name: str, run: dict[str, Any]) -> str:
    """One controller's loop on the robot: period, compute time, missed periods, the stop."""
    loop, stop = run["loop"], run.get("stop") or {}
    period, compute = loop["period_ms"], loop["compute_ms"]

    def ms(x: dict[str, float | None]) -> str:
        return "/".join(_opt(x[k], ".2f") for k in ("median", "p99", "max"))

    end = "" if stop.get("kind") in (None, "done", "end", "cap") else \
        f"; stopped: {stop.get('message')}"
    return (f"loop {name}: period {ms(period)} ms, compute {ms(compute)} ms (median/p99/max), "
            f"{loop['missed_periods']} missed periods, {loop['late_steps']} late steps{end}")


def _head(summary: dict[str, Any], finite: bool) -> str:
    """The run's first line: robot, path, timing, the time simulated, the model error.

    A finite task stops once done: the line gives the time it ran, and the
    scenario's duration as the cap it was.
    """
    scn = summary["scenario"]
    run, error = scn["run"], scn["model_error"]
    step = 1.0 / run["rate"]
    ends = [m["window"][1] + step for m in summary["controllers"].values()]
    span = f"{run['duration']:g} s"
    if finite and ends and max(ends) < run["duration"] - step / 2:
        span = f"{max(ends):.3g} s of at most {run['duration']:g} s (finite task)"
    hardware = scn.get("hardware")
    plant = (f"on the arm at {hardware['host']}" if hardware else
             f"plant masses x{error.get('mass_scale', 1.0):g}")
    parts = [f"{scn['name']}: {summary['robot']}, {scn['path']['kind']} path, "
             f"{scn['timing']['kind']} timing, {span} at {run['rate']:g} Hz, {plant}"]
    if error.get("payload_mass"):
        offset = error.get("payload_offset")
        parts.append(f"payload {error['payload_mass']:g} kg at "
                     f"{error.get('payload_frame') or 'the tool frame'}"
                     + (f" + {list(offset)} m" if offset else ""))
    if error.get("friction_scale", 1.0) != 1.0:
        parts.append(f"plant friction x{error['friction_scale']:g}")
    if error.get("plant_urdf"):
        parts.append(f"plant from {error['plant_urdf']}")
    if run.get("adapt"):
        parts.append("model identified online (--adapt)")
    if scn.get("sensing"):
        parts.append(f"sensing {scn['sensing'].get('preset', 'custom')}")
    if run.get("observer"):
        parts.append("state observer (--observer)")
    if run.get("velocity_limits") is False:  # written only when off (default on)
        parts.append("velocity limits off")
    return ", ".join(parts)


def _span(summary: dict[str, Any]) -> str:
    """The time window the errors cover, from the metrics' own windows (``Metrics.window``).

    "the last 3 s (t = 7-10 s)"; "the whole run (t = 0-1 s)" when the run is no longer
    than the scenario's metrics window, saying so if that window was set longer.
    """
    window = summary["metrics_window"]
    step = 1.0 / summary["scenario"]["run"]["rate"]
    spans = {(round(a, 9), round(b + step, 9)) for a, b in
             (m["window"] for m in summary["controllers"].values())}
    if len(spans) != 1:
        return (f"each run's last {window:g} s" if window else "each whole run") + \
            " (the runs differ in length)"
    start, end = spans.pop()
    times = f"t = {start:g}-{end:g} s"
    if start > step / 2:
        return f"the last {end - start:g} s ({times})"
    if window and window > end - start + step / 2:
        return f"the whole run ({times}; shorter than the {window:g} s metrics window)"
    return f"the whole run ({times})"


def _opt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)
