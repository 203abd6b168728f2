"""Simulation of the true plant."""

from .actuator import Actuator
from .friction_solver import solve_coulomb
from .simulator import Simulator

__all__ = ["Actuator", "Simulator", "solve_coulomb"]
