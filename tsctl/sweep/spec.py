"""The records of a sweep: its axes, its random samples and the runs they expand to.

A sweep is a base scenario, values set for every run (``[set]``), grid axes crossed as a
product (``[axes]``), axes varied together (``[zip]``) and seeded random samples
(``[random]``), crossed with the grid. Each combination of values is a *point*; each
point is run once per controller. These records hold no operation: :mod:`.parse` reads
them, :mod:`.expand` expands them into :class:`Run` records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

CONTROLLER_KEY = "controller"
"""The axis key naming the controller of a run (``run.controllers`` is not an axis)."""

DISTRIBUTIONS = ("uniform", "normal", "log_uniform")
"""Random-axis distributions: ``uniform = [low, high]``, ``normal = [mean, std]``,
``log_uniform = [low, high]`` (log of the value uniform, ``0 < low < high``)."""


@dataclass(frozen=True)
class Distribution:
    """A random axis: ``kind`` (one of :data:`DISTRIBUTIONS`) with parameters ``a``, ``b``."""

    key: str
    kind: str
    a: float
    b: float


@dataclass(frozen=True)
class Success:
    """What a successful run is.

    A run succeeds when it finished (status ``ok``), no joint saturated after
    ``startup`` seconds, its RMS tracking error is below ``rms`` [rad] and, if
    ``velocity_ratio`` is set, no joint's speed exceeded that many times its limit
    (``max_velocity_ratio``), and if ``final_error`` is set [rad], the error at its end
    (a move's distance to its goal) is within it.
    """

    startup: float = 1.0  # [s]
    rms: float = 0.05  # [rad]
    velocity_ratio: float | None = None  # [-] of the joint speed limits
    final_error: float | None = None  # [rad] at the run's last step


@dataclass(frozen=True)
class SweepSpec:
    """A sweep file, checked.

    Attributes
    ----------
    name:
        Sweep name (default: the file's stem).
    scenario:
        Path of the base scenario file, ``None`` for the paper's experiment.
    seed:
        Seed of the random samples and of every run's seed.
    fixed:
        ``[set]``: scenario key (``"section.key"``) to value, the same for every run.
    axes:
        ``[axes]``: key to its list of values, crossed as a product, in file order.
    zipped:
        ``[zip]``: keys whose value lists (equal lengths) vary together, as one axis.
    samples:
        ``[random] n``: number of random samples (0: none).
    random:
        ``[random]``: the random axes.
    success:
        The success criterion of the views.
    seed_key:
        Scenario key that receives each run's seed (e.g. a noise seed), or ``None``.
    base_dir:
        Folder of the sweep file (relative scenario paths start there).
    """

    name: str = "sweep"
    scenario: Path | None = None
    seed: int = 0
    fixed: tuple[tuple[str, Any], ...] = ()
    axes: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    zipped: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    samples: int = 0
    random: tuple[Distribution, ...] = ()
    success: Success = field(default_factory=Success)
    seed_key: str | None = None
    base_dir: Path | None = None

    @property
    def axis_keys(self) -> tuple[str, ...]:
        """Every varied key: grid axes, zipped axes, random axes, in that order."""
        return (tuple(k for k, _ in self.axes) + tuple(k for k, _ in self.zipped)
                + tuple(d.key for d in self.random))


@dataclass(frozen=True)
class Run:
    """One run of a sweep: one point's values and one controller.

    Attributes
    ----------
    index:
        Position in the sweep's expansion (the table is sorted by it).
    run_id:
        Hash of everything that defines the run (stable across sessions: resume key).
    point:
        Index of the point (the values without the controller).
    sample:
        Index of the random sample (``-1`` without random axes).
    controller:
        Controller name.
    values:
        Axis key to value, in :attr:`SweepSpec.axis_keys` order (controller excluded).
    seed:
        The run's seed (the same for every controller of a point).
    scenario:
        The run's scenario in the TOML layout (base, ``[set]`` and values applied).
    """

    index: int
    run_id: str
    point: int
    sample: int
    controller: str
    values: tuple[tuple[str, Any], ...]
    seed: int
    scenario: dict[str, Any] = field(compare=False, repr=False)
