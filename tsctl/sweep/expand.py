"""Expanding a sweep into its runs: grid × zip × random samples, then × controllers.

The points are the product of the ``[axes]`` values (file order, the last key varying
fastest), crossed with the rows of ``[zip]`` and with the ``[random]`` samples; every
point runs once per controller (the ``controller`` axis, else the base scenario's
controllers). Random samples come from ``numpy.random.default_rng(seed)``, one
distribution after the other in file order, so the expansion is a pure function of the
sweep file. A run's seed is drawn from ``SeedSequence([seed, point])``: the controllers
of a point share it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from typing import Any

import numpy as np

from ..scenario import HardwareSpec, Scenario, drop_dependents, from_toml
from .parse import check_sweep_size
from .spec import CONTROLLER_KEY, Distribution, Run, SweepSpec


def base_scenario(spec: SweepSpec) -> Scenario:
    """The sweep's base scenario: its file, or the paper's experiment.

    A sweep simulates: the ``[hardware]`` table of a file (a robot run's ``scenario.toml``)
    is left out, so that the runs simulate that scenario and never drive the arm.
    """
    if spec.scenario is None:
        return Scenario.paper()
    return from_toml(spec.scenario).replace(hardware=HardwareSpec())


def expand(spec: SweepSpec, base: Scenario | None = None) -> list[Run]:
    """Every run of ``spec``, in table order (see the module docstring)."""
    base = base if base is not None else base_scenario(spec)
    data = _plain(base.to_dict())
    fixed = dict(spec.fixed)
    grid = [(k, v) for k, v in spec.axes if k != CONTROLLER_KEY]
    controllers = _controllers(spec, base)
    check_sweep_size(spec, len(controllers))  # the base scenario's controllers counted
    zipped = [(k, v) for k, v in spec.zipped if k != CONTROLLER_KEY]
    zip_rows = list(zip(*(v for _, v in spec.zipped), strict=True)) or [()]
    samples = sample(spec)
    runs: list[Run] = []
    point = 0
    for grid_values in itertools.product(*(v for _, v in grid)):
        for zip_row in zip_rows:
            row = dict(zip((k for k, _ in spec.zipped), zip_row, strict=True))
            for k, drawn in enumerate(samples or [{}]):
                values = {**dict(zip((k for k, _ in grid), grid_values, strict=True)),
                          **{key: row[key] for key, _ in zipped}, **drawn}
                names = [row[CONTROLLER_KEY]] if CONTROLLER_KEY in row else controllers
                seed = int(np.random.SeedSequence([spec.seed, point]).generate_state(1)[0])
                for name in names:
                    runs.append(_run(spec, data, fixed, values, name, len(runs), point,
                                     k if samples else -1, seed))
                point += 1
    return runs


def sample(spec: SweepSpec) -> list[dict[str, float]]:
    """The ``[random]`` samples: ``n`` dictionaries of key to value (empty without axes)."""
    if not spec.random:
        return []
    rng = np.random.default_rng(spec.seed)
    columns = {d.key: _draw(rng, d, spec.samples) for d in spec.random}
    return [{key: float(column[i]) for key, column in columns.items()}
            for i in range(spec.samples)]


def _draw(rng: np.random.Generator, d: Distribution, n: int) -> np.ndarray:
    if d.kind == "uniform":
        return rng.uniform(d.a, d.b, n)
    if d.kind == "normal":
        return rng.normal(d.a, d.b, n)
    return np.exp(rng.uniform(math.log(d.a), math.log(d.b), n))  # log_uniform


def _controllers(spec: SweepSpec, base: Scenario) -> list[str]:
    """The grid's controllers: the axis, the ``[set]`` value, or the base scenario's."""
    axes = dict(spec.axes)
    if CONTROLLER_KEY in axes:
        return list(axes[CONTROLLER_KEY])
    fixed = dict(spec.fixed)
    if CONTROLLER_KEY in fixed:
        return list(fixed[CONTROLLER_KEY])
    return list(base.controllers)


def _run(spec: SweepSpec, data: dict[str, Any], fixed: dict[str, Any],
         values: dict[str, Any], controller: str, index: int, point: int, sample_index: int,
         seed: int) -> Run:
    """One run's record: its scenario in the TOML layout and its identifying hash."""
    scenario = copy.deepcopy(data)
    overrides = {k: v for k, v in {**fixed, **values}.items() if k != CONTROLLER_KEY}
    drop_dependents(scenario, overrides)  # a new robot or path kind: as tsctl run builds it
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        scenario.setdefault(section, {})[name] = copy.deepcopy(value)
    if spec.seed_key is not None:
        section, _, name = spec.seed_key.partition(".")
        scenario.setdefault(section, {})[name] = seed
    scenario.setdefault("run", {})["controllers"] = [controller]
    ordered = tuple((key, values[key]) for key in spec.axis_keys if key in values)
    text = json.dumps({"scenario": scenario, "seed": seed}, sort_keys=True)
    run_id = hashlib.sha256(text.encode()).hexdigest()[:16]
    return Run(index, run_id, point, sample_index, controller, ordered, seed, scenario)


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists (the TOML layout), for hashing and pickling alike."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
