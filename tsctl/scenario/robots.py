r"""The robots a scenario can name, and what ``tsctl inspect`` reports about one.

:func:`list_robots` loads every preset of :data:`tsctl.robot.presets.PRESETS` for its DOF and
limits, then lists the other example-robot-data models without loading them: a
floating-base model is marked not loadable (tsctl controls fixed-base arms).
:func:`describe_robot` gathers the joints, limits, friction and command gain of one
robot, whether assumption (3) :math:`|g_i(q)| + f^M_{c,i} < \tau^{max}_i` holds at
:math:`q = 0` and at :math:`q_0`, and the circle ``tsctl run --robot`` would choose.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control.gains import TrackingGains, default_bandwidth
from ..exceptions import TsctlError
from ..robot import Robot, erd, load_robot
from ..robot.presets import PRESETS
from ..robot.units import REVOLUTE, joint_kinds, units
from ..robot.units import label as unit_label
from .defaults import (
    default_center,
    default_circle_joints,
    default_radius,
    demanding_speed,
    static_margin,
)


def list_robots() -> list[dict[str, Any]]:
    """One row per robot name: the presets first (loaded), then example-robot-data's."""
    rows = []
    for preset in PRESETS:
        row: dict[str, Any] = {"name": preset.name, "preset": True, "source": preset.source,
                               "description": preset.description}
        try:
            robot = load_robot(preset.name)
        except TsctlError as error:
            row.update(loadable=False, error=str(error))
        else:
            row.update(loadable=True, dof=robot.dof, command_unit=robot.command_unit,
                       torque_limit=[float(x) for x in robot.torque_limit])
        rows.append(row)
    sources = {p.source for p in PRESETS} | {p.name for p in PRESETS}
    for name in sorted(set(erd.robots()) - sources):
        rows.append(_other_row(name))
    return rows


def _other_row(name: str) -> dict[str, Any]:
    """A row of an example-robot-data model that is not a preset (its URDF read, not loaded).

    ``needs``: the movable joints without a usable ``<limit effort>``, which need
    ``--torque-limit``.
    """
    row: dict[str, Any] = {"name": name, "preset": False, "source": name, "needs": []}
    if erd.is_floating(name):
        return {**row, "loadable": False, "description": "floating base: not loadable"}
    try:
        needs = erd.joints_without_effort(name)
    except TsctlError as error:
        return {**row, "loadable": False, "description": str(error), "error": str(error)}
    return {**row, "loadable": True, "needs": needs,
            "description": "fixed base (not a preset: joints and limits as in its URDF)"
            + (f"; no effort limit on {', '.join(needs)}: pass --torque-limit" if needs
               else "")}


def _limits(values: Sequence[float]) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.3g}" if math.isclose(lo, hi) else f"{lo:.3g}-{hi:.3g}"


def format_robots(rows: Sequence[dict[str, Any]]) -> str:
    """Format the text table of :func:`list_robots`."""
    lines = ["presets (tsctl run --robot NAME):",
             f"  {'name':<12} {'DOF':>3}  {'tau_max [N·m]':<14} description"]
    for row in rows:
        if not row["preset"]:
            continue
        if row["loadable"]:
            lines.append(f"  {row['name']:<12} {row['dof']:>3}  "
                         f"{_limits(row['torque_limit']):<14} {row['description']}")
        else:
            lines.append(f"  {row['name']:<12} {'-':>3}  {'-':<14} not loadable: "
                         f"{row['error']}")
    others = [r for r in rows if not r["preset"]]
    fixed = [r["name"] for r in others if r["loadable"] and not r["needs"]]
    needs = [r["name"] for r in others if r["loadable"] and r["needs"]]
    floating = [r["name"] for r in others if not r["loadable"]]
    lines += ["", f"other example-robot-data models, fixed base ({len(fixed)}): "
              "loadable by name, joints and limits from their URDF",
              *_wrap(fixed),
              "", f"fixed base, some joints without an effort limit in the URDF ({len(needs)}): "
              "loadable with --torque-limit [J=]TAU", *_wrap(needs),
              "", f"floating base, not loadable ({len(floating)}):", *_wrap(floating),
              "", "or any FILE.urdf; 'tsctl inspect NAME' shows joints and limits"]
    return "\n".join(lines)


def _wrap(names: Sequence[str], width: int = 88) -> list[str]:
    lines, line = [], " "
    for name in names:
        if len(line) + len(name) + 2 > width:
            lines.append(line.rstrip(","))
            line = " "
        line += f" {name},"
    return lines + [line.rstrip(",")] if line.strip() else lines


def describe_robot(spec: str | os.PathLike[str] | Robot, joints: Sequence[str] | None = None,
                   rate: float = 1000.0) -> dict[str, Any]:
    """Joints, limits, friction, command gain, default gains, assumption (3), default circle.

    ``spec``: a robot, or what :func:`tsctl.load_robot` takes (with ``joints``);
    ``rate``: the control rate [Hz] of the default gains
    (:meth:`tsctl.control.TrackingGains.for_robot`).
    """
    robot = spec if isinstance(spec, Robot) else load_robot(spec, joints=joints)
    lower, upper = robot.position_limits
    fr = robot.friction
    kinds = joint_kinds(robot.model)
    table = [
        {"name": name, "lower": _num(lower[i]), "upper": _num(upper[i]),
         "velocity_limit": float(robot.velocity_limit[i]),
         "torque_limit": float(robot.torque_limit[i]),
         "command_gain": float(robot.command_gain[i]),
         "command_limit": float(robot.command_limit[i]),
         "viscous": float(fr.viscous[i]), "coulomb_positive": float(fr.coulomb_positive[i]),
         "coulomb_negative": float(fr.coulomb_negative[i]), "kind": kinds[i]}
        for i, name in enumerate(robot.joint_names)
    ]
    checks = {"q = 0": np.zeros(robot.dof), "q_initial": robot.q_initial}
    margins = {label: [float(x) for x in static_margin(robot, q)] for label, q in
               checks.items()}
    gains = TrackingGains.for_robot(robot, rate)
    headroom, omega = default_bandwidth(robot, rate)
    for i, row in enumerate(table):
        row.update(kp=float(gains.kp[i]), kv=float(gains.kv[i]), bandwidth=float(omega[i]),  # type: ignore[index]
                   headroom=float(headroom[i]))
    return {"name": robot.name, "spec": robot.spec, "urdf": str(robot.urdf_path or ""),
            "dof": robot.dof, "command_unit": robot.command_unit,
            "tool_frame": robot.tool_frame, "q_initial": [float(x) for x in robot.q_initial],
            "joints": table, "assumption_3_margin": margins, "rate": float(rate),
            "torque_rate_limit": None if robot.torque_rate_limit is None else
            [_num(x) for x in robot.torque_rate_limit],
            "assumption_3_holds": {k: bool(min(v) > 0) for k, v in margins.items()},
            "default_circle": _circle(robot)}


def _row_units(kind: str, unit: str) -> str:
    """The units of one row of a mixed arm: ``prismatic: m, m/s, N, N/N, N, N·s/m``."""
    u = units(kind)
    u_unit = u.effort if unit == "N|N·m" or unit == "N·m|N" else unit
    return (f"{kind}: {u.position}, {u.velocity}, {u.effort}, {u.effort}/{u_unit}, {u_unit}, "
            f"{u.damping}")


def _num(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _circle(robot: Robot) -> dict[str, Any] | None:
    if robot.dof < 2:
        return None
    pair = default_circle_joints(robot)
    radius = default_radius(robot, pair)
    center = default_center(robot, pair, radius)
    return {"joints": [robot.joint_names[k] for k in pair], "radius": radius,
            "center": list(center), "speed": demanding_speed(robot, pair, center, radius, 1.0)}


def format_description(info: dict[str, Any]) -> str:
    """Format the text report of :func:`describe_robot`."""
    unit = info["command_unit"]
    kinds = [j.get("kind", REVOLUTE) for j in info["joints"]]
    mixed = len(set(kinds)) > 1
    q_unit, v_unit, effort, damping = (unit_label(kinds, k) for k in
                                       ("position", "velocity", "effort", "damping"))
    lines = [f"{info['name']}: {info['dof']} controlled joints, u in {unit}, tool frame "
             f"'{info['tool_frame']}'", f"  model: {info['urdf'] or info['spec']}", "",
             f"  {'joint':<22} {'q range' if mixed else f'q range [{q_unit}]':>17} "
             f"{'v max':>6} {'tau_max':>8} {'K':>7} {'u_max':>7} {'F_v':>8} {'f_c+':>7} "
             f"{'f_c-':>7} {'Kp':>8} {'Kv':>6}" + ("  units" if mixed else ""),
             f"  {'':<22} {'':>17} {v_unit:>6} {effort:>8} {effort + '/' + unit:>7} "
             f"{unit:>7} {damping:>8} {effort:>7} {effort:>7} {'1/s2':>8} {'1/s':>6}"]
    if mixed:  # revolute and prismatic joints: each row names its units
        lines.pop()
    for j in info["joints"]:
        rng = ("continuous" if j["lower"] is None else f"{j['lower']:.2f} .. {j['upper']:.2f}")
        lines.append(f"  {j['name']:<22} {rng:>17} {j['velocity_limit']:>6.3g} "
                     f"{j['torque_limit']:>8.4g} {j['command_gain']:>7.4g} "
                     f"{j['command_limit']:>7.4g} {j['viscous']:>8.3g} "
                     f"{j['coulomb_positive']:>7.3g} {j['coulomb_negative']:>7.3g} "
                     f"{j['kp']:>8.0f} {j['kv']:>6.1f}"
                     + (f"  {_row_units(j['kind'], unit)}" if mixed else ""))
    lines += ["", f"  Kp, Kv: the default gains at {info.get('rate', 1000.0):g} Hz "
              "(TrackingGains.for_robot: bandwidth sqrt(7 headroom / M_ii(q0)),",
              "  critically damped; docs/method.md, \"Default gains\")", ""]
    torque_rate = info.get("torque_rate_limit")
    if torque_rate is not None:
        shown = sorted({x for x in torque_rate if x is not None})
        lines += [f"  torque-rate limit: {', '.join(f'{x:g}' for x in shown)} {effort}/s"
                  + (" (some joints: none)" if None in torque_rate else ""), ""]
    names = [j["name"] for j in info["joints"]]
    for label, margin in info["assumption_3_margin"].items():
        worst = int(np.argmin(margin))
        verdict = "holds" if info["assumption_3_holds"][label] else "FAILS"
        lines.append(f"  assumption (3) |g(q)| + f_c < tau_max at {label}: {verdict} "
                     f"(smallest margin {margin[worst]:.3g} {units(kinds[worst]).effort}, "
                     f"joint {names[worst]})")
    circle = info["default_circle"]
    if circle:
        center = ", ".join(f"{c:.3g}" for c in circle["center"])
        radius_unit = unit_label([kinds[names.index(j)] for j in circle["joints"]], "position")
        lines.append(f"  default circle: joints {', '.join(circle['joints'])}, radius "
                     f"{circle['radius']:.3g} {radius_unit}, v0 {circle['speed']:g}, "
                     f"centre [{center}]")
    return "\n".join(lines)
