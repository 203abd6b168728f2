r"""Figures of a run, in the roles of the paper's Figs. 4-9 (matplotlib, Agg backend).

Every function takes the results by controller name, as :func:`tsctl.scenario.run_scenario`
returns them, and writes one PNG. One colour per controller, the same in every figure
(:func:`controller_colors`); limits :math:`\pm u^{max}` (40) are dashed black lines.

=====================  ==============================================  ============
file                   content                                         paper
=====================  ==============================================  ============
``commands.png``       commanded :math:`u` and applied sat(u) vs t      Figs. 4, 6
``errors.png``         tracking errors :math:`q_d(\sigma) - q` vs t     Figs. 5, 7
``joint_space.png``    :math:`q_j` vs :math:`q_i`, last 3 s               Fig. 8
``scaling.png``        :math:`c(t)`, :math:`r(t)` and path speed         Fig. 9
``identification.png`` identified vs true :math:`M(q_0)`, and the        (none)
                       margin, over time (runs with ``--adapt``)
``phase_plane.png``    :math:`\dot\sigma` vs :math:`\sigma` with the maximum     (none)
                       velocity curve and the viable sets
=====================  ==============================================  ============

matplotlib is the ``plots`` extra, imported only when a figure is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .colors import RGB
from .colors import controller_colors as shared_colors
from .exceptions import ConfigError, MissingExtra
from .planning.viable import DEFAULT_POINTS
from .reference import Reference
from .result import Result
from .robot.units import REVOLUTE, label, units

DPI = 120


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as error:
        raise MissingExtra("matplotlib", "plots") from error
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def controller_colors(names: Sequence[str]) -> dict[str, RGB]:
    """A colour per controller, the viewer's too (:func:`tsctl.colors.controller_colors`)."""
    return shared_colors(names)


def joint_kinds(result: Result) -> list[str]:
    """Kinds of the result's joints (``tsctl.robot.units``), revolute where not recorded."""
    kinds = list(result.info.get("joint_kinds") or [])
    return kinds if len(kinds) == len(result.joint_names) else [REVOLUTE] * len(
        result.joint_names)


def position_unit(result: Result, i: int) -> str:
    """Unit of joint ``i``'s position and error: rad, or m for a prismatic joint."""
    return units(joint_kinds(result)[i]).position


def command_unit(result: Result, i: int) -> str:
    """Unit of joint ``i``'s command: the result's unit, or N·m / N where u is the effort."""
    kinds = joint_kinds(result)
    if result.command_unit == label(kinds, "effort"):
        return units(kinds[i]).effort
    return result.command_unit


def _check(results: Mapping[str, Result]) -> Result:
    if not results:
        raise ConfigError("no results to plot")
    return next(iter(results.values()))


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)
    return path


def plot_commands(results: Mapping[str, Result], path: str | Path) -> Path:
    r"""Commanded :math:`u` and applied :math:`\mathrm{sat}(u)` against time (Figs. 4, 6).

    One column per controller, one row per joint, :math:`\pm u^{max}` dashed. The
    vertical range shows at most 2.5 :math:`u^{max}`; larger commands leave the panel.
    """
    plt = _pyplot()
    first = _check(results)
    n, limit = len(first.joint_names), np.array(first.command_limit)
    colors = controller_colors(list(results))
    fig, axes = plt.subplots(n, len(results), sharex=True, sharey="row", squeeze=False,
                             figsize=(5.2 * len(results) + 0.8, 1.9 * n + 1.2))
    peak = np.max([np.max(np.abs(r.u), axis=0) for r in results.values()], axis=0)
    span = np.minimum(np.maximum(1.15 * peak, 1.25 * limit), 2.5 * limit)
    for col, (name, res) in enumerate(results.items()):
        for i in range(n):
            ax = axes[i, col]
            ax.plot(res.t, res.u[:, i], color=colors[name], lw=0.7, alpha=0.35,
                    label="commanded u")
            ax.plot(res.t, res.u_applied[:, i], color=colors[name], lw=1.0,
                    label="applied sat(u)")
            for sign in (1, -1):
                ax.axhline(sign * limit[i], color="black", ls="--", lw=0.9,
                           label=r"$\pm u^{max}$" if sign > 0 else None)
            ax.set_ylim(-span[i], span[i])
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(f"$u_{{{i + 1}}}$ [{command_unit(first, i)}]\n"
                              f"{first.joint_names[i]}")
        axes[0, col].set_title(name)
        axes[-1, col].set_xlabel("time t [s]")
    axes[0, -1].legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.suptitle(f"{first.robot}: commanded and applied u (paper Figs. 4, 6)")
    fig.tight_layout()
    return _save(fig, path)


def plot_errors(results: Mapping[str, Result], path: str | Path) -> Path:
    r"""Tracking errors :math:`e_i = q_{d,i}(\sigma) - q_i` [rad, m] against time (Figs. 5, 7)."""
    plt = _pyplot()
    first = _check(results)
    n = len(first.joint_names)
    colors = controller_colors(list(results))
    fig, axes = plt.subplots(n, 1, sharex=True, squeeze=False, figsize=(8.5, 1.8 * n + 1.2))
    for i in range(n):
        ax = axes[i, 0]
        for name, res in results.items():
            ax.plot(res.t, res.e[:, i], color=colors[name], lw=1.0, label=name)
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_ylabel(f"$e_{{{i + 1}}}$ [{position_unit(first, i)}]\n"
                      f"{first.joint_names[i]}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time t [s]")
    fig.suptitle(fr"{first.robot}: tracking errors $q_d(\sigma) - q$ (paper Figs. 5, 7)")
    fig.tight_layout()
    return _save(fig, path)


def _desired(results: Mapping[str, Result], reference: Reference | None, last: float,
             joints: tuple[int, int]) -> np.ndarray:
    first = next(iter(results.values()))
    if reference is None:
        return first.q_ref[first.window_mask(last)][:, list(joints)]
    if reference.finite:
        s = np.linspace(reference.timing.s_start, reference.s_end, 2000)
    else:
        t_end = max(res.t[-1] for res in results.values())
        s_lo = reference.timing.evaluate(max(t_end - last, 0.0))[0]
        s = np.linspace(s_lo, reference.timing.evaluate(t_end)[0], 4000)
    return reference.path.positions(s)[:, list(joints)]


def plot_joint_space(results: Mapping[str, Result], path: str | Path, last: float = 3.0,
                     joints: tuple[int, int] = (0, 1), reference: Reference | None = None
                     ) -> Path:
    """:math:`q_j` against :math:`q_i` over the last ``last`` seconds (Fig. 8).

    The desired path is drawn from ``reference`` if given, else from the first
    result's reference signal; then each controller's measured motion.
    """
    plt = _pyplot()
    first = _check(results)
    i, j = joints
    if not (0 <= i < len(first.joint_names) and 0 <= j < len(first.joint_names) and i != j):
        raise ConfigError(f"joints {joints} must be two distinct joint indices below "
                          f"{len(first.joint_names)}")
    colors = controller_colors(list(results))
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    desired = _desired(results, reference, last, joints)
    ax.plot(desired[:, 0], desired[:, 1], color="black", lw=1.6, label="desired path")
    for name, res in results.items():
        mask = res.window_mask(last)
        ax.plot(res.q[mask, i], res.q[mask, j], color=colors[name], lw=1.1,
                ls="--" if name == "classical" else "-", label=name)
    names = first.joint_names
    ax.set_xlabel(f"$q_{{{i + 1}}}$ ({names[i]}) [{position_unit(first, i)}]")
    ax.set_ylabel(f"$q_{{{j + 1}}}$ ({names[j]}) [{position_unit(first, j)}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{first.robot}: $q_{{{j + 1}}}$ vs $q_{{{i + 1}}}$, last {last:g} s "
                 "(paper Fig. 8)")
    fig.tight_layout()
    return _save(fig, path)


def plot_scaling(results: Mapping[str, Result], path: str | Path) -> Path:
    r"""Time-scaling factor :math:`c(t)` and reference :math:`r(t)` (Fig. 9), path speed.

    Top: :math:`c` (solid) and :math:`r` (dotted) of each controller (the classical
    controller keeps :math:`c = 1`); shaded where the bounds (20)-(21) crossed. Bottom:
    path speed :math:`\dot\sigma` [1/s], the nominal :math:`\dot s` for the classical.
    """
    plt = _pyplot()
    first = _check(results)
    colors = controller_colors(list(results))
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8.5, 6.0),
                                      gridspec_kw={"height_ratios": [3, 2]})
    for name, res in results.items():
        top.plot(res.t, res.c, color=colors[name], lw=1.3, label=f"c, {name}")
        if np.any(res.r != res.c):
            top.plot(res.t, res.r, color=colors[name], lw=1.0, ls=":", label=f"r, {name}")
        if np.any(res.crossed):
            top.fill_between(res.t, 0, 1, where=res.crossed, color=colors[name], alpha=0.12,
                             lw=0, transform=top.get_xaxis_transform(),
                             label=f"bounds crossed, {name}")
        bottom.plot(res.t, res.sigma_dot, color=colors[name], lw=1.0, label=name)
    top.set_ylabel("time-scaling factor c [-]")
    top.grid(alpha=0.3)
    top.legend(loc="lower left", fontsize=8)
    bottom.set_ylabel(r"path speed $\dot\sigma$ [1/s]")
    bottom.set_xlabel("time t [s]")
    bottom.grid(alpha=0.3)
    bottom.legend(loc="lower right", fontsize=8)
    fig.suptitle(f"{first.robot}: time-scaling factor c(t) (paper Fig. 9)")
    fig.tight_layout()
    return _save(fig, path)


def plot_identification(results: Mapping[str, Result], estimate: Any, plant: Any,
                        path: str | Path) -> Path:
    r"""Identified against the plant's :math:`M(q_0)` (diagonal entries) and the margin.

    For every adaptive result, at the model update times: :math:`\hat M_{ii}(q_0)` of
    the identified θ (solid) against the plant's :math:`M_{ii}(q_0)` (dashed black),
    :math:`q_0` the run's first configuration; below, the largest relative error
    :math:`\max|\hat M - M| / \max|M|` at :math:`q_0` and the margin μ in use.
    ``estimate`` and ``plant`` are the :class:`~tsctl.Robot` of the run.
    """
    import pinocchio as pin

    plt = _pyplot()
    adaptive = {k: r for k, r in results.items() if r.adaptation}
    first = _check(adaptive)
    colors = controller_colors(list(results))
    q0 = plant.pin_q(first.q[0])
    true_m = pin.crba(plant.model, plant.model.createData(), q0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot([], [], "k--", label="plant")
    for i in range(true_m.shape[0]):
        top.axhline(true_m[i, i], color="k", ls="--", lw=0.8)
    twin = bottom.twinx()
    for name, res in adaptive.items():
        a = res.adaptation
        m_hat = np.array([_mass(estimate.model, th, q0) for th in a["theta"]])
        top.plot(a["t"], m_hat[:, range(true_m.shape[0]), range(true_m.shape[0])],
                 color=colors[name], lw=1.2)
        top.plot([], [], color=colors[name], label=name)
        err = np.abs(m_hat - true_m).max(axis=(1, 2)) / np.abs(true_m).max()
        bottom.semilogy(a["t"], np.maximum(err, 1e-6), color=colors[name], label=name)
        twin.plot(a["t"], a["margin"], color=colors[name], ls=":", lw=1.0)
    top.set_ylabel("M_ii(q0) [kg·m²]")
    top.legend(fontsize=8)
    bottom.set_ylabel("max|M̂ − M| / max|M| at q0")
    twin.set_ylabel("margin μ (dotted)")
    bottom.set_xlabel("t [s]")
    fig.suptitle(f"{first.robot}: identified vs true mass matrix")
    fig.tight_layout()
    return _save(fig, path)


def _mass(model: Any, theta: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:math:`M(q)` of ``model`` with the dynamic parameters θ."""
    import pinocchio as pin

    from .identification import model_with

    identified = model_with(model, theta)
    return np.array(pin.crba(identified, identified.createData(), q))


def viable_sets(robot: Any, reference: Reference, margin: float,
                points: int = DEFAULT_POINTS) -> dict[str, Any]:
    r"""The viable sets of ``reference``'s path for ``robot`` at :math:`\mu = 1` and ``margin``.

    For :func:`plot_phase_plane`; empty if the path is not viable at the full limits.
    """
    from .planning.viable import ViableSet

    s0, path = reference.timing.s_start, reference.path
    try:
        full = ViableSet(robot, path, s0, None if path.periodic else reference.s_end,
                         margin=1.0, points=points)
    except ConfigError:  # e.g. a periodic path without a known period
        return {}
    if not full.feasible:
        return {}
    sets = {"viable set, μ = 1": full}
    if margin < 1.0:
        sets[f"viable set, μ = {margin:g}"] = ViableSet(
            robot, path, s0, None if path.periodic else reference.s_end, margin=margin,
            points=points)
    return sets


def plot_phase_plane(results: Mapping[str, Result], sets: Mapping[str, Any],
                     path: str | Path) -> Path:
    r"""Phase plane :math:`\dot\sigma` against :math:`\sigma` (modulo the period).

    The maximum velocity curve and the viable sets :math:`\sqrt{X(\sigma)}` of ``sets``
    (label -> :class:`tsctl.planning.ViableSet`, the first one's MVC drawn dashed), and
    each controller's :math:`(\sigma, \dot\sigma)`.
    """
    plt = _pyplot()
    first = _check(results)
    colors = controller_colors(list(results))
    fig, ax = plt.subplots(figsize=(8.5, 5.0))
    lead = next(iter(sets.values()))
    ax.plot(lead.grid, np.sqrt(np.maximum(lead.x_mvc, 0)), color="black", ls="--", lw=1.0,
            label="maximum velocity curve, μ = 1")
    for (name, vs), shade in zip(sets.items(), ("0.55", "0.25", "0.1"), strict=False):
        ax.plot(vs.grid, np.sqrt(np.maximum(vs.x_max, 0)), color=shade, lw=1.6, label=name)
    s0, length = lead.grid[0], lead.grid[-1] - lead.grid[0]
    for name, res in results.items():
        sigma = res.sigma.astype(float)
        if lead.periodic:
            sigma = s0 + np.mod(sigma - s0, length)
            sigma[1:][np.diff(sigma) < 0] = np.nan  # no line across the wrap
        ax.plot(sigma, res.sigma_dot, color=colors[name], lw=0.9, label=name)
    ax.set_xlabel(r"path parameter $\sigma$" + (" (modulo one period)" if lead.periodic
                                                 else ""))
    ax.set_ylabel(r"path speed $\dot\sigma$ [1/s]")
    top = max([float(np.sqrt(np.max(vs.x_max))) for vs in sets.values()]
              + [float(np.max(res.sigma_dot)) for res in results.values()])
    ax.set_ylim(0, 1.4 * top)  # the MVC rises far above where a motion can go
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{first.robot}: phase plane, the viable set and each run")
    fig.tight_layout()
    return _save(fig, path)


def paper_figures(results: Mapping[str, Result], out_dir: str | Path, *,
                  joints: tuple[int, int] = (0, 1), last: float = 3.0,
                  reference: Reference | None = None,
                  sets: Mapping[str, Any] | None = None) -> list[Path]:
    """Write the figures above into ``out_dir``; return their paths.

    ``sets``: viable sets for ``phase_plane.png`` (:func:`viable_sets`); none, no figure.
    """
    out = Path(out_dir)
    paths = [plot_commands(results, out / "commands.png"),
             plot_errors(results, out / "errors.png")]
    first = _check(results)
    if len(first.joint_names) >= 2:
        paths.append(plot_joint_space(results, out / "joint_space.png", last=last,
                                      joints=joints, reference=reference))
    paths.append(plot_scaling(results, out / "scaling.png"))
    if sets:
        paths.append(plot_phase_plane(results, sets, out / "phase_plane.png"))
    return paths
