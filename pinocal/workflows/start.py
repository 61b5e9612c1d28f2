"""Where a fit starts: zero parameter errors, with the measured frame's mount from a closed-form
hand-eye solution of the data when it explains them better than the nominal mount.
"""

from __future__ import annotations

import logging
from typing import cast

import numpy as np
import pinocchio as pin

from pinocal.exceptions import InvalidName, NotIdentifiable
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import Robot
from pinocal.observations import POSE_KINDS
from pinocal.observations.handeye import hand_eye_B, hand_eye_residual, solve_hand_eye
from pinocal.observations.measurements import Measurements, PointMeasurements

log = logging.getLogger(__name__)


START_METHODS = ("hand-eye", "nominal")


def mount_columns(model: ErrorModel) -> list[int] | None:
    """Columns of the measured frame's 6-D mount in a generic model, else None."""
    names = model.names
    prefix = f"{model.robot.camera_frame}_mount."
    columns = [i for i, name in enumerate(names) if name.startswith(prefix)]
    return columns if len(columns) == 6 else None


def start_parameters(
    model: ErrorModel, measurements: Measurements | PointMeasurements, observation: str, start: str
) -> np.ndarray:
    """The starting parameter errors: zero, with the mount from the hand-eye solution if it fits.

    Only pose kinds with a 6-D mount parameter (the generic model) get a hand-eye start; markers
    absorb the mount of the point kind, whose fixed frame the kind registers linearly itself.
    """
    if start not in START_METHODS:
        raise InvalidName("start", start, START_METHODS)
    p0 = model.zeros()
    columns = mount_columns(model)
    too_few = len(measurements) < 3  # the identifiability check then says what is missing
    if start == "nominal" or columns is None or observation not in POSE_KINDS or too_few:
        return p0
    mount = _hand_eye_mount(model, cast(Measurements, measurements), observation)  # a pose kind
    if mount is not None:
        p0[columns] = mount
    return p0


#: The last hand-eye start: its robot and data (by identity), kind, and mount correction. Every
#: error model is the nominal robot at zero errors, so the candidates of one calibration (the
#: ladder's, then the fit of its pick) share one start: it is solved once, not per candidate.
_LAST_START: list[tuple[Robot, Measurements, str, np.ndarray | None]] = []


def _hand_eye_mount(
    model: ErrorModel, measurements: Measurements, observation: str
) -> np.ndarray | None:
    """The mount correction log6(X) of the hand-eye solution, None where it explains the data
    no better than the nominal mount (or the hand-eye equations are degenerate)."""
    for robot, data, kind, mount in _LAST_START:
        if robot is model.robot and data is measurements and kind == observation:
            return None if mount is None else mount.copy()
    mount = _solve_mount(model, measurements, observation)
    _LAST_START[:] = [(model.robot, measurements, observation, mount)]
    return None if mount is None else mount.copy()


def _solve_mount(
    model: ErrorModel, measurements: Measurements, observation: str
) -> np.ndarray | None:
    A = Kinematics(model).poses(model.zeros(), measurements.qs)
    B = hand_eye_B(observation, measurements)
    try:
        X, Z = solve_hand_eye(A, B)
    except NotIdentifiable as exc:
        log.warning("no hand-eye start, using the nominal mount: %s", exc)
        return None
    Z_nominal = A[0] * B[0].inverse()
    if hand_eye_residual(A, B, X, Z) >= hand_eye_residual(A, B, pin.SE3.Identity(), Z_nominal):
        return None
    log.info("hand-eye start: mount corrected by %s", np.round(pin.log6(X).vector, 4))
    return pin.log6(X).vector
