"""pinocal: geometric calibration of URDF robot arms from hand-eye measurements, on Pinocchio."""

from pinocal.error_models import DHErrorModel, ErrorModel, GenericErrorModel, Parameter
from pinocal.exceptions import (
    InvalidInput,
    InvalidName,
    NotConverged,
    NotIdentifiable,
    PinocalError,
)
from pinocal.identifiability import Identifiability, analyse
from pinocal.kinematics import Kinematics
from pinocal.measurements import Measurements
from pinocal.problem import Problem
from pinocal.robot import Robot, load_robot
from pinocal.simulation import NoiseModel, Plate, Visibility
from pinocal.solvers import CalibrationResult, LMOptions, PSOOptions, calibrate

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
