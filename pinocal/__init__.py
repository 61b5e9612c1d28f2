"""pinocal: geometric calibration of URDF robot arms from hand-eye measurements, on Pinocchio.

The public names are imported on first use (module ``__getattr__``), so ``import pinocal`` is
cheap and has no side effects: ``pinocal --help`` and each subcommand import only what they use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinocal.lazy import lazy_names

__version__ = "0.1.0"

# public name -> the submodule that defines it
_SOURCES = {
    "InvalidInput": "pinocal.exceptions",
    "InvalidName": "pinocal.exceptions",
    "NotConverged": "pinocal.exceptions",
    "NotIdentifiable": "pinocal.exceptions",
    "PinocalError": "pinocal.exceptions",
    "Identifiability": "pinocal.fit.identifiability",
    "analyse": "pinocal.fit.identifiability",
    "Problem": "pinocal.fit.problem",
    "CalibrationResult": "pinocal.fit.solvers",
    "LMOptions": "pinocal.fit.solvers",
    "PSOOptions": "pinocal.fit.solvers",
    "calibrate": "pinocal.fit.solvers",
    "DHErrorModel": "pinocal.model.error_models",
    "ErrorModel": "pinocal.model.error_models",
    "GenericErrorModel": "pinocal.model.error_models",
    "Parameter": "pinocal.model.error_models",
    "Kinematics": "pinocal.model.kinematics",
    "Robot": "pinocal.model.robot",
    "load_robot": "pinocal.model.robot",
    "Measurements": "pinocal.observations.measurements",
    "NoiseModel": "pinocal.simulation.camera",
    "FileCalibration": "pinocal.jobs.calibrate",
    "calibrate_files": "pinocal.jobs.calibrate",
    "SimulatedFiles": "pinocal.jobs.simulate",
    "simulate_files": "pinocal.jobs.simulate",
    "PlanOptions": "pinocal.jobs.plan_options",
    "plan_job": "pinocal.jobs.plan",
    "DemoOptions": "pinocal.jobs.demo",
    "demo_job": "pinocal.jobs.demo",
    "DetectOptions": "pinocal.jobs.detect",
    "detect_job": "pinocal.jobs.detect",
    "ExampleOptions": "pinocal.jobs.example",
    "example_job": "pinocal.jobs.example",
    "ViewOptions": "pinocal.jobs.view",
    "view_job": "pinocal.jobs.view",
    "CheckResult": "pinocal.check.job",
    "check_files": "pinocal.check.job",
    "paper_scenario": "pinocal.simulation.scenario",
    "sample_calibration_configurations": "pinocal.simulation.camera",
    "simulate_measurements": "pinocal.simulation.camera",
    "view_stats": "pinocal.report.validation",
    "CalibratedArm": "pinocal.geometric_compensation",
    "compensate_geometry": "pinocal.geometric_compensation",
    "load_calibrated_arm": "pinocal.geometric_compensation",
    "Plate": "pinocal.simulation.camera",
    "Visibility": "pinocal.simulation.camera",
}

__all__ = [
    "CalibratedArm",
    "CalibrationResult",
    "CheckResult",
    "DHErrorModel",
    "DemoOptions",
    "DetectOptions",
    "ErrorModel",
    "ExampleOptions",
    "FileCalibration",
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
    "PlanOptions",
    "Plate",
    "Problem",
    "Robot",
    "SimulatedFiles",
    "ViewOptions",
    "Visibility",
    "analyse",
    "calibrate",
    "calibrate_files",
    "check_files",
    "compensate_geometry",
    "demo_job",
    "detect_job",
    "example_job",
    "load_calibrated_arm",
    "load_robot",
    "paper_scenario",
    "plan_job",
    "sample_calibration_configurations",
    "simulate_files",
    "simulate_measurements",
    "view_job",
    "view_stats",
]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from __getattr__
    from pinocal.check.job import CheckResult, check_files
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
    from pinocal.geometric_compensation import (
        CalibratedArm,
        compensate_geometry,
        load_calibrated_arm,
    )
    from pinocal.jobs.calibrate import FileCalibration, calibrate_files
    from pinocal.jobs.demo import DemoOptions, demo_job
    from pinocal.jobs.detect import DetectOptions, detect_job
    from pinocal.jobs.example import ExampleOptions, example_job
    from pinocal.jobs.plan import plan_job
    from pinocal.jobs.plan_options import PlanOptions
    from pinocal.jobs.simulate import SimulatedFiles, simulate_files
    from pinocal.jobs.view import ViewOptions, view_job
    from pinocal.model.error_models import DHErrorModel, ErrorModel, GenericErrorModel, Parameter
    from pinocal.model.kinematics import Kinematics
    from pinocal.model.robot import Robot, load_robot
    from pinocal.observations.measurements import Measurements
    from pinocal.report.validation import view_stats
    from pinocal.simulation.camera import (
        NoiseModel,
        Plate,
        Visibility,
        sample_calibration_configurations,
        simulate_measurements,
    )
    from pinocal.simulation.scenario import paper_scenario


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals(), __all__)
