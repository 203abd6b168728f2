"""Reading a sweep file: every key and value checked, errors in one line naming the key.

The layout (``docs/sweeps.md``)::

    name = "mass"                      # optional; default: the file's stem
    scenario = "paper.toml"            # optional; default: the paper's experiment
    seed = 7                           # seeds the random samples and every run
    seed_key = "sensing.seed"          # optional: the scenario key given each run's seed
    [set]                              # scenario keys, the same for every run
    "run.duration" = 2.0
    [axes]                             # a grid: one run per combination (product)
    "model_error.mass_scale" = { start = 0.5, stop = 2.0, num = 7 }
    controller = ["classical", "time-scaling"]
    [zip]                              # lists of one length, varied together
    "gains.kp" = [50.0, 70.0]
    "gains.kv" = [3.0, 3.5]
    [random]                           # n seeded samples, crossed with the grid
    n = 20
    "model_error.payload_mass" = { uniform = [0.0, 0.5] }
    [success]                          # for the views
    startup = 1.0                      # [s] saturation before this is allowed
    rms = 0.05                         # [rad] RMS error below this
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..run_size import MAX_RUNS, RUN_BYTES, check_count, check_memory
from ..scenario import expand_controllers
from ..scenario import spec as layout
from ..scenario.toml import (
    check_keys,
    existing_file,
    finite,
    folder_name,
    number,
    read_toml,
    text,
)
from .spec import CONTROLLER_KEY, DISTRIBUTIONS, Distribution, Success, SweepSpec

SWEEP_FILE = "sweep.toml"  # the copy of its sweep file a sweep folder keeps
TOP_KEYS = ("name", "scenario", "seed", "seed_key", "set", "axes", "zip", "random", "success")
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    **{section: getattr(layout, f"{section.upper()}_KEYS") for section in layout.SECTIONS
       if hasattr(layout, f"{section.upper()}_KEYS")},
    "path": ("kind",) + tuple(dict.fromkeys(k for ks in layout.PATH_KINDS.values() for k in ks)),
    "timing": ("kind",) + layout.timing_keys(None),
    "gains": layout.GAIN_KEYS,
    "model_error": layout.ERROR_KEYS,
    "run": tuple(k for k in layout.RUN_KEYS if k != "controllers"),
}
"""Keys a sweep may set or vary, by scenario section: the scenario file format's tables
(``tsctl.scenario.spec``). A section without a table here accepts any key; the scenario
parser checks it when the runs are built."""
SEED_KEYS = tuple(f"{section}.{key}" for section, keys in SECTION_KEYS.items() for key in keys
                  if key == "seed" or key.endswith("_seed"))
"""The scenario keys that hold an integer seed: those ``seed_key`` may name."""


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check the sweep file at ``path``.

    Parameters
    ----------
    path:
        The sweep's TOML file (``~`` expanded); relative file names in it start at its
        folder, and its name defaults to the file's stem.
    """
    path = Path(path).expanduser()
    if path.is_dir():
        hint = (f"{path} is the folder of a sweep; to complete it: tsctl sweep "
                f"{path / SWEEP_FILE} --out {path} --resume" if (path / SWEEP_FILE).is_file()
                else "give the sweep file: tsctl sweep SWEEP.toml")
        raise ConfigError(f"sweep file {path} is a folder, not a file: {hint}")
    if not path.is_file():
        raise ConfigError(f"sweep file {path} does not exist")
    try:
        data = read_toml(path)
    except ConfigError as error:
        raise ConfigError(str(error).replace("scenario file", "sweep file", 1)) from None
    return parse_sweep(data, base_dir=path.resolve().parent, default_name=path.stem)


def parse_sweep(data: Mapping[str, Any], *, base_dir: Path | None = None,
                default_name: str = "sweep") -> SweepSpec:
    """Check the nested mapping of a sweep file (see the module docstring)."""
    check_keys(data, TOP_KEYS, "")
    for table in ("set", "axes", "zip", "random", "success"):
        if not isinstance(data.get(table, {}), Mapping):
            raise ConfigError(f"[{table}] must be a table")
    fixed = tuple((_key("set", k), _fixed(k, v)) for k, v in data.get("set", {}).items())
    axes = tuple((_key("axes", k), _values("axes", k, v)) for k, v in data.get("axes", {}).items())
    zipped = tuple((_key("zip", k), _values("zip", k, v)) for k, v in data.get("zip", {}).items())
    _check_zip(zipped)
    samples, random = _random(data.get("random", {}))
    spec = SweepSpec(
        name=_name(data.get("name"), default_name),
        scenario=_scenario(data.get("scenario"), base_dir),
        seed=int(number("seed", data.get("seed", 0), strict=False, integer=True)),
        fixed=fixed, axes=axes, zipped=zipped, samples=samples, random=random,
        success=_success(data.get("success", {})),
        seed_key=_seed_key(data["seed_key"]) if "seed_key" in data else None,
        base_dir=base_dir,
    )
    _check_repeats(spec)
    check_sweep_size(spec)
    return spec


def check_sweep_size(spec: SweepSpec, controllers: int | None = None) -> None:
    """Refuse, before it is expanded, a sweep too large to expand or to wait for.

    That is more than :data:`~tsctl.run_size.MAX_RUNS` runs, or an expansion that would
    not fit in memory.

    ``controllers``: the runs per point (the base scenario's controllers); by default
    the ``controller`` axis or ``[set]`` value, else one.
    """
    sizes = [(key, len(values)) for key, values in spec.axes]
    if spec.zipped:
        sizes.append(("[zip]", len(spec.zipped[0][1])))
    if spec.samples:
        sizes.append(("[random] n", spec.samples))
    if controllers is None and CONTROLLER_KEY in dict(spec.fixed):
        controllers = len(dict(spec.fixed)[CONTROLLER_KEY])
    if controllers is not None and CONTROLLER_KEY not in dict(spec.axes):
        sizes.append(("controllers", controllers))
    total = math.prod(n for _, n in sizes)
    detail = " x ".join(f"{n} ({key})" for key, n in sizes)
    if total > MAX_RUNS:
        raise ConfigError(f"the sweep has {total:.3g} runs ({detail}), more than "
                          f"{MAX_RUNS:.0e}: give its axes fewer values, or split it into "
                          "several sweeps")
    check_memory(f"the sweep's {total} runs ({detail})", total * RUN_BYTES,
                 "give its axes fewer values, or split it into several sweeps")


def _key(table: str, key: Any) -> str:
    """Check a scenario key ``section.key`` (or ``controller``) of table ``table``."""
    where = table if table == "seed_key" else f"[{table}] \"{key}\""
    if not isinstance(key, str):
        raise ConfigError(f"{where} must name a scenario key, got {key!r}")
    if key == CONTROLLER_KEY and table in ("set", "axes", "zip"):
        return key
    section, _, name = key.partition(".")
    if key == "run.controllers":
        raise ConfigError(f"{where}: vary or set 'controller' (one per run), not "
                          "'run.controllers'")
    if section == "hardware":
        raise ConfigError(f"{where}: a sweep simulates its runs; [hardware] keys drive a robot "
                          "(tsctl run --robot-host)")
    if not name or section not in layout.SECTIONS:
        raise ConfigError(f"{where}: unknown key '{key}'; keys are 'section.key' with a "
                          f"section among {', '.join(layout.SECTIONS)}, or '{CONTROLLER_KEY}'")
    valid = SECTION_KEYS.get(section)
    if valid is not None and name not in valid:
        try:
            check_keys({name: None}, valid, section)
        except ConfigError as error:
            raise ConfigError(f"{where}: {error}") from None
    return key


def _name(value: Any, stem: str) -> str:
    """The sweep's name: it names ``runs/<name>-sweep``, so it must stay one folder there."""
    if value is not None:
        return folder_name("name", text("name", value))
    try:
        return folder_name("name", stem)
    except ConfigError:
        raise ConfigError(f"the sweep file's stem {stem!r}, its default name, cannot name its "
                          "folder runs/<name>-sweep: set name = \"...\" in the file (no '/', "
                          "'\\', '..' or leading '.')") from None


def _seed_key(key: Any) -> str:
    """``seed_key``: a scenario key that holds an integer seed (:data:`SEED_KEYS`)."""
    if key not in SEED_KEYS:
        raise ConfigError(f"seed_key must name a scenario key that holds an integer seed "
                          f"({', '.join(SEED_KEYS)}), got {key!r}: each run's seed (a large "
                          "integer) would otherwise become that value")
    return str(key)


def _no_nan(where: str, value: Any) -> Any:
    """``value``, unless a number in it (lists and tables too) is NaN or infinite."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where}: {value!r} is not a finite number, which no scenario key "
                          "takes; give finite values")
    if isinstance(value, (list, tuple)):
        for item in value:
            _no_nan(where, item)
    if isinstance(value, Mapping):
        for item in value.values():
            _no_nan(where, item)
    return value


def _fixed(key: str, value: Any) -> Any:
    """A ``[set]`` value; ``controller`` becomes its tuple of names (aliases expanded)."""
    if key != CONTROLLER_KEY:
        return _no_nan(f"[set] \"{key}\"", value)
    names = value if isinstance(value, list) else [value]
    if not names or not all(isinstance(v, str) for v in names):
        raise ConfigError(f"[set] \"{key}\" must name controllers, got {value!r}")
    return expand_controllers(names, key=f"[set] \"{key}\"")


def _values(table: str, key: str, value: Any) -> tuple[Any, ...]:
    """An axis's values: a non-empty list, or a range ``{start, stop, num | step}``."""
    where = f"[{table}] \"{key}\""
    values: tuple[Any, ...]
    if isinstance(value, Mapping):
        values = _range(where, value)
    elif isinstance(value, list):
        values = tuple(value)
    else:
        raise ConfigError(f"{where} must be a list of values or a range "
                          f"{{ start, stop, num }}, got {value!r}")
    if not values:
        raise ConfigError(f"{where}: the axis is empty")
    _no_nan(where, values)
    if key == CONTROLLER_KEY:
        if not all(isinstance(v, str) for v in values):
            raise ConfigError(f"{where} must list controller names")
        if table == "zip":  # paired with the other zipped axes: one name each, repeats kept
            for v in values:
                if len(expand_controllers([str(v)], key=where)) != 1:
                    raise ConfigError(f"{where}: '{v}' stands for several controllers; a "
                                      "zipped axis names one controller per entry")
            return tuple(expand_controllers([str(v)], key=where)[0] for v in values)
        values = expand_controllers([str(v) for v in values], key=where)
    return values


def _range(where: str, table: Mapping[str, Any]) -> tuple[float, ...]:
    """``{start, stop, num}`` (``num`` values, ends included) or ``{start, stop, step}``."""
    check_keys(table, ("start", "stop", "num", "step"), where.strip("[]"))
    if "start" not in table or "stop" not in table or ("num" in table) == ("step" in table):
        raise ConfigError(f"{where}: a range needs start, stop and one of num or step")
    start, stop = finite(f"{where} start", table["start"]), finite(f"{where} stop",
                                                                    table["stop"])
    fix = f"a sweep holds at most {MAX_RUNS:.0e} runs: give fewer values, or split the sweep"
    if "num" in table:
        num = int(number(f"{where} num", table["num"], minimum=1, strict=False, integer=True))
        check_count(f"{where}: the range's num", num, MAX_RUNS, fix)
        grid: np.ndarray = np.linspace(start, stop, num)
    else:
        step = finite(f"{where} step", table["step"])
        count = (stop - start) / step if step != 0 else -1.0
        if not (step != 0 and count >= 0):
            raise ConfigError(f"{where}: step {step:g} does not lead from {start:g} to "
                              f"{stop:g}")
        check_count(f"{where}: the number of values from {start:g} to {stop:g} in steps of "
                    f"{step:g}", count + 1, MAX_RUNS, fix)
        grid = start + step * np.arange(int(math.floor(count + 1e-9)) + 1)
    return tuple(float(f"{x:.12g}") for x in grid)


def _check_zip(zipped: tuple[tuple[str, tuple[Any, ...]], ...]) -> None:
    """Zipped axes must have one length."""
    lengths = {key: len(values) for key, values in zipped}
    if len(set(lengths.values())) > 1:
        first = next(iter(lengths))
        for key, n in lengths.items():
            if n != lengths[first]:
                raise ConfigError(f"[zip] \"{key}\" has {n} values but \"{first}\" has "
                                  f"{lengths[first]}: zipped axes need one length")


def _random(table: Mapping[str, Any]) -> tuple[int, tuple[Distribution, ...]]:
    """``[random]``: the sample count ``n`` and the distributions."""
    axes = {k: v for k, v in table.items() if k != "n"}
    if not axes:
        if "n" in table:
            raise ConfigError("[random] n is given but no random axis")
        return 0, ()
    if "n" not in table:
        raise ConfigError("[random] needs n, the number of samples")
    n = int(number("[random] n", table["n"], minimum=1, strict=False, integer=True))
    check_count("[random] n", n, MAX_RUNS, f"a sweep holds at most {MAX_RUNS:.0e} runs: "
                "draw fewer samples, or split the sweep")
    return n, tuple(_distribution(_key("random", k), v) for k, v in axes.items())


def _distribution(key: str, value: Any) -> Distribution:
    """One random axis: ``{ uniform = [a, b] }``, ``{ normal = [m, s] }``, ``{ log_uniform }``."""
    where = f"[random] \"{key}\""
    if not (isinstance(value, Mapping) and len(value) == 1):
        raise ConfigError(f"{where} must be one distribution, e.g. {{ uniform = [0.0, 1.0] }}; "
                          f"distributions: {', '.join(DISTRIBUTIONS)}")
    (kind, params), = value.items()
    if kind not in DISTRIBUTIONS:
        raise ConfigError(f"{where}: unknown distribution '{kind}'; valid: "
                          f"{', '.join(DISTRIBUTIONS)}")
    if not (isinstance(params, list) and len(params) == 2):
        raise ConfigError(f"{where}: {kind} takes two numbers, got {params!r}")
    a, b = (finite(f"{where} {kind}", p) for p in params)
    if kind == "normal" and not b > 0:
        raise ConfigError(f"{where}: normal = [mean, std] needs std > 0, got {b:g}")
    if kind == "uniform" and not a < b:
        raise ConfigError(f"{where}: uniform = [low, high] needs low < high, got [{a:g}, {b:g}]")
    if kind == "log_uniform" and not 0 < a < b:
        raise ConfigError(f"{where}: log_uniform = [low, high] needs 0 < low < high, got "
                          f"[{a:g}, {b:g}]")
    return Distribution(key, kind, a, b)


def _success(table: Mapping[str, Any]) -> Success:
    check_keys(table, ("startup", "rms", "velocity_ratio", "final_error"), "success")
    default = Success()
    startup = table.get("startup", default.startup)
    rms = table.get("rms", default.rms)
    ratio = table.get("velocity_ratio")
    if not (finite("success.startup", startup) >= 0):
        raise ConfigError(f"success.startup must be >= 0 s, got {startup!r}")
    if not (finite("success.rms", rms) > 0):
        raise ConfigError(f"success.rms must be > 0 rad, got {rms!r}")
    if ratio is not None and not (finite("success.velocity_ratio", ratio) > 0):
        raise ConfigError(f"success.velocity_ratio must be > 0 (a multiple of the joint "
                          f"speed limits), got {ratio!r}")
    final = table.get("final_error")
    if final is not None and not (finite("success.final_error", final) > 0):
        raise ConfigError(f"success.final_error must be > 0 rad, got {final!r}")
    return Success(float(startup), float(rms), None if ratio is None else float(ratio),
                   None if final is None else float(final))


def _scenario(value: Any, base_dir: Path | None) -> Path | None:
    if value is None:
        return None
    return Path(existing_file("scenario", value, base_dir))  # a folder or missing: refused


def _check_repeats(spec: SweepSpec) -> None:
    """A key may appear in only one of [set], [axes], [zip], [random]."""
    seen: dict[str, str] = {}
    tables = [("set", [k for k, _ in spec.fixed]), ("axes", [k for k, _ in spec.axes]),
              ("zip", [k for k, _ in spec.zipped]), ("random", [d.key for d in spec.random])]
    for table, keys in tables:
        for key in keys:
            if key in seen:
                raise ConfigError(f"[{table}] \"{key}\" is also in [{seen[key]}]: give each "
                                  "key in one table")
            seen[key] = table
    if spec.seed_key is not None and spec.seed_key in seen:
        raise ConfigError(f"seed_key \"{spec.seed_key}\" is also in [{seen[spec.seed_key]}]")
