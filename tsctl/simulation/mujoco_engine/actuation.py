"""A plant model's own actuators: the torque limits they give, then their forces zeroed.

tsctl drives the plant's joints with the torque :math:`\\tau = K\\,\\mathrm{sat}(u)`
written into MuJoCo's ``qfrc_applied``, which no actuator is needed for. The model's
actuators still say how strong each joint is; the rule (:func:`read_actuation`):

- a joint's ``actuatorfrcrange`` (``actfrclimited``) bounds the torque on it;
- an actuator on the joint (a joint transmission, gear :math:`g`) bounds it by
  :math:`g` times its ``forcerange`` (``forcelimited``) and, for a motor (fixed gain
  :math:`k`, no bias), by :math:`g k` times its ``ctrlrange`` (``ctrllimited``); the
  ranges of several actuators on one joint add up. A position or velocity servo's
  ``ctrlrange`` is a range of targets, not of torque, and bounds nothing;
- the joint's torque range is the intersection of these. tsctl applies it after its
  own saturation, and reports it.

A controlled joint that neither has an actuator acting on it nor an
``actuatorfrcrange`` is an error (the file does not say how it is driven), unless the
plant is built with ``actuators="optional"``: then tsctl's own limits alone apply.

Then every actuator the model keeps (after welding, they act on the controlled joints
only) is neutralised, its gain and bias parameters zeroed, so that a position servo
does not fight the torque command (franky-sim does the same). The model's gravity
compensation (``gravcomp`` of bodies, ``actuatorgravcomp`` of joints) is switched off
too: tsctl's controllers command the full torque, gravity included.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ...exceptions import PlantModelError

_JOINT_TRANSMISSIONS = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))

ACTUATOR_RULES = ("required", "optional")
"""What a controlled joint without an actuator or ``actuatorfrcrange`` is: an error, or not."""


@dataclass(frozen=True)
class Actuation:
    """The torque limits the plant model gives its controlled joints.

    Attributes
    ----------
    low, high:
        Torque bounds [N·m or N] per controlled joint; ``-inf``/``inf`` where the model
        gives none.
    sources:
        Per joint, what gives its bounds (``"actuatorfrcrange"``, ``"actuator 'a1'"``),
        ``""`` where nothing does.
    neutralised:
        The actuators whose forces were zeroed.
    changes:
        Other changes to the model, in words (gravity compensation switched off).
    """

    low: np.ndarray
    high: np.ndarray
    sources: tuple[str, ...]
    neutralised: tuple[str, ...]
    changes: tuple[str, ...]


def _actuator_range(model: mujoco.MjModel, a: int) -> tuple[float, float]:
    """The torque range actuator ``a`` can give its joint, gear included."""
    low, high = -np.inf, np.inf
    if model.actuator_forcelimited[a]:
        low, high = (float(x) for x in model.actuator_forcerange[a])
    fixed = int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
    unbiased = int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
    if fixed and unbiased and model.actuator_ctrllimited[a]:  # a motor: force = k ctrl
        k = float(model.actuator_gainprm[a, 0])
        ends = sorted(k * float(x) for x in model.actuator_ctrlrange[a])
        low, high = max(low, ends[0]), min(high, ends[1])
    gear = float(model.actuator_gear[a, 0])
    ends = sorted((gear * low, gear * high)) if gear != 0 else [0.0, 0.0]
    return ends[0], ends[1]


def _acting(model: mujoco.MjModel, data: mujoco.MjData) -> dict[int, list[int]]:
    """Dof -> the actuators with a non-zero moment arm on it (at the data's state)."""
    mujoco.mj_forward(model, data)
    out: dict[int, list[int]] = {}
    for a in range(model.nu):
        start, count = int(data.moment_rowadr[a]), int(data.moment_rownnz[a])
        for k in range(start, start + count):
            if data.actuator_moment[k] != 0.0:
                out.setdefault(int(data.moment_colind[k]), []).append(a)
    return out


def read_actuation(model: mujoco.MjModel, data: mujoco.MjData, joints: list[int], path: object,
                   rule: str = "required") -> Actuation:
    """Read the limits of the controlled ``joints`` (ids), then neutralise (module docstring)."""
    acting = _acting(model, data)
    n = len(joints)
    low, high = np.full(n, -np.inf), np.full(n, np.inf)
    sources = []
    for i, j in enumerate(joints):
        dof = int(model.jnt_dofadr[j])
        found = []
        direct = [a for a in range(model.nu) if int(model.actuator_trnid[a, 0]) == j
                  and int(model.actuator_trntype[a]) in _JOINT_TRANSMISSIONS]
        if direct:
            ranges = [_actuator_range(model, a) for a in direct]
            low[i], high[i] = sum(r[0] for r in ranges), sum(r[1] for r in ranges)
            found += [f"actuator '{model.actuator(a).name or a}'" for a in direct]
        if model.jnt_actfrclimited[j]:
            lo, hi = (float(x) for x in model.jnt_actfrcrange[j])
            low[i], high[i] = max(low[i], lo), min(high[i], hi)
            found.append("actuatorfrcrange")
        name = model.joint(j).name
        if not found and dof not in acting and rule == "required":
            raise PlantModelError(
                path, f"{path}: joint '{name}' has no actuator and no actuatorfrcrange, so "
                "the file gives it no torque limit; add an actuator (e.g. <motor joint="
                f'"{name}" ctrlrange="-T T"/>) or actuatorfrcrange, or accept tsctl\'s own '
                'limits with plant_actuators = "optional"', joint=name)
        if low[i] > 0 or high[i] < 0:
            raise PlantModelError(path, f"{path}: joint '{name}' can only be driven within "
                                  f"[{low[i]:g}, {high[i]:g}], which excludes zero torque",
                                  joint=name)
        sources.append(" and ".join(found))
    return Actuation(low, high, tuple(sources), _neutralise(model), _no_gravcomp(model))


def _neutralise(model: mujoco.MjModel) -> tuple[str, ...]:
    """Zero every actuator's gain and bias parameters; return their names."""
    names = tuple(model.actuator(a).name or f"#{a}" for a in range(model.nu))
    model.actuator_gainprm[:] = 0.0
    model.actuator_biasprm[:] = 0.0
    return names


def _no_gravcomp(model: mujoco.MjModel) -> tuple[str, ...]:
    """Switch the model's gravity compensation off; say what was switched off."""
    changes = []
    bodies = [model.body(b).name for b in range(model.nbody) if model.body_gravcomp[b] != 0]
    if bodies:
        model.body_gravcomp[:] = 0.0
        changes.append(f"gravcomp of {len(bodies)} bodies set to 0")
    joints = [model.joint(j).name for j in range(model.njnt) if model.jnt_actgravcomp[j]]
    if joints:
        model.jnt_actgravcomp[:] = 0
        changes.append(f"actuatorgravcomp of {', '.join(joints)} off")
    return tuple(changes)
