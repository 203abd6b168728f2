"""Simulation of the true plant."""

from .actuator import Actuator
from .friction_solver import solve_coulomb
from .sensing import Sensing, sensing_preset
from .simulator import Simulator

__all__ = ["Actuator", "Sensing", "Simulator", "sensing_preset", "solve_coulomb"]
