"""Value checks of the identification's option records: one-line :class:`ConfigError`."""

from __future__ import annotations

import math

from ..exceptions import ConfigError


def number(what: str, value: object, low: float = -math.inf, high: float = math.inf,
           *, low_open: bool = False, integer: bool = False) -> float:
    """``value`` as a finite number in [low, high] (``(low, high]`` with ``low_open``).

    ``integer``: a whole number (an ``int``, not a bool). Anything else is a one-line
    :class:`~tsctl.ConfigError` naming ``what``.
    """
    kind = "an integer" if integer else "a finite number"
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not math.isfinite(float(value)):  # type: ignore[arg-type]
        raise ConfigError(f"{what} must be {kind}, got {value!r}")
    x = float(value)  # type: ignore[arg-type]
    if x < low or x > high or (low_open and x == low):
        left = "(" if low_open else "["
        raise ConfigError(f"{what} must be in {left}{low:g}, {high:g}], got {value!r}")
    return x
