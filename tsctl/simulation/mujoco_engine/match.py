"""Which joint of a plant model is which joint of the estimate.

The rule, for every controlled joint of the estimate, in this order:

1. an explicit map ``plant_joints = {ESTIMATE_JOINT = "PLANT_JOINT"}``;
2. the plant joint of the same name;
3. a common prefix: one string ``p`` such that every joint still unmatched is
   ``p + name`` in the plant (franky-sim's ``robot0_joint1`` for ``joint1``), or
   ``name = p + plant name`` (``fr3_joint1`` for ``joint1``). The prefix must be the
   same for all of them and the only one that works.

A revolute or continuous joint must be a hinge, a prismatic one a slide. The
estimate's locked joints are looked up by the same rules (the map, the name, the
prefix found): a plant joint found so is welded at the estimate's value; every other
plant joint is welded at the model's ``qpos0``. A joint that cannot be matched, or two
estimate joints on one plant joint, is a :class:`~tsctl.exceptions.PlantModelError`
naming the file and the joint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ...exceptions import JointError, PlantModelError
from ...robot.units import PRISMATIC

KIND_NAMES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}  # mjtJoint


@dataclass(frozen=True)
class JointMatch:
    """The plant joints of the estimate's joints.

    Attributes
    ----------
    controlled:
        The plant joint of each controlled joint of the estimate, in the estimate's order.
    welded:
        Plant joint -> value [rad or m] it is welded at; ball and free joints at
        ``None`` (their ``qpos0``).
    prefix:
        The prefix rule 3 found (``""`` if none was needed), and on which side:
        ``"plant"`` (the plant's names carry it) or ``"estimate"``.
    """

    controlled: tuple[str, ...]
    welded: dict[str, float | None]
    prefix: tuple[str, str] = ("", "")


def match_joints(path: object, estimate: Sequence[str], kinds: Sequence[str],
                 locked: Mapping[str, float], plant: Mapping[str, int],
                 qpos0: Mapping[str, float], explicit: Mapping[str, str] | None = None
                 ) -> JointMatch:
    """Match the estimate's joints to the plant's (module docstring).

    Parameters
    ----------
    path:
        The plant's model file, for the messages.
    estimate, kinds:
        The controlled joints of the estimate and their kinds (``revolute``,
        ``prismatic``; :func:`tsctl.robot.joint_kinds`).
    locked:
        The estimate's locked joints and their values [rad or m].
    plant:
        The plant's joints and their MuJoCo types (``mjtJoint``), in file order.
    qpos0:
        The plant's hinge and slide joints at their ``qpos0`` [rad or m].
    explicit:
        Estimate joint -> plant joint, for joints the names do not match.
    """
    explicit = dict(explicit or {})
    valid = [*estimate, *locked]
    for name, target in explicit.items():
        if name not in valid:
            raise JointError(name, f"plant_joints: '{name}' is not a joint of the estimate.",
                             valid)
        if target not in plant:
            raise PlantModelError(path, f"plant_joints: {path} has no joint '{target}' (for "
                                  f"'{name}'); its joints: {', '.join(plant)}", joint=target)
    found = {e: explicit.get(e, e if e in plant else None) for e in estimate}
    missing = [e for e, p in found.items() if p is None]
    prefix = ("", "")
    if missing:
        prefix = _prefix(path, missing, set(plant) - set(found.values()))
        found.update({e: _with_prefix(e, prefix) for e in missing})
    controlled = tuple(str(found[e]) for e in estimate)
    _check_unique(path, estimate, controlled)
    for e, p, kind in zip(estimate, controlled, kinds, strict=True):
        want = 2 if kind == PRISMATIC else 3
        if plant[p] != want:
            raise PlantModelError(path, f"{path}: joint '{p}' (for the estimate's '{e}', "
                                  f"{kind}) is a {KIND_NAMES.get(plant[p], plant[p])} joint; "
                                  f"a {kind} joint needs a {KIND_NAMES[want]}", joint=p)
    welded: dict[str, float | None] = {}
    for name in plant:
        if name not in controlled:
            welded[name] = qpos0.get(name)
    for name, value in locked.items():
        target = explicit.get(name) or (name if name in welded else _with_prefix(name, prefix))
        if target in welded and welded[target] is not None:
            welded[target] = float(value)
    return JointMatch(controlled, welded, prefix)


def _with_prefix(name: str, prefix: tuple[str, str]) -> str:
    """``name`` under the prefix rule (``prefix`` as :attr:`JointMatch.prefix`)."""
    text, side = prefix
    if side == "plant":
        return text + name
    if side == "estimate" and name.startswith(text):
        return name[len(text):]
    return name


def _prefix(path: object, missing: Sequence[str], free: set[str]) -> tuple[str, str]:
    """The one prefix under which every joint of ``missing`` is a joint of ``free``."""
    first = missing[0]
    candidates = {(p[:-len(first)], "plant") for p in free if p.endswith(first)
                  and len(p) > len(first)}
    candidates |= {(first[:-len(p)], "estimate") for p in free if first.endswith(p)
                   and len(first) > len(p)}
    working = sorted(c for c in candidates
                     if all(_with_prefix(e, c) in free for e in missing)
                     and len({_with_prefix(e, c) for e in missing}) == len(missing))
    if len(working) == 1:
        return working[0]
    if not working:
        unmatched = next((e for e in missing if not any(
            _with_prefix(e, c) in free for c in candidates)), first) if candidates else first
        raise PlantModelError(
            path, f"{path} has no joint for the estimate's joint '{unmatched}' (by name or a "
            f"common prefix); its joints: {', '.join(sorted(free)) or 'none left'}; map it "
            f'with plant_joints = {{{unmatched} = "PLANT_JOINT"}}', joint=unmatched)
    rules = ", ".join(f"'{c[0]}' on the {c[1]}'s names" for c in working)
    raise PlantModelError(path, f"{path}: the estimate's joint '{first}' matches under "
                          f"several prefixes ({rules}); map the joints with plant_joints",
                          joint=first)


def _check_unique(path: object, estimate: Sequence[str], controlled: Sequence[str]) -> None:
    """Raise if two estimate joints have one plant joint."""
    seen: dict[str, str] = {}
    for e, p in zip(estimate, controlled, strict=True):
        if p in seen:
            raise PlantModelError(path, f"{path}: joint '{p}' would be both '{seen[p]}' and "
                                  f"'{e}' of the estimate; map them with plant_joints",
                                  joint=p)
        seen[p] = e
