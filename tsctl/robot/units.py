"""Units of joint quantities: rad, rad/s, N·m for revolute joints; m, m/s, N for prismatic.

tsctl writes one value per joint; a joint's kind fixes the unit of its position, speed
and effort. :func:`joint_kinds` reads the kinds from a Pinocchio model, and
:func:`units` gives the labels of one kind. Labels over several joints of different
kinds join the two (``rad|m``): the tracking-error norm of a mixed arm adds both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import pinocchio as pin

REVOLUTE, PRISMATIC = "revolute", "prismatic"


@dataclass(frozen=True)
class JointUnits:
    """Labels of one joint kind's quantities."""

    position: str
    velocity: str
    effort: str
    damping: str  # viscous friction coefficient F_v


_UNITS = {REVOLUTE: JointUnits("rad", "rad/s", "N·m", "N·m·s"),
          PRISMATIC: JointUnits("m", "m/s", "N", "N·s/m")}


def joint_kinds(model: pin.Model) -> tuple[str, ...]:
    """``"revolute"`` or ``"prismatic"`` for each joint of ``model`` (continuous: revolute)."""
    kinds = []
    for i in range(1, model.njoints):
        short = model.joints[i].shortname().removeprefix("JointModel")
        kinds.append(PRISMATIC if short.startswith("P") else REVOLUTE)
    return tuple(kinds)


def units(kind: str) -> JointUnits:
    """The labels of joints of ``kind`` (unknown kinds: revolute, as before kinds were kept)."""
    return _UNITS.get(kind, _UNITS[REVOLUTE])


def label(kinds: Sequence[str], quantity: str) -> str:
    """The unit of ``quantity`` (a :class:`JointUnits` field) over joints of ``kinds``."""
    found = list(dict.fromkeys(getattr(units(k), quantity) for k in (kinds or (REVOLUTE,))))
    return "|".join(found)
