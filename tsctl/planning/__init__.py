"""Offline timing of paths: TOPP-RA time-optimal planning (optional extra ``toppra``)."""

from .planned_timing import PlannedTiming
from .toppra_planner import Plan, path_period, plan_toppra, planned_torques, torque_rows

__all__ = ["Plan", "PlannedTiming", "path_period", "plan_toppra", "planned_torques",
           "torque_rows"]
