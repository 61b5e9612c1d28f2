"""Error models: how parameter errors move the joint placements of a copied model."""

from pinocal.model.error_models.base import ErrorModel, Parameter
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload
from pinocal.model.error_models.dh import DHErrorModel, space_arm_error_model
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.error_models.levels import LEVELS, LevelErrorModel, level_model

__all__ = [
    "LEVELS",
    "CompliantErrorModel",
    "DHErrorModel",
    "ErrorModel",
    "GenericErrorModel",
    "LevelErrorModel",
    "Parameter",
    "Payload",
    "level_model",
    "space_arm_error_model",
]
