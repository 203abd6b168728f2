"""Online identification of the dynamic parameters, and the adaptive estimated model."""

from .adaptive import Adaptation, AdaptationOptions
from .consistency import is_consistent, project, pseudo_inertia
from .estimator import ParameterEstimator
from .filter import MomentumFilter
from .identifier import IdentificationOptions, Identifier
from .margin import MarginRule
from .parameters import dynamic_parameters, friction_parameters, model_with, prior_scale
from .regressor import MomentumRegressor, friction_regressor, torque_regressor

__all__ = [
    "Adaptation",
    "AdaptationOptions",
    "IdentificationOptions",
    "Identifier",
    "MarginRule",
    "MomentumFilter",
    "MomentumRegressor",
    "ParameterEstimator",
    "dynamic_parameters",
    "friction_parameters",
    "friction_regressor",
    "is_consistent",
    "model_with",
    "prior_scale",
    "project",
    "pseudo_inertia",
    "torque_regressor",
]
