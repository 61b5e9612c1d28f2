"""The format of calibration.json: its version, its units, and the JSON Schema that ships with it.

The schema is ``calibration.schema.json`` beside this module (package data). A change that a
reader must know about (a key renamed, removed, or given another meaning or unit) bumps the major
version of :data:`SCHEMA_VERSION`; new keys bump the minor one.
"""

from __future__ import annotations

import json
from importlib import resources

from pinocal.model.error_models.base import ErrorModel

#: Version of the calibration.json format ("major.minor").
SCHEMA_VERSION = "1.1"
SCHEMA_FILE = "calibration.schema.json"


def calibration_schema() -> dict:
    """The JSON Schema (draft 2020-12) of calibration.json."""
    text = resources.files("pinocal.report").joinpath(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def units_block(model: ErrorModel) -> dict:
    """The ``units`` entry of calibration.json: the unit of every value that has no unit suffix.

    Parameters, standard errors and truths are in SI units (m, rad; a joint compliance in
    rad/(N m), or m/N for a prismatic joint); keys ending in ``_mm``,
    ``_mrad``, ``_deg`` or ``_s`` are in that unit.
    """
    return {
        "length": "m",
        "angle": "rad",
        "parameters": dict(zip(model.names, model.units, strict=True)),
        "applies_to": [
            "parameters",
            "standard_errors",
            "true_parameters",
            "start.p0",
            "prior.tolerances",
            "truth_comparison.parameters",
        ],
        "fixed_frame": "plate_standard_errors: tx, ty, tz [m]; rx, ry, rz [rad] (a local "
        "se(3) correction of the fixed frame)",
        "poses": "xyz [m]; quat_xyzw: unit quaternion (x, y, z, w)",
        "points": "[m] in the measured frame",
        "configurations": "Pinocchio configuration vectors: revolute joints [rad], prismatic "
        "[m], continuous joints as (cos, sin)",
        "k_w": "m^2/rad^2",
        "compliance": "joints.*.value and standard_error: rad/(N m) (m/N for a prismatic joint); "
        "gravity [m/s^2]; payload mass [kg], com [m]; fit: RMS of the training errors of the "
        "URDF alone and with the compliance [mm, mrad]; held: why a joint's compliance is 0",
        "suffixes": {"_mm": "mm", "_mrad": "mrad", "_deg": "deg", "_s": "s"},
        "paths": "relative to the folder of calibration.json; a packaged robot by its name",
    }
