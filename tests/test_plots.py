"""Figures: files written, axes labelled with units, limits drawn, one colour per controller."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scenarios import robot

import tsctl.plots as plots
from tsctl.exceptions import ConfigError, MissingExtra
from tsctl.scenario import Scenario, build_reference, resolve, run_scenario


@pytest.fixture(scope="module")
def paper_run() -> tuple[dict, Any]:
    """Both controllers on the paper scenario for 2 s, and its reference."""
    scenario = Scenario.paper().replace(duration=2.0)
    resolved = resolve(scenario, robot("citedi_2dof"))
    return run_scenario(scenario), build_reference(resolved, robot("citedi_2dof"))


@pytest.fixture
def figures(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """Capture the figures the plot functions save (still written to disk)."""
    captured: list[Any] = []

    def keep(fig: Any, path: Any) -> Path:
        captured.append(fig)
        fig.savefig(path, dpi=40)
        return Path(path)

    monkeypatch.setattr(plots, "_save", keep)
    return captured


def test_paper_figures_writes_four_pngs(paper_run: tuple, tmp_path: Path) -> None:
    """paper_figures writes commands, errors, joint space and scaling figures as PNG files."""
    results, reference = paper_run
    paths = plots.paper_figures(results, tmp_path / "figs", reference=reference)
    assert [p.name for p in paths] == ["commands.png", "errors.png", "joint_space.png",
                                       "scaling.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
        assert path.stat().st_size > 10_000, path


def test_command_figure_draws_limits_and_units(paper_run: tuple, tmp_path: Path,
                                               figures: list) -> None:
    """Every command panel has +-u_max dashed and a y label in the command unit (V)."""
    results, _ = paper_run
    plots.plot_commands(results, tmp_path / "u.png")
    axes = figures[0].axes
    assert len(axes) == 4  # 2 joints x 2 controllers
    for ax in axes:
        flat = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        levels = sorted(float(np.unique(line.get_ydata())[0]) for line in flat)
        assert levels == [-2.0, 2.0]
        assert ax.get_xlabel() in ("", "time t [s]")
    assert "[V]" in axes[0].get_ylabel() and "[V]" in axes[2].get_ylabel()
    assert {ax.get_title() for ax in axes} >= {"classical", "time-scaling"}


def test_colours_are_the_same_in_every_figure(paper_run: tuple, tmp_path: Path,
                                              figures: list) -> None:
    """A controller's line has one colour in the error, joint-space and scaling figures."""
    results, reference = paper_run
    plots.plot_errors(results, tmp_path / "e.png")
    plots.plot_joint_space(results, tmp_path / "j.png", reference=reference)
    plots.plot_scaling(results, tmp_path / "c.png")
    seen: dict[str, set] = {}
    for fig in figures:
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label().removeprefix("c, ")
                if label in results:
                    seen.setdefault(label, set()).add(line.get_color())
    assert seen == {"classical": {(0.839, 0.153, 0.157)},  # tab:red
                    "time-scaling": {(0.122, 0.467, 0.706)}}  # tab:blue


def test_error_and_joint_space_axes_have_units(paper_run: tuple, tmp_path: Path,
                                               figures: list) -> None:
    """Error panels are labelled in rad over time in s; the joint-space axes in rad."""
    results, reference = paper_run
    plots.plot_errors(results, tmp_path / "e.png")
    plots.plot_joint_space(results, tmp_path / "j.png", reference=reference)
    errors, joint = figures
    assert all("[rad]" in ax.get_ylabel() for ax in errors.axes)
    assert errors.axes[-1].get_xlabel() == "time t [s]"
    ax = joint.axes[0]
    assert "[rad]" in ax.get_xlabel() and "[rad]" in ax.get_ylabel()
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "desired path", "classical", "time-scaling"]


def test_joint_space_rejects_bad_joints(paper_run: tuple, tmp_path: Path) -> None:
    """Joint indices out of range raise ConfigError."""
    with pytest.raises(ConfigError, match="two distinct joint indices"):
        plots.plot_joint_space(paper_run[0], tmp_path / "j.png", joints=(0, 5))


def test_no_results_is_an_error(tmp_path: Path) -> None:
    """Plotting nothing raises ConfigError."""
    with pytest.raises(ConfigError, match="no results"):
        plots.plot_errors({}, tmp_path / "e.png")


def test_other_controllers_get_distinct_colours() -> None:
    """The paper's controllers keep their colours; others get distinct spare ones."""
    colors = plots.controller_colors(["toppra", "classical", "other"])
    assert colors["classical"] == (0.839, 0.153, 0.157)  # tab:red
    assert len(set(colors.values())) == 3


def test_missing_matplotlib_names_the_extra(monkeypatch: pytest.MonkeyPatch,
                                            paper_run: tuple, tmp_path: Path) -> None:
    """Without matplotlib a figure raises MissingExtra naming the 'plots' extra."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtra, match=r"tsctl\[plots\]"):
        plots.plot_errors(paper_run[0], tmp_path / "e.png")
