"""The paper's simulated scenario on the embedded space arm (SPEC section 2)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinocal.model.dh import split_name
from pinocal.model.error_models.dh import DHErrorModel, space_arm_error_model
from pinocal.model.robot import embedded_path
from pinocal.simulation.camera import NoiseModel, Plate


@dataclass(frozen=True)
class Case:
    """One of the paper's cases: N calibration configurations x R repetitions."""

    name: str
    n_calibration: int
    repetitions: int
    n_reference: int


@dataclass(frozen=True)
class Scenario:
    """Error model, injected truth, plate, noise and cases of the paper.

    Attributes:
        error_model: D-H/Hayati model of the space arm.
        p_true: The injected errors, shape (24,) [m, rad].
        plate: Calibration plate.
        noise: Camera noise.
        cases: The paper's two cases.
    """

    error_model: DHErrorModel
    p_true: np.ndarray
    plate: Plate
    noise: NoiseModel
    cases: tuple[Case, ...]


def to_si(name: str, value: float) -> float:
    """Convert a SPEC-table value (deg for angles, mm for lengths) of parameter ``name`` to SI."""
    kind, _ = split_name(name)
    return float(np.deg2rad(value)) if kind in ("theta", "alpha", "beta") else value * 1e-3


def paper_scenario() -> Scenario:
    """Load robots/space_arm/scenario.json."""
    data = json.loads((embedded_path("space_arm") / "scenario.json").read_text())
    model = space_arm_error_model()
    p_true = model.vector({k: to_si(k, v) for k, v in data["true_errors"].items()})
    rotation = pin.rpy.rpyToMatrix(*np.deg2rad(data["plate"]["rpy_deg"]))
    plate = Plate(pin.SE3(rotation, np.array(data["plate"]["position_m"], dtype=float)))
    noise = NoiseModel(
        data["noise"]["sigma_position_mm"] * 1e-3,
        float(np.deg2rad(data["noise"]["sigma_angle_deg"])),
    )
    cases = tuple(Case(**case) for case in data["cases"])
    return Scenario(model, p_true, plate, noise, cases)
