"""The MuJoCo plant engine (the extra ``tsctl[mujoco]``): URDF or MJCF plants, ``mj_step``."""

from .actuation import ACTUATOR_RULES, Actuation
from .build import MjcfEdits, mjcf_plant, urdf_plant
from .match import JointMatch, match_joints
from .plant import INTEGRATORS, MujocoPlant

__all__ = ["ACTUATOR_RULES", "INTEGRATORS", "Actuation", "JointMatch", "MjcfEdits",
           "MujocoPlant", "match_joints", "mjcf_plant", "urdf_plant"]
