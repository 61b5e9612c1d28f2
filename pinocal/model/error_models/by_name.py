"""The error model of a level's name (``--error-model``): ``frames``, ``offsets``, ``dh``,
``generic``, each with or without joint compliance."""

from __future__ import annotations

from pinocal.exceptions import InvalidName
from pinocal.model.error_models.base import ErrorModel
from pinocal.model.error_models.compliance import CompliantErrorModel, Payload
from pinocal.model.error_models.dh import space_arm_error_model
from pinocal.model.error_models.generic import GenericErrorModel
from pinocal.model.error_models.levels import LEVELS, level_model
from pinocal.model.robot import Robot

ERROR_MODELS = LEVELS  # frames, offsets, dh, generic: smallest first


def make_error_model(
    robot: Robot, kind: str, compliance: bool = False, payload: Payload | None = None
) -> ErrorModel:
    """The error model of a level (:mod:`pinocal.model.error_models.levels`) for ``robot``.

    ``generic`` is the 6-D model of any arm; ``frames``, ``offsets`` and ``dh`` are reductions of
    it, except the space arm's ``dh``, which is the paper's D-H/Hayati table.

    Args:
        robot: The arm.
        kind: The level.
        compliance: Add one joint compliance under gravity per joint
            (:class:`~pinocal.model.error_models.compliance.CompliantErrorModel`).
        payload: The payload on the measured frame (with ``compliance``).
    """
    if kind not in ERROR_MODELS:
        raise InvalidName("error model", kind, ERROR_MODELS)
    if kind == "generic":
        model: ErrorModel = GenericErrorModel(robot)
    elif kind == "dh" and robot.name == "space_arm":
        model = space_arm_error_model(robot)
    else:
        model = level_model(robot, kind)
    return CompliantErrorModel(model, payload) if compliance else model
