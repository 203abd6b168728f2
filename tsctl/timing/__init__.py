"""Timing laws :math:`s(t)` along a path, (5)."""

from .braked import Braked
from .constant import ConstantSpeed
from .custom import CustomTiming
from .paper import PaperTiming
from .rest_to_rest import RestToRest
from .timing_law import TimingLaw

__all__ = ["Braked", "ConstantSpeed", "CustomTiming", "PaperTiming", "RestToRest", "TimingLaw"]
