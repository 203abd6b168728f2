"""MuJoCo plants from a URDF (tsctl's own plant) or from any MJCF (an independent model).

:func:`urdf_plant` compiles the URDF of tsctl's plant (a :class:`~tsctl.robot.Robot`,
model error applied) with MuJoCo: MuJoCo's own parse gives the kinematics, checked
against Pinocchio's joint frames; the inertias are the plant's Pinocchio inertias
(mass scale and payload included), written into the bodies; armature, viscous and
Coulomb friction are the plant's. It integrates with MuJoCo's semi-implicit Euler,
damping explicit (``mjDSBL_EULERDAMP``), the update of tsctl's Pinocchio plant: a
cross-check of the integrators and of the friction models.

:func:`mjcf_plant` takes an MJCF as the true plant: its inertias, armature, damping,
frictionloss, integrator and actuator limits as written, its joints matched to the
estimate's (:mod:`.match`), the others welded (:mod:`.spec`), its actuators read and
neutralised (:mod:`.actuation`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from ...exceptions import FrameNotFound, PlantModelError
from ...robot import Robot
from ...robot.units import joint_kinds
from .actuation import read_actuation
from .inertia import body_inertia, scale_body, set_body_inertia
from .match import match_joints
from .plant import INTEGRATORS, MujocoPlant, model_file
from .spec import FREE, HINGE, SLIDE, compile_spec, mjcf_spec, urdf_spec, weld

FRICTION_SOLREF = 2.0  # [substeps] frictionloss time constant, the least MuJoCo accepts
FRAME_TOLERANCE = 1e-9  # [m, rad] MuJoCo's and Pinocchio's joint frames must agree to this


def urdf_plant(plant: Robot, *, rate: float = 1000.0, substeps: int = 1,
               velocity_bound: float | np.ndarray | None = None) -> MujocoPlant:
    """The plant ``plant`` of tsctl, its URDF compiled by MuJoCo (module docstring).

    The plant's Coulomb friction :math:`f_c^+, f_c^-` is MuJoCo's ``frictionloss``
    :math:`(f_c^+ + f_c^-)/2` plus the constant torque :math:`-(f_c^+ - f_c^-)/2`: the
    same force while a joint moves and the same band :math:`[-f_c^-, f_c^+]` of torques
    it holds at rest. Its soft-constraint time constant is two integration steps
    (``solref_friction``), so that its creep shrinks with the step.
    """
    path = plant.urdf_path
    if path is None:
        raise PlantModelError(None, f"the plant {plant.name} has no URDF file for MuJoCo to "
                              "compile (a robot built in memory): use the pinocchio engine")
    spec = urdf_spec(path)
    names = [j.name for j in spec.joints]
    for name in plant.joint_names:
        if name not in names:
            raise PlantModelError(path, f"MuJoCo finds no joint '{name}' in {path}",
                                  joint=name)
    locked = dict(plant.locked_joints)
    weld(spec, {n: locked.get(n, 0.0) for n in names if n not in plant.joint_names}, path)
    for eq in list(spec.equalities):  # a <mimic>: Pinocchio's model has no constraint
        spec.delete(eq)
    spec.compiler.fusestatic = True  # a body per controlled joint, the locked links fused
    model = compile_spec(spec, path)
    _check_frames(model, plant, path)
    _write_dynamics(model, plant)
    model.opt.integrator = INTEGRATORS["euler"]
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP  # damping explicit
    fr = plant.friction
    info = {"model": model_file(path), "source": "urdf"}
    engine = MujocoPlant(model, plant, plant.joint_names, rate=rate, substeps=substeps,
                         offset=-(fr.coulomb_positive - fr.coulomb_negative) / 2.0,
                         velocity_bound=velocity_bound, info=info)
    vadr = engine._vadr
    model.dof_solref[vadr, 0] = FRICTION_SOLREF * engine.h  # the step is known now
    return engine


def _joint_bodies(model: mujoco.MjModel, names: Sequence[str]) -> list[int]:
    return [int(model.jnt_bodyid[model.joint(name).id]) for name in names]


def _check_frames(model: mujoco.MjModel, plant: Robot, path: object) -> None:
    """Raise unless MuJoCo's body of each joint is Pinocchio's joint frame, at two postures."""
    data = mujoco.MjData(model)
    pdata = plant.model.createData()
    bodies = _joint_bodies(model, plant.joint_names)
    rng = np.random.default_rng(0)
    for q in (plant.q_initial, plant.q_initial + rng.uniform(-1.0, 1.0, plant.dof)):
        for name, value in zip(plant.joint_names, q, strict=True):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
        mujoco.mj_kinematics(model, data)
        pin.forwardKinematics(plant.model, pdata, plant.pin_q(q))
        for i, (name, body) in enumerate(zip(plant.joint_names, bodies, strict=True)):
            frame = pdata.oMi[i + 1]
            rotation = data.xmat[body].reshape(3, 3)
            gap = max(np.abs(data.xpos[body] - frame.translation).max(),
                      np.abs(rotation - frame.rotation).max())
            if not gap <= FRAME_TOLERANCE:
                raise PlantModelError(path, f"MuJoCo and Pinocchio read {path} differently: "
                                      f"joint '{name}' frames differ by {gap:.3g}", joint=name)


def _write_dynamics(model: mujoco.MjModel, plant: Robot) -> None:
    """Inertias, armature, damping and frictionloss of ``plant`` into ``model``."""
    bodies = _joint_bodies(model, plant.joint_names)
    moving = [b for b in range(1, model.nbody) if model.body_weldid[b] != 0]
    if sorted(moving) != sorted(bodies):
        raise PlantModelError(plant.urdf_path, f"MuJoCo's model of {plant.urdf_path} has "
                              f"{len(moving)} moving bodies for {plant.dof} joints")
    for i, body in enumerate(bodies):
        set_body_inertia(model, body, plant.model.inertias[i + 1])
    vadr = [int(model.jnt_dofadr[model.joint(name).id]) for name in plant.joint_names]
    fr = plant.friction
    model.dof_armature[vadr] = plant.armature
    model.dof_damping[vadr] = fr.viscous
    model.dof_frictionloss[vadr] = (fr.coulomb_positive + fr.coulomb_negative) / 2.0
    mujoco.mj_setConst(model, mujoco.MjData(model))


@dataclass(frozen=True)
class MjcfEdits:
    """What of an MJCF plant is changed from the file: the model error of the plant.

    Attributes
    ----------
    mass_scale:
        Every moving body's mass and rotational inertia times this.
    payload_mass, payload_frame, payload_offset:
        A point mass [kg] at ``payload_offset`` [m] in the MJCF body or site
        ``payload_frame``.
    armature_scale:
        The controlled joints' armature times this.
    armature:
        Armature [kg·m² or kg] by estimate joint, instead of the file's (before
        ``armature_scale``); joints not named keep the file's.
    """

    mass_scale: float = 1.0
    payload_mass: float = 0.0
    payload_frame: str | None = None
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    armature_scale: float = 1.0
    armature: Mapping[str, float] | None = None


def mjcf_plant(path: str | os.PathLike[str], robot: Robot, *, rate: float = 1000.0,
               substeps: int = 1, joints: Mapping[str, str] | None = None,
               actuators: str = "required", edits: MjcfEdits | None = None,
               velocity_bound: float | np.ndarray | None = None) -> MujocoPlant:
    """The MJCF at ``path`` as the true plant of ``robot``'s joints (module docstring).

    Parameters
    ----------
    path:
        The MJCF file.
    robot:
        The estimate: its controlled joints (the order of :math:`q`), locked joints,
        :math:`K`, :math:`u^{max}` and velocity limits.
    rate, substeps:
        Control rate [Hz] and ``mj_step`` calls per period.
    joints:
        Estimate joint -> MJCF joint, where names differ (:mod:`.match`).
    actuators:
        ``"required"``: a controlled joint must be actuated in the file
        (:mod:`.actuation`); ``"optional"``: one that is not has tsctl's limits only.
    edits:
        The plant's model error (:class:`MjcfEdits`).
    velocity_bound:
        As :class:`MujocoPlant`'s.
    """
    spec = mjcf_spec(path)
    first = compile_spec(spec, path)
    types = {first.joint(j).name: int(first.jnt_type[j]) for j in range(first.njnt)}
    qpos0 = {first.joint(j).name: float(first.qpos0[first.jnt_qposadr[j]])
             for j in range(first.njnt) if types[first.joint(j).name] in (HINGE, SLIDE)}
    match = match_joints(path, robot.joint_names, joint_kinds(robot.model),
                         dict(robot.locked_joints), types, qpos0, joints)
    weld(spec, match.welded, path)
    model = compile_spec(spec, path)
    if model.nv != robot.dof:
        raise PlantModelError(path, f"{path} keeps {model.nv} degrees of freedom for "
                              f"{robot.dof} joints once the others are welded")
    data = mujoco.MjData(model)
    ids = [model.joint(name).id for name in match.controlled]
    actuation = read_actuation(model, data, ids, path, actuators)
    vadr = [int(model.jnt_dofadr[j]) for j in ids]
    _edit(model, edits or MjcfEdits(), dict(zip(robot.joint_names, vadr, strict=True)), path)
    mujoco.mj_setConst(model, data)
    plant = _plant_record(model, robot, ids, path)
    info = {"model": model_file(path), "source": "mjcf",
            "welded": {k: v for k, v in match.welded.items()},
            "actuators": {"rule": actuators, "neutralised": list(actuation.neutralised),
                          "limits_from": dict(zip(robot.joint_names, actuation.sources,
                                                  strict=True))},
            "changes": list(actuation.changes)}
    return MujocoPlant(model, plant, match.controlled, rate=rate, substeps=substeps,
                       low=actuation.low, high=actuation.high, velocity_bound=velocity_bound,
                       info=info)


def _edit(model: mujoco.MjModel, edits: MjcfEdits, dofs: Mapping[str, int], path: object
          ) -> None:
    """Apply the plant's model error to the compiled MJCF model (``dofs``: joint -> dof)."""
    if edits.mass_scale != 1.0:
        for body in range(1, model.nbody):
            if model.body_weldid[body] != 0:
                scale_body(model, body, edits.mass_scale)
    if edits.payload_mass > 0:
        _add_payload(model, edits, path)
    for joint, value in (edits.armature or {}).items():
        model.dof_armature[dofs[joint]] = value
    model.dof_armature[list(dofs.values())] *= edits.armature_scale


def _add_payload(model: mujoco.MjModel, edits: MjcfEdits, path: object) -> None:
    """A point mass at ``payload_offset`` in the body or site ``payload_frame``."""
    frame = edits.payload_frame
    offset = np.asarray(edits.payload_offset, dtype=float)
    bodies = [model.body(b).name for b in range(model.nbody)]
    sites = [model.site(s).name for s in range(model.nsite)]
    if frame in bodies:
        body, placement = bodies.index(frame), pin.SE3.Identity()
    elif frame in sites:
        s = sites.index(frame)
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, model.site_quat[s])
        body = int(model.site_bodyid[s])
        placement = pin.SE3(rotation.reshape(3, 3), model.site_pos[s].copy())
    else:
        raise FrameNotFound(str(frame), [*bodies, *sites])
    if model.body_weldid[body] == 0:
        raise PlantModelError(path, f"{path}: the payload frame '{frame}' does not move with "
                              "a controlled joint")
    point = pin.Inertia(edits.payload_mass, offset, np.zeros((3, 3)))
    set_body_inertia(model, body, body_inertia(model, body) + placement.act(point))


def _plant_record(model: mujoco.MjModel, robot: Robot, ids: Sequence[int], path: object
                  ) -> Robot:
    """The estimate as the record of this plant: the MJCF's armature and joint ranges.

    The inertias stay the estimate's: the record serves the measurement chain, the
    results and the optimum they compare with, not the simulation.
    """
    pmodel = robot.model.copy()
    lower, upper = pmodel.lowerPositionLimit.copy(), pmodel.upperPositionLimit.copy()
    armature = pmodel.armature.copy()
    for i, j in enumerate(ids):
        joint = pmodel.joints[i + 1]
        armature[joint.idx_v] = model.dof_armature[model.jnt_dofadr[j]]
        if model.jnt_limited[j] and joint.nq == 1 and int(model.jnt_type[j]) != FREE:
            lower[joint.idx_q], upper[joint.idx_q] = model.jnt_range[j]
    pmodel.lowerPositionLimit, pmodel.upperPositionLimit = lower, upper
    pmodel.armature = armature
    return robot.replace(model=pmodel, name=f"{os.path.basename(str(path))} (plant)")
