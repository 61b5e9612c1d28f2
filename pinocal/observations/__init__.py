"""What a measurement is: one module per observation kind, and the measurement file.

Every kind follows :class:`~pinocal.observations.base.ObservationKind`: residual, its Jacobian
through the measured frame's pose, nuisance unknowns, noise in the sensor's frame, initial guess.
"""

from pinocal.observations.base import Nuisance, ObservationKind
from pinocal.observations.pixels import Pixels
from pinocal.observations.point_in_tracker import PointInTracker
from pinocal.observations.target_in_camera import TargetInCamera, check_formulation
from pinocal.observations.tool_in_tracker import ToolInTracker

#: Observation kinds by their command-line name: the registry a new kind's class is added to.
KINDS: dict[str, type[ObservationKind]] = {
    kind.name: kind for kind in (TargetInCamera, ToolInTracker, PointInTracker, Pixels)
}
#: The kind of a problem that names none: a camera on the arm seeing a fixed target.
DEFAULT_KIND = TargetInCamera.name
#: Kinds that report a full pose (x, y, z, qx, qy, qz, qw) per configuration.
POSE_KINDS = ("target-in-camera", "tool-in-tracker")

__all__ = [
    "DEFAULT_KIND",
    "KINDS",
    "POSE_KINDS",
    "Nuisance",
    "ObservationKind",
    "Pixels",
    "PointInTracker",
    "TargetInCamera",
    "ToolInTracker",
    "check_formulation",
]
