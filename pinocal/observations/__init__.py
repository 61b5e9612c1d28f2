"""What a measurement is: one module per observation kind, and the measurement file.

Every kind follows :class:`~pinocal.observations.base.ObservationKind`: residual, its Jacobian
through the measured frame's pose, nuisance unknowns, noise in the sensor's frame, initial guess.
"""

from pinocal.observations.base import Nuisance, ObservationKind
from pinocal.observations.pixels import Pixels
from pinocal.observations.point_in_tracker import PointInTracker
from pinocal.observations.target_in_camera import TargetInCamera
from pinocal.observations.tool_in_tracker import ToolInTracker

#: Observation kinds by their command-line name.
KINDS: dict[str, type[ObservationKind]] = {
    kind.name: kind for kind in (TargetInCamera, ToolInTracker, PointInTracker, Pixels)
}
#: Kinds that report a full pose (x, y, z, qx, qy, qz, qw) per configuration.
POSE_KINDS = ("target-in-camera", "tool-in-tracker")

__all__ = [
    "KINDS",
    "POSE_KINDS",
    "Nuisance",
    "ObservationKind",
    "Pixels",
    "PointInTracker",
    "TargetInCamera",
    "ToolInTracker",
]
