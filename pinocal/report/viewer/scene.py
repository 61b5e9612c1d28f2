"""The scene a window draws: its colours, its options (:class:`ViewOptions`) and its content
(:class:`CalibrationScene`)."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.robot import Robot
from pinocal.simulation.camera import Plate

log = logging.getLogger(__name__)


#: Model colours (0xRRGGBB) in the scene.
COLOURS = {"nominal": 0xD62728, "identified": 0x1F77B4, "true": 0x2CA02C}
CSS_COLOURS = {"nominal": "#d62728", "identified": "#1f77b4", "true": "#2ca02c"}
#: Direction of the viewpoint from the scene centre, in units of the scene radius.
VIEW_DIRECTION = np.array([0.8, -1.4, 0.7])
#: Vertical field of view of meshcat's default perspective camera [deg].
CAMERA_FOV_DEG = 75.0
#: What the arrows are measured from: the truth in the identifiable parameters, or the raw truth.
VIEWS = ("aligned", "absolute")
#: Observation kinds whose fixed frame is a tracker in the cell (the others see a target).
TRACKER_KINDS = ("tool-in-tracker", "point-in-tracker")
CAMERA_COLOUR, TRACKER_COLOUR, MARKER_COLOUR = 0x9467BD, 0x555B66, 0xFF7F0E


@dataclass(frozen=True)
class ViewOptions:
    """How the scene is drawn.

    Attributes:
        error_scale: Factor applied to the position errors drawn as arrows [m/m].
        frustum_depth: Depth of the camera frustums [m].
        frustum_half_angle: Half opening angle of the frustums [rad].
        camera_size: Camera body (width, height, depth) [m], drawn behind the lens.
        frame_duration: Time each configuration is shown in the animation [s].
        hole_radius: Radius of the plate's holes [m].
        plate_thickness: Thickness of the plate [m].
        tracker_size: Tracker body (length, height, depth) [m].
        tracker_cone: Depth [m] and half angle [rad] of the tracker's view cone.
        marker_radius: Radius of the marker spheres [m].
        colour_top: Error [m] drawn red by the error colour scale (None: the identified model's
            largest error, rounded up).
        shown: Index of the configuration drawn when the animation is not playing (None: the
            first); ``highest`` picks the one with the measured frame highest above the base.
        view_distance: Distance of the viewpoint from the scene centre [scene radii].
    """

    error_scale: float = 50.0
    frustum_depth: float = 0.12
    frustum_half_angle: float = np.deg2rad(25.0)
    camera_size: tuple[float, float, float] = (0.09, 0.06, 0.05)
    frame_duration: float = 1.0
    hole_radius: float = 0.025
    plate_thickness: float = 0.012
    tracker_size: tuple[float, float, float] = (0.6, 0.08, 0.08)
    tracker_cone: tuple[float, float] = (0.6, np.deg2rad(30.0))
    marker_radius: float = 0.012
    colour_top: float | None = None
    shown: int | str | None = None
    view_distance: float = 1.25


@dataclass(frozen=True)
class CalibrationScene:
    """What a view shows.

    Attributes:
        title: Page title.
        models: Robots by label (``nominal``, ``identified``, ``true``), same structure. ``true``
            is the truth of the chosen ``view`` (aligned: expressed in the identifiable
            parameters).
        calibration_qs: Calibration (or planned) configurations, shape (N, nq) [rad or m].
        reference_qs: Reference configurations, shape (M, nq) (M may be 0).
        plate: Plate pose and holes (target kinds).
        observation: The observation kind.
        tracker: Tracker pose in the base (tracker kinds), else None.
        markers: Marker positions in the measured frame, shape (K, 3) [m] (point kind).
        view: ``aligned`` or ``absolute``: what ``models["true"]`` is.
        plan: True for a plan (no errors: configurations to record).
        note: Extra legend text (HTML).
        bent: The joint compliance of the models it applies to, by label
            (:class:`pinocal.compliance.Compliance`): drawn where gravity bends them.
    """

    title: str
    models: dict[str, Robot]
    calibration_qs: np.ndarray
    reference_qs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    plate: Plate = field(default_factory=Plate)
    observation: str = "target-in-camera"
    tracker: pin.SE3 | None = None
    markers: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    view: str = "aligned"
    plan: bool = False
    note: str = ""
    bent: dict[str, Any] = field(default_factory=dict)

    @property
    def arm(self) -> Robot:
        """The model that draws the arm: identified if present, else nominal."""
        return self.models[self.arm_label]

    @property
    def arm_label(self) -> str:
        """``identified`` if present, else ``nominal``."""
        return "identified" if "identified" in self.models else "nominal"

    def seen(self, label: str, qs: npt.ArrayLike) -> np.ndarray:
        """The configurations model ``label`` is drawn at for joint readings qs: bent by gravity
        (``q + c * tau_g(q)``, the nominal robot's torques) for a model in :attr:`bent`."""
        if label not in self.bent:
            return np.asarray(qs)
        from pinocal.compliance import deflect

        return deflect(self.models["nominal"], self.bent[label], qs)

    @property
    def error_qs(self) -> np.ndarray:
        """Where tool-frame errors are drawn: the reference configurations, else calibration."""
        return self.reference_qs if len(self.reference_qs) else self.calibration_qs

    @property
    def base(self) -> str:
        """The model the arrows start from: the truth when known, else the identified model."""
        return "true" if "true" in self.models else "identified"

    @property
    def fixed_frame(self) -> pin.SE3:
        """The tracker pose, or the plate pose, in the base."""
        return self.tracker if self.tracker is not None else self.plate.oMc
