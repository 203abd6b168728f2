"""Timing of paths: TOPP-RA planning (optional extra ``toppra``) and the viable set."""

from .planned_timing import PlannedTiming
from .toppra_planner import Plan, path_period, plan_toppra, planned_torques, torque_rows
from .viable import ViableSet, model_parameters, time_optimum, viable_set

__all__ = ["Plan", "PlannedTiming", "ViableSet", "model_parameters", "path_period",
           "plan_toppra", "planned_torques", "time_optimum", "torque_rows", "viable_set"]
