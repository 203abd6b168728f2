"""MuJoCo models of a plant: a URDF or an MJCF read into an ``MjSpec``, reduced to the arm.

- :func:`urdf_spec`: a URDF as MuJoCo compiles it, without its ``<visual>`` and
  ``<collision>`` elements (so no mesh file, no ``package://`` path, no contact) and
  with a ``<mujoco><compiler>`` block that keeps the URDF's inertias as written
  (``inertiafromgeom="false"``, no ``balanceinertia``, ``boundmass``,
  ``boundinertia``) and every link a body (``fusestatic="false"``).
- :func:`mjcf_spec`: an MJCF file as written. Geometry that no moving body's inertia
  depends on is dropped (its meshes need not exist; MuJoCo only integrates), and so
  are keyframes and sensors (tsctl sets the state itself and records it).
- :func:`weld`: the joints the plant does not control are welded: the joint's
  displacement from ``qpos0`` is folded into its body's frame and the joint deleted,
  with the equalities, tendons and actuators that name it. The result is the model
  ``pinocchio.buildReducedModel`` gives (M and bias to round-off).

Every MuJoCo failure is a :class:`~tsctl.exceptions.PlantModelError` naming the file.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from ...exceptions import PlantModelError
from ...inputs import check_xml, read_text

URDF_COMPILER = {"discardvisual": "true", "fusestatic": "false", "inertiafromgeom": "false",
                 "balanceinertia": "false", "boundmass": "0", "boundinertia": "0",
                 "strippath": "false", "autolimits": "true", "angle": "radian"}
"""The ``<compiler>`` attributes a URDF is compiled with (module docstring)."""

UNNAMED = "unnamed_joint_"
"""The name an unnamed joint of an MJCF gets, followed by its index in the file."""

HINGE, SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
BALL, FREE = int(mujoco.mjtJoint.mjJNT_BALL), int(mujoco.mjtJoint.mjJNT_FREE)


def _first_line(error: Exception) -> str:
    text = " ".join(str(error).split())
    return text or type(error).__name__


def urdf_spec(path: str | os.PathLike[str]) -> mujoco.MjSpec:
    """The ``MjSpec`` of the URDF at ``path``, geometry stripped (module docstring)."""
    check_xml(path, "URDF file")
    root = ET.fromstring(read_text(path, "URDF file"))
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for old in root.findall("mujoco"):
        root.remove(old)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", URDF_COMPILER)
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as error:
        raise PlantModelError(path, f"MuJoCo cannot read the URDF {path}: "
                              f"{_first_line(error)}") from None


def mjcf_spec(path: str | os.PathLike[str]) -> mujoco.MjSpec:
    """The ``MjSpec`` of the MJCF at ``path``, with geometry no inertia needs dropped."""
    check_xml(path, "plant MJCF file", usage=True)  # missing, a folder, not XML: one line
    try:
        spec = mujoco.MjSpec.from_file(os.fspath(path))
    except ValueError as error:
        raise PlantModelError(path, f"MuJoCo cannot read the plant MJCF {path}: "
                              f"{_first_line(error)}") from None
    for items in (spec.keys, spec.sensors):
        for item in list(items):
            spec.delete(item)
    for k, joint in enumerate(spec.joints):  # every joint named, so that it can be welded
        if not joint.name:
            joint.name = f"{UNNAMED}{k}"
    drop_geometry(spec)
    return spec


def _moving(body: mujoco.MjsBody) -> bool:
    """Whether ``body`` or a body above it has a joint."""
    while body is not None and body.name != "world":
        if any(True for _ in body.joints):
            return True
        body = body.parent
    return False


def drop_geometry(spec: mujoco.MjSpec) -> None:
    """Delete the geoms no moving body takes its inertia from, and unused assets.

    A moving body's inertia comes from its geoms when it has no ``<inertial>``
    (``inertiafromgeom="auto"``) or always (``"true"``): those geoms stay; all others go,
    with contacts (tsctl's plant has none), and the meshes, skins and height fields no
    geom left uses. Textures and materials go too (no geom keeps its material).
    """
    always = spec.compiler.inertiafromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    keep: set[str] = set()
    for geom in list(spec.geoms):
        body = geom.parent
        needed = _moving(body) and (always or not body.explicitinertial)
        if needed and geom.type != mujoco.mjtGeom.mjGEOM_HFIELD:
            geom.material = ""
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                keep.add(geom.meshname)
        else:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        if mesh.name not in keep:
            spec.delete(mesh)
    for items in (spec.skins, spec.hfields, spec.materials, spec.textures):
        for item in list(items):
            spec.delete(item)
    for site in list(spec.sites):
        site.material = ""


def compile_spec(spec: mujoco.MjSpec, path: object) -> mujoco.MjModel:
    """``spec.compile()``, a failure named after the file ``path``."""
    try:
        return spec.compile()
    except ValueError as error:
        raise PlantModelError(path, f"MuJoCo cannot compile {path}: "
                              f"{_first_line(error)}") from None


def _rotate(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=float), np.asarray(quat, dtype=float))
    return out


def weld(spec: mujoco.MjSpec, values: Mapping[str, float | None], path: object) -> None:
    """Weld the joints ``values`` names, each at its value [rad or m] (module docstring).

    Hinge and slide joints are welded at the value given (MuJoCo's ``qpos``); ball and
    free joints at ``qpos0`` (a free joint's body stays where the file puts it). A
    body's joints are folded in their order, so a welded joint may follow only welded
    joints of its body. Keyframes and sensors are deleted (their sizes change).
    """
    if not values:
        return
    spec.compiler.fusestatic = False  # every body of the file a body of the model
    model = compile_spec(spec, path)
    ids = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): j for j in range(model.njnt)}
    names = set(values)
    for body in {spec.joint(name).parent.name: spec.joint(name).parent for name in values
                 }.values():
        _fold(spec, model, body, [j.name for j in body.joints], names, values, ids, path)
    _delete_dependents(spec, names)
    for name in values:
        spec.delete(spec.joint(name))


def _fold(spec: mujoco.MjSpec, model: mujoco.MjModel, body: mujoco.MjsBody,
          order: Sequence[str], names: set[str], values: Mapping[str, float | None],
          ids: Mapping[str, int], path: object) -> None:
    """Fold the welded joints of ``body`` (in ``order``) into its frame."""
    welded = [n for n in order if n in names]
    if order[:len(welded)] != welded:
        kept = next(n for n in order if n not in names)
        raise PlantModelError(path, f"{path}: cannot weld joint '{welded[-1]}' of body "
                              f"'{body.name}': it follows joint '{kept}', which is not "
                              "welded", joint=welded[-1])
    if body.frame is not None:
        raise PlantModelError(path, f"{path}: cannot weld joint '{welded[0]}': its body "
                              f"'{body.name}' is placed by a <frame>", joint=welded[0])
    b = model.body(body.name).id
    pos, quat = model.body_pos[b].copy(), model.body_quat[b].copy()
    for name in welded:
        j = ids[name]
        kind = int(model.jnt_type[j])
        if kind in (HINGE, SLIDE):
            axis, anchor = model.jnt_axis[j], model.jnt_pos[j]
            value = values[name]
            qpos0 = float(model.qpos0[model.jnt_qposadr[j]])
            disp = (qpos0 if value is None else float(value)) - qpos0
            if kind == HINGE:
                turn = np.empty(4)
                mujoco.mju_axisAngle2Quat(turn, axis, disp)
                pos = pos + _rotate(quat, anchor - _rotate(turn, anchor))
                product = np.empty(4)
                mujoco.mju_mulQuat(product, quat, turn)
                quat = product
            else:
                pos = pos + _rotate(quat, axis * disp)
    body.pos, body.quat = pos, quat / np.linalg.norm(quat)
    body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT


def _delete_dependents(spec: mujoco.MjSpec, names: set[str]) -> None:
    """Delete what names a welded joint: equalities, tendons, their actuators; keys, sensors."""
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_JOINT and (eq.name1 in names or eq.name2 in names):
            spec.delete(eq)
    tendons = {t.name for t in spec.tendons
               if any(w.type == mujoco.mjtWrap.mjWRAP_JOINT and w.target.name in names
                      for w in t.path)}
    for act in list(spec.actuators):
        joint = act.trntype == mujoco.mjtTrn.mjTRN_JOINT and act.target in names
        tendon = act.trntype == mujoco.mjtTrn.mjTRN_TENDON and act.target in tendons
        if joint or tendon:
            spec.delete(act)
    for tendon in list(spec.tendons):
        if tendon.name in tendons:
            spec.delete(tendon)
    for items in (spec.keys, spec.sensors):
        for item in list(items):
            spec.delete(item)
