"""The error model a ``calibration.json`` record names, on its robot: what the report and the
Meshcat scene rebuild the calibration with (its own module, so that ``calibrate``'s report does
not import the scene's geometry and drawing)."""

from __future__ import annotations

from pinocal.model.robot import load_robot


def error_model_of(calibration: dict):
    """The error model named in a calibration.json record, on its robot."""
    spec = calibration["robot"]
    robot = load_robot(
        spec.get("urdf") or spec["name"],
        spec.get("camera_frame"),
        spec.get("camera_offset"),
        spec.get("target_frame"),  # a target that rides on the robot (two chains)
        spec.get("target_offset"),
    )
    from pinocal.model.error_models.by_name import make_error_model

    level, block = calibration.get("error_model", "generic"), calibration.get("compliance")
    if not block:
        return make_error_model(robot, level)
    from pinocal.compliance import read_compliance_record  # and its joint table: only here

    return make_error_model(robot, level, True, read_compliance_record(block).payload)
