"""pinocal: geometric calibration of URDF robot arms from hand-eye measurements, on Pinocchio."""

from pinocal.exceptions import (
    InvalidInput,
    InvalidName,
    NotConverged,
    NotIdentifiable,
    PinocalError,
)
from pinocal.fit.identifiability import Identifiability, analyse
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import CalibrationResult, LMOptions, PSOOptions, calibrate
from pinocal.model.error_models import DHErrorModel, ErrorModel, GenericErrorModel, Parameter
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot, load_robot
from pinocal.observations.measurements import Measurements
from pinocal.simulation.camera import NoiseModel, Plate, Visibility

__version__ = "0.1.0"

__all__ = [
    "CalibrationResult",
    "DHErrorModel",
    "ErrorModel",
    "GenericErrorModel",
    "Identifiability",
    "InvalidInput",
    "InvalidName",
    "Kinematics",
    "LMOptions",
    "Measurements",
    "NoiseModel",
    "NotConverged",
    "NotIdentifiable",
    "PSOOptions",
    "Parameter",
    "PinocalError",
    "Plate",
    "Problem",
    "Robot",
    "Visibility",
    "analyse",
    "calibrate",
    "load_robot",
]
