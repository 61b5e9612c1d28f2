"""Why a parameter of a two-chain robot is not identifiable, in the words of its branches.

A camera on one branch seeing a target on another measures only their relative pose
(:mod:`pinocal.model.two_chains`):

- a joint below the branch point carries both frames: any error of its placement moves the
  camera and the target alike and cancels exactly;
- an error at the end of the target's branch (the hand's last roll, the link's own pose) moves the
  target in its link as the board's pose does, and is absorbed by that nuisance;
- an error at the end of the camera's branch (the head's last joint) is absorbed by the camera
  correction, and the two branches' first yaw offsets meet only through their difference: those
  are combinations of kept parameters, which the analysis names with their coefficients.
"""

from __future__ import annotations

import numpy as np

from pinocal.model.error_models.base import ErrorModel
from pinocal.model.two_chains import shared_joints


def branch_reasons(
    error_model: ErrorModel, dropped: list[int], absorbed: np.ndarray
) -> dict[str, str]:
    """The reasons of the dropped parameters of a two-chain model that the branches explain.

    Args:
        error_model: The model (its robot has a target frame).
        dropped: Indices of the dropped parameters.
        absorbed: Per parameter, whether the nuisance absorbs its column (it moves the
            measurements, but only as the target's pose in its link does), shape (n,).

    Returns:
        {name: reason} for the parameters of shared joints and those the nuisance absorbs; the
        others keep the analysis's own reason.
    """
    robot = error_model.robot
    target = robot.target_frame_id
    if target is None:
        return {}
    model = robot.model
    shared = shared_joints(model, robot.camera_frame_id, target)
    G = error_model.placement_jacobian(error_model.zeros())
    blocks = np.abs(G).reshape(-1, 6, G.shape[1]).max(axis=1) > 0  # (placements, n)
    names = error_model.names
    words = ", ".join(model.names[j] for j in shared)
    out = {}
    for i in dropped:
        joints = [int(b) + 1 for b in np.flatnonzero(blocks[:, i]) if b + 1 < model.njoints]
        if joints and all(j in shared for j in joints):
            out[names[i]] = (
                f"moves {model.names[joints[0]]}, below the branch point: it carries both the "
                f"camera ({robot.camera_frame}) and the target ({robot.target_frame}) and moves "
                f"them alike, so it cancels exactly (joints shared by both chains: {words})"
            )
        elif absorbed[i]:
            out[names[i]] = (
                f"absorbed by the target's pose in {robot.target_frame} (the plate.* nuisance): "
                "it moves the target in that link as the board's own pose does"
            )
    return out
