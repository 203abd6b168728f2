"""Controllers by name: the name → factory registry that scenarios and ``tsctl run`` use.

:func:`controller_names` lists :data:`tsctl.control.CONTROLLERS`, so a controller added
to that registry is runnable from scenarios and ``tsctl run --controller NAME`` at once.
:func:`make_controller` builds one: a factory registered with
:func:`register_controller` if there is one, else the registry's class called as
``cls(robot, reference, gains=TrackingGains, scaling=ScalingGains, rate=Hz)``, passing
only the keywords its constructor accepts. A controller kind whose constructor needs
more registers a factory ``f(robot, reference, scenario) -> Controller``.

This module sits below both the parser (:mod:`tsctl.scenario.parse` checks names with
:func:`expand_controllers`) and the runner (:mod:`tsctl.scenario.run` builds them).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any, cast

from ..control import CONTROLLERS, Controller, LookaheadController, ScalingGains, TrackingGains
from ..estimation import DEFAULT_BANDWIDTH, ObserverOptions, observed
from ..exceptions import ConfigError
from ..reference import Reference
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from .spec import Scenario

ControllerFactory = Callable[[Robot, Reference, Scenario], Controller]
FACTORIES: dict[str, ControllerFactory] = {}
ALIASES: dict[str, tuple[str, ...]] = {"both": ("classical", "time-scaling")}
"""Names that stand for several controllers (``"all"`` is every registered one)."""


def register_controller(name: str, factory: ControllerFactory) -> None:
    """Build controller ``name`` (a key of :data:`tsctl.control.CONTROLLERS`) with ``factory``.

    Parameters
    ----------
    name:
        The controller's name; a later registration replaces an earlier one.
    factory:
        ``factory(robot, reference, scenario)`` -> the controller, as :func:`make_controller`
        passes them.
    """
    FACTORIES[name] = factory


def controller_names() -> list[str]:
    """Runnable controller names, sorted: the registry :data:`tsctl.control.CONTROLLERS`."""
    return sorted(CONTROLLERS)


def expand_controllers(names: Sequence[str], key: str = "controllers") -> tuple[str, ...]:
    """Replace aliases (``both``, ``all``) and check every name; keep order, drop repeats."""
    valid = controller_names()
    out: list[str] = []
    for name in names:
        group = valid if name == "all" else ALIASES.get(name, (name,))
        for item in group:
            if item not in valid:
                raise ConfigError(f"{key}: unknown controller '{item}'; valid: "
                                  f"{', '.join(valid + sorted(ALIASES) + ['all'])}")
            if item not in out:
                out.append(item)
    if not out:
        raise ConfigError(f"{key} must name at least one controller")
    return tuple(out)


def make_controller(name: str, robot: Robot, reference: Reference,
                    scenario: Scenario) -> Controller:
    """Build controller ``name`` on the estimated ``robot``, with the scenario's gains and rate.

    A registered factory builds it (:func:`register_controller`), else the class of
    :data:`tsctl.control.CONTROLLERS` with the options it accepts; then ``run.adapt`` and
    ``run.observer`` apply.

    Parameters
    ----------
    name:
        A key of :data:`tsctl.control.CONTROLLERS` (no alias).
    robot:
        The estimated model.
    reference:
        Path and timing law.
    scenario:
        A resolved scenario: its gains, rate, velocity limits, adaptation and observer.
    """
    controller = _build(name, robot, reference, scenario)
    if scenario.adapt:
        controller.adapt()  # tsctl.identification, default options
    if scenario.observer:
        controller = observed(controller, observer_options(scenario))
    return controller


def observer_options(scenario: Scenario) -> ObserverOptions:
    """The state observer of ``scenario``: its bandwidth, and its delay or the sensing chain's.

    The chain's delay is ``sensing.delay`` if set, else its preset's (one period for
    ``realistic``), else none.
    """
    bandwidth = scenario.observer_bandwidth
    return ObserverOptions(DEFAULT_BANDWIDTH if bandwidth is None else bandwidth,
                           int(delays(scenario)[1]))


def delays(scenario: Scenario) -> tuple[float, float]:
    """The sensing chain's delay and the state observer's [periods].

    The chain's is ``sensing.delay`` if set, else its preset's (one period for
    ``realistic``), else none; the observer's is ``run.observer_delay`` if set, else the
    chain's, and 0 without the observer.
    """
    from ..simulation.sensing import REALISTIC

    sensing = scenario.sensing
    delay = sensing.delay
    if delay is None:
        delay = cast(float, REALISTIC["delay"]) if sensing.preset == "realistic" else 0.0
    observer = scenario.observer_delay if scenario.observer_delay is not None else delay
    return float(delay), float(observer) if scenario.observer else 0.0


def _lookahead(robot: Robot, reference: Reference, scenario: Scenario) -> Controller:
    """The look-ahead controller with the scenario's ``lookahead_margin`` and ``_points``.

    With ``run.velocity_limits`` (the default) its viable set is capped by the robot's
    joint speed limits, those it has
    (:func:`~tsctl.robot.limits.resolve_velocity_limit`).
    """
    g = scenario.gains
    v_max = resolve_velocity_limit(robot, scenario.velocity_limits)
    return LookaheadController(robot, reference, gains=tracking_gains(scenario),
                               rate=scenario.rate, margin=g.lookahead_margin,
                               points=g.lookahead_points, velocity_limit=v_max)


register_controller("lookahead", _lookahead)


def tracking_gains(scenario: Scenario) -> TrackingGains | None:
    """:math:`K_p, K_v` of a resolved scenario; ``None`` (the robot's own) where unresolved."""
    g = scenario.gains
    if g.kp is None or g.kv is None:
        return None
    return TrackingGains(g.kp, g.kv)


def _build(name: str, robot: Robot, reference: Reference, scenario: Scenario) -> Controller:
    if name in FACTORIES:
        return FACTORIES[name](robot, reference, scenario)
    cls = CONTROLLERS[name]
    g = scenario.gains
    offered: dict[str, Any] = {
        "gains": tracking_gains(scenario),
        "scaling": ScalingGains(g.kpc, g.kvc, g.kr),
        "rate": scenario.rate,
        "margin": g.margin,
        "velocity_limit": True if scenario.velocity_limits else None,
    }
    accepted = inspect.signature(cls).parameters
    return cls(robot, reference, **{k: v for k, v in offered.items() if k in accepted})
