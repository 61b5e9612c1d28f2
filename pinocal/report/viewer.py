"""Meshcat view of a calibration or a plan: the arm, the target or tracker, and the errors.

The scene shows, in the robot base frame Σ0:

- the arm (the identified model if there is one) stepping through the calibration (or planned)
  configurations as a Meshcat animation ("Animations" → play); the measured frame goes with it:
  a camera drawn to scale (body and view frustum) for camera kinds, a triad and the marker spheres
  for tracker kinds;
- the fixed frame: the calibration plate with its 4 holes at its pose, or, for ``tool-in-tracker``
  and ``point-in-tracker``, the tracker (a box, its triad and its view cone);
- at the configuration shown, the measured frame's position error of each model as an arrow
  scaled by ``ViewOptions.error_scale``, in the **aligned** view by default: from the truth
  expressed in the identifiable parameters (:func:`pinocal.report.validation.equivalent_truth`,
  green) to the nominal (red) and identified (blue) models, i.e. what the calibration can and did
  correct; the base offset and other unidentifiable combinations are left out. In the
  **absolute** view the arrows start from the raw truth. Without a truth the red arrow is the
  correction the calibration made (nominal against identified);
- under ``all_configurations`` (hidden; tick it in the controls' scene tree), every
  configuration at once: the camera or triad at each, and a sphere at the measured frame
  coloured by the identified model's error (green 0 → red at the scale's top), where arrows
  would clutter.

A plan (``pinocal plan``'s plan.json) shows the arm stepping through the planned configurations,
a triad (and frustum) at each, the tour joining them, and the target or tracker.

The arm's mesh files are sent once each, as binary triangle meshes split per material
(:func:`mesh_parts`), and the configurations are joint transforms of the one arm: a static page
of 40 configurations of the UR5 is about 3 MB, of which 0.85 MB is meshcat's viewer script.
Meshcat 0.3.2's bundled viewer would parse a Collada (``.dae``) file itself and, in its
``merge_geometries``, drop the sub-meshes that carry a second material (the UR5's shoulder and
wrist housings; meshcat-dev/meshcat PR #170); the file's text is also 4 times the size.

A scene is built into any meshcat window. :class:`SceneRecorder` is a window that only records the
commands, so a self-contained static page is written without starting a server; :func:`serve`
starts Meshcat's server (on 127.0.0.1) for a live view. Meshcat is imported lazily.
"""

from __future__ import annotations

import functools
import json
import logging
import uuid
from dataclasses import dataclass, field
from html import escape as html_escape
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.io import pose_from_record, write_text_atomic
from pinocal.model.robot import Robot, camera_in_base, camera_pose, load_robot, target_in_base
from pinocal.observations.words import words
from pinocal.report.truth import truth_model as generic_of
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


# --- loading a scene from an output folder ------------------------------------------------------


def plate_from_xyzquat(xyzquat: npt.ArrayLike) -> Plate:
    """A plate at pose (x, y, z, qx, qy, qz, qw) [m] in the base."""
    return Plate(pose_from_record(xyzquat, "plate_pose"))


def load_scene(
    folder: str | Path, case: str | None = None, solver: str | None = None, view: str = "aligned"
) -> CalibrationScene:
    """The scene of a ``demo`` (results.json) or ``calibrate`` folder, or of a ``plan``.

    Args:
        folder: Output folder, or a plan's JSON file (plan.json, with its plan CSV beside it), or
            a folder holding plan.json.
        case: Demo case name (default: the last case).
        solver: Demo solver whose parameters are shown (default ``lm`` if present).
        view: ``aligned`` (default) or ``absolute``: where the error arrows start.

    Raises:
        InvalidInput: The folder has neither results.json, calibration.json nor plan.json, or
            they lack the configurations.
    """
    folder = Path(folder)
    if folder.is_file() and folder.suffix == ".json":
        record = _read_json(folder)
        if "planned" in record:
            return scene_from_plan(record, folder)
        if "calibration_qs" in record:
            return scene_from_calibration(record, view)
        raise InvalidInput(f"{folder}: neither a plan.json nor a calibration.json")
    if (folder / "calibration.json").is_file():
        return scene_from_calibration(_read_json(folder / "calibration.json"), view)
    if (folder / "results.json").is_file():
        return scene_from_demo(_read_json(folder / "results.json"), case, solver, view)
    if (folder / "plan.json").is_file():
        return scene_from_plan(_read_json(folder / "plan.json"), folder / "plan.json")
    raise InvalidInput(f"{folder}: no calibration.json, results.json or plan.json to view")


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{path}: not valid JSON ({exc})") from exc


def _pick(items: list[dict], name: str | None, kind: str) -> dict:
    names = [item["name"] for item in items]
    if name is None:
        return items[-1]
    if name not in names:
        raise InvalidName(kind, name, names)
    return items[names.index(name)]


def _require(record: dict, keys: tuple[str, ...], where: str) -> None:
    missing = [k for k in keys if k not in record]
    if missing:
        raise InvalidInput(
            f"{where} lacks {', '.join(missing)}; re-run the command with this pinocal version"
        )


def check_view(view: str) -> str:
    """``view`` if it is one of :data:`VIEWS`."""
    if view not in VIEWS:
        raise InvalidName("view", view, VIEWS)
    return view


def truth_in_view(
    model: Any,
    p_true: np.ndarray,
    free: list[str],
    qs: np.ndarray,
    view: str,
    observation: str = "target-in-camera",
    points: np.ndarray | None = None,
    true_model: Any = None,
) -> np.ndarray:
    """The true parameter vector (of ``model``) the arrows start from in ``view``.

    Aligned: the truth expressed in the ``free`` (identified) parameters, fitted to what the
    kind ``observation`` measures of the truth at ``qs`` (measured-frame poses, or marker
    positions ``points``; :func:`pinocal.report.validation.equivalent_truth`); the
    unidentifiable combinations (base offset, ...) that no calibration can see are left out.
    ``true_model``: the model of ``p_true`` when it is not ``model`` (a level's generic model;
    only the aligned view converts it).
    """
    if check_view(view) == "absolute":
        return p_true
    from pinocal.report.validation import equivalent_truth

    index = tuple(model.names.index(name) for name in free if name in model.names)
    return equivalent_truth(model, p_true, index, qs, observation, points, true_model)


def scene_from_demo(
    results: dict, case: str | None = None, solver: str | None = None, view: str = "aligned"
) -> CalibrationScene:
    """Scene of one case of a demo's results.json (space arm, D-H error model, known truth)."""
    from pinocal.model.error_models import space_arm_error_model

    record = _pick(results["cases"], case, "case")
    _require(record, ("calibration_qs", "reference_qs", "plate_pose"), f"case {record['name']!r}")
    solvers = record["solvers"]
    solver = solver or ("lm" if "lm" in solvers else next(iter(solvers)))
    if solver not in solvers:
        raise InvalidName("solver", solver, solvers)
    model = space_arm_error_model()
    qs = np.asarray(record["calibration_qs"], dtype=float)
    reference = np.asarray(record["reference_qs"], dtype=float)
    p_true = model.vector(record["true_errors"])
    free = record.get("identified") or list(model.names)
    p_view = truth_in_view(model, p_true, free, _stack(qs, reference), view)
    models = {
        "nominal": model.robot,
        "identified": model.apply(model.vector(solvers[solver]["parameters"])),
        "true": model.apply(p_view),
    }
    return CalibrationScene(
        f"pinocal demo: case {record['name']}, {solver}",
        models,
        qs,
        reference,
        plate_from_xyzquat(record["plate_pose"]),
        view=view,
    )


def _stack(qs: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.vstack([qs, reference]) if len(reference) else qs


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
    from pinocal.compliance import read_compliance_record
    from pinocal.model.error_models.by_name import make_error_model

    level, block = calibration.get("error_model", "generic"), calibration.get("compliance")
    if not block:
        return make_error_model(robot, level)
    return make_error_model(robot, level, True, read_compliance_record(block).payload)


def scene_from_calibration(calibration: dict, view: str = "aligned") -> CalibrationScene:
    """Scene of a ``pinocal calibrate`` calibration.json (truth shown only if recorded)."""
    _require(calibration, ("robot", "parameters", "calibration_qs"), "calibration.json")
    check_view(view)
    model = error_model_of(calibration)
    qs = np.asarray(calibration["calibration_qs"], dtype=float)
    reference = np.asarray(calibration.get("reference_qs") or np.zeros((0, qs.shape[1])))
    models = {
        "nominal": model.robot,
        "identified": model.apply(model.vector(calibration["parameters"])),
    }
    if calibration.get("true_parameters"):
        models["true"] = true_robot(model, calibration, _stack(qs, reference), view)
    observation = calibration.get("observation", "target-in-camera")
    fixed = calibration.get("fixed_frame_pose", calibration.get("plate_pose"))
    oMf = pose_from_record(fixed, "fixed_frame_pose") if fixed is not None else None
    tracker, plate = None, Plate()
    if observation in TRACKER_KINDS:
        tracker = oMf if oMf is not None else _tracker_in_view(model.robot, qs)
    else:
        plate = Plate(oMf) if oMf is not None else _plate_in_view(model.robot, qs)
    bent = bent_models(calibration, models)
    return CalibrationScene(
        f"pinocal calibrate: {calibration['robot'].get('name', '')}, "
        f"{words(observation).measured} ({observation})",
        models,
        qs,
        reference,
        plate,
        observation,
        tracker,
        markers_from_record(calibration.get("points")),
        view,
        note=f"{' and '.join(bent)}: drawn bent by gravity (joint compliance)" if bent else "",
        bent=bent,
    )


def bent_models(calibration: dict, models: dict[str, Robot]) -> dict[str, Any]:
    """The joint compliance of the identified model (the ``compliance`` block) and of the truth
    (its ``<joint>.compliance`` parameters), by label; empty for a geometric calibration."""
    from dataclasses import replace

    from pinocal.compliance import read_compliance_record
    from pinocal.model.error_models.compliance import SUFFIX

    block = calibration.get("compliance")
    if not block:
        return {}
    identified = read_compliance_record(block)
    bent = {"identified": identified}
    truth = calibration.get("true_parameters") or {}
    values = {name[: -len(SUFFIX)]: v for name, v in truth.items() if name.endswith(SUFFIX)}
    if "true" in models and values:
        bent["true"] = replace(identified, values=values, standard_errors={})
    return bent


def true_robot(model: Any, calibration: dict, qs: np.ndarray, view: str) -> Robot:
    """The true robot of a calibration.json in ``view`` (see :func:`truth_in_view`).

    ``pinocal simulate`` writes the truth in the generic model, so with a reduced level
    (frames, offsets, dh) the truth is in the level's generic model; the aligned truth is then
    fitted in the level's own identified parameters (the span and gauge of its estimate).

    Raises:
        InvalidInput: The truth's parameters are neither the model's nor its generic model's.
    """
    truth = calibration["true_parameters"]
    free = calibration.get("estimated") or calibration.get("identified") or list(model.names)
    observation = calibration.get("observation", "target-in-camera")
    markers = markers_from_record(calibration.get("points"))
    points = markers if len(markers) else None
    if set(truth) <= set(model.names):
        p_true = model.vector(truth)
        return model.apply(truth_in_view(model, p_true, free, qs, view, observation, points))
    generic = generic_of(model)
    if generic is model or not set(truth) <= set(generic.names):
        unknown = sorted(set(truth) - set(model.names))
        raise InvalidInput(f"true_parameters {', '.join(unknown[:5])} are not in this model")
    p_true = generic.vector(truth)
    if check_view(view) == "absolute":
        return generic.apply(p_true)
    return model.apply(truth_in_view(model, p_true, free, qs, view, observation, points, generic))


def markers_from_record(points: dict | None) -> np.ndarray:
    """Marker positions (K, 3) [m] from ``{id: [x, y, z]}`` (in id order), or (0, 3)."""
    if not points:
        return np.zeros((0, 3))
    ids = sorted(points, key=lambda k: (len(str(k)), str(k)))
    values = np.array([points[k] for k in ids], dtype=float)
    if values.ndim != 2 or values.shape[1] != 3:
        raise InvalidInput(f"points must map marker ids to [x, y, z]; got {points}")
    return values


def plan_csv(path: Path) -> Path:
    """The plan CSV beside a plan's JSON record (``pinocal plan`` writes ``<stem>.csv``)."""
    csv = path.with_suffix(".csv")
    if csv.is_file():
        return csv
    others = sorted(path.parent.glob("*.csv"))
    if len(others) == 1:
        return others[0]
    raise InvalidInput(f"{path}: no plan file {csv.name} beside it")


def scene_from_plan(record: dict, path: Path) -> CalibrationScene:
    """Scene of a plan: the arm through the planned configurations and the target or tracker.

    Args:
        record: plan.json (``observation``, ``robot``, ``urdf``, ``measured_frame``, ``offset``
            and its ``offset_frame``, ``fixed_frame_pose``, ``planned``; a plan written before
            ``offset_frame`` puts its offset on the robot's default frame).
        path: Where plan.json was read; the configurations come from the plan CSV beside it.
    """
    from pinocal.plan.planfile import read_plan

    _require(record, ("robot", "observation", "planned"), f"{path}")
    offset = record.get("offset")  # the measured frame's mount on offset_frame, added again
    robot = load_robot(
        record.get("urdf") or record["robot"],
        record.get("offset_frame") if offset is not None else record.get("measured_frame"),
        offset,
        target_frame=record.get("target_frame"),  # a target on the robot: the board in the hand
        target_offset=record.get("target_offset"),
    )
    qs = read_plan(plan_csv(path), robot)
    observation = record["observation"]
    fixed = record.get("fixed_frame_pose")
    oMf = pose_from_record(fixed, "fixed_frame_pose") if fixed is not None else None
    tracker, plate = None, Plate()
    if observation in TRACKER_KINDS:
        tracker = oMf if oMf is not None else _tracker_in_view(robot, qs)
    else:
        plate = Plate(oMf) if oMf is not None else _plate_in_view(robot, qs)
    planned, random = (record[k].get("predicted_pose_error", {}) for k in ("planned", "random"))
    note = ""
    if planned and random:
        note = (
            f"Predicted RMS pose error over the workspace: planned "
            f"{planned['position_rms_mm']:.3f} mm / {planned['orientation_rms_mrad']:.3f} mrad, "
            f"random set of the same size {random['position_rms_mm']:.3f} mm / "
            f"{random['orientation_rms_mrad']:.3f} mrad (criterion {record.get('criterion', '?')})."
        )
    return CalibrationScene(
        f"pinocal plan: {robot.name}, {len(qs)} configurations ({observation})",
        {"nominal": robot},
        qs,
        np.zeros((0, qs.shape[1])),
        plate,
        observation,
        tracker,
        view="absolute",
        plan=True,
        note=note,
    )


def _plate_in_view(robot: Robot, qs: np.ndarray) -> Plate:
    """Without a plate estimate: a plate 0.6 m in front of the first camera pose."""
    oMt = camera_pose(robot, robot.model.createData(), qs[0])
    return Plate(oMt * pin.SE3(pin.rpy.rpyToMatrix(np.pi, 0, 0), np.array([0, 0, 0.6])))


def _tracker_in_view(robot: Robot, qs: np.ndarray) -> pin.SE3:
    """Without a tracker estimate: 1.5 m along the base's x axis, looking back (z along -x)."""
    reach = float(np.max(np.linalg.norm(tool_positions(robot, qs), axis=1)))
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, -np.pi / 2, 0.0), np.array([reach + 1.0, 0, reach / 2]))


# --- geometry -----------------------------------------------------------------------------------


def plate_mesh(plate: Plate, options: ViewOptions) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and faces (F, 3) of the plate with its holes, top face at z = 0."""
    import trimesh
    from shapely.geometry import Point, box

    half = plate.size / 2
    outline = box(-half, -half, half, half)
    for x, y, _ in plate.holes:
        outline = outline.difference(Point(x, y).buffer(options.hole_radius, 32))
    mesh = trimesh.creation.extrude_polygon(outline, options.plate_thickness)
    vertices = np.asarray(mesh.vertices) - [0.0, 0.0, options.plate_thickness]
    return vertices, np.asarray(mesh.faces)


def frustum_points(depth: float, half_angle: float) -> np.ndarray:
    """Line-segment end points (3, 16) of a camera frustum along +z of the camera [m]."""
    w = depth * np.tan(half_angle)
    corners = [np.array([sx * w, sy * w, depth]) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    segments = []
    for i, corner in enumerate(corners):
        segments += [np.zeros(3), corner, corner, corners[(i + 1) % 4]]
    return np.array(segments).T


def arrow_transform(start: npt.ArrayLike, end: npt.ArrayLike) -> np.ndarray | None:
    """4x4 pose of a unit-height cylinder (axis y) scaled to span start -> end, None if empty."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = end - start
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return None
    R = _y_towards(d / length)
    T = np.eye(4)
    T[:3, :3] = R @ np.diag([1.0, length, 1.0])
    T[:3, 3] = (start + end) / 2
    return T


def _y_towards(direction: np.ndarray) -> np.ndarray:
    """A rotation whose y axis is the unit vector ``direction``."""
    y = direction
    helper = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def error_colour(error: float, top: float) -> int:
    """0xRRGGBB of an error [m] on a green (0) → yellow → red (>= top) scale."""
    t = float(np.clip(error / top, 0.0, 1.0)) if top > 0 else 1.0
    red = min(1.0, 2 * t)
    green = min(1.0, 2 * (1 - t))
    return (int(255 * red) << 16) | (int(200 * green) << 8) | 0x20


def nice_ceiling(value: float) -> float:
    """The smallest of 1, 2, 5 × 10^k that is >= value (> 0)."""
    if value <= 0:
        return 1e-3
    exponent = np.floor(np.log10(value))
    for mantissa in (1.0, 2.0, 5.0, 10.0):
        if mantissa * 10**exponent >= value * (1 - 1e-12):
            return float(mantissa * 10**exponent)
    return float(10 ** (exponent + 1))


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The URDF's visual geometry attached to ``robot.model`` (meshes resolved by package://)."""
    if robot.urdf is None:
        raise InvalidInput(f"robot {robot.name!r} has no URDF: nothing to draw")
    dirs = [str(p) for p in Path(robot.urdf).resolve().parents]
    return pin.buildGeomFromUrdf(
        robot.model, str(robot.urdf), pin.GeometryType.VISUAL, package_dirs=dirs
    )


#: Mesh files read with trimesh and sent as binary meshes, one per material.
MESH_SUFFIXES = (".dae", ".stl", ".obj", ".ply", ".glb", ".gltf", ".off")


@dataclass(frozen=True)
class MeshPart:
    """The triangles of one material of a mesh file, as they are sent to the viewer.

    Attributes:
        vertices: Vertex positions (V, 3), float32, in the file's units (placement and
            ``meshScale`` are applied by the node's transform).
        normals: Unit vertex normals (V, 3) × 127, int8 (a normalised attribute), or None for a
            faceted part (the file gives each triangle its own normal): it is drawn with flat
            shading, and its vertices are shared between triangles.
        faces: Vertex indices (F, 3), uint16 when V < 65536, else uint32.
        colour: Material colour 0xRRGGBB.
        opacity: Material opacity in [0, 1].
    """

    vertices: np.ndarray
    normals: np.ndarray | None
    faces: np.ndarray
    colour: int
    opacity: float


@functools.lru_cache(maxsize=128)
def mesh_parts(path: str) -> tuple[MeshPart, ...]:
    """The meshes of a file (Collada, STL, OBJ, ...), one :class:`MeshPart` per material.

    The file's scene graph is flattened (each sub-mesh moved by its node's transform, as the
    viewer's own loader and Pinocchio's do), then the sub-meshes of one colour are joined, so a
    Collada file with a housing of a second material gives two parts and both are drawn.

    Raises:
        InvalidInput: trimesh cannot read the file or it holds no triangles.
    """
    import trimesh

    try:
        loaded: Any = trimesh.load(path, force="scene", process=False)
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, XML errors)
        raise InvalidInput(f"{path}: not a mesh trimesh can read ({exc})") from exc
    groups: dict[tuple[int, float], list[Any]] = {}
    for mesh in loaded.dump(concatenate=False):
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            groups.setdefault(_mesh_colour(mesh), []).append(mesh)
    if not groups:
        raise InvalidInput(f"{path}: no triangles to draw")
    return tuple(_joined(meshes, *key) for key, meshes in groups.items())


def _mesh_colour(mesh: Any) -> tuple[int, float]:
    """(0xRRGGBB, opacity) of a trimesh mesh's material (its main colour for textures)."""
    visual = mesh.visual
    material = getattr(visual, "material", None)
    try:
        rgba = np.asarray(material.main_color if material is not None else visual.main_color)
    except (AttributeError, ValueError):
        rgba = np.array([230, 230, 230, 255])
    r, g, b, a = (int(v) for v in np.asarray(rgba, dtype=float).ravel()[:4])
    return (r << 16) | (g << 8) | b, round(a / 255, 3)


def _joined(meshes: list[Any], colour: int, opacity: float) -> MeshPart:
    vertices, normals, faces, offset = [], [], [], 0
    for mesh in meshes:
        vertices.append(np.asarray(mesh.vertices, dtype=np.float32))
        normals.append(np.asarray(mesh.vertex_normals, dtype=float))
        faces.append(np.asarray(mesh.faces, dtype=np.int64) + offset)
        offset += len(mesh.vertices)
    positions, index = np.vstack(vertices), np.vstack(faces)
    unit = np.clip(np.vstack(normals), -1, 1)
    corners = np.round(unit * 127).astype(np.int8)[index]  # (F, 3, 3)
    faceted = bool(np.mean(np.all(corners == corners[:, :1], axis=(1, 2))) > 0.99)
    # Collada files repeat a vertex for each triangle with its own normal (the Panda's, 2.7 per
    # triangle, normals a few degrees apart): a faceted part needs no normals (flat shading) and
    # shares its vertices; a smooth one merges the vertices of one position whose normals fall in
    # one bin of 1/4 per component (about 15 deg: sharper edges stay sharp), normals averaged.
    keys = positions.view(np.uint8)
    if not faceted:
        keys = np.hstack([keys, np.round(unit * 4).astype(np.int8).view(np.uint8)])
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    index = inverse[index]
    directions = None
    if not faceted:
        summed = np.zeros((len(first), 3))
        np.add.at(summed, inverse, unit)
        lengths = np.linalg.norm(summed, axis=1, keepdims=True)
        summed = np.divide(summed, lengths, out=np.zeros_like(summed), where=lengths > 0)
        directions = np.round(summed * 127).astype(np.int8)
    packed = MeshPart(
        positions[first],
        directions,
        index.astype(np.uint16 if len(first) < 2**16 else np.uint32),
        colour,
        opacity,
    )
    for array in (packed.vertices, packed.normals, packed.faces):
        if array is not None:
            array.setflags(write=False)  # shared through the cache
    return packed


#: msgpack extension codes and three.js array types of the viewer's typed arrays.
_TYPED = {
    np.dtype(np.int8): (0x11, "Int8Array"),
    np.dtype(np.uint16): (0x14, "Uint16Array"),
    np.dtype(np.uint32): (0x16, "Uint32Array"),
    np.dtype(np.float32): (0x17, "Float32Array"),
}


class MeshPartGeometry:
    """A :class:`MeshPart` as a three.js ``BufferGeometry`` for ``meshcat.geometry.Mesh``.

    meshcat's own ``TriangularMeshGeometry`` sends no normals (the viewer then averages them
    over shared vertices, rounding every edge) and only 32-bit arrays; this sends int8 normals
    (none for a faceted part) and 16-bit indices: 12-15 bytes per vertex and 6 per triangle.
    """

    def __init__(self, part: MeshPart) -> None:
        self.part = part
        self.uuid = str(uuid.uuid1())

    # The interface of meshcat.geometry.Geometry, whose module is imported only when drawing.
    def intrinsic_transform(self) -> np.ndarray:
        """The geometry's own pose in its object (none: the identity)."""
        return np.eye(4)

    def lower_in_object(self, object_data: dict) -> str:
        """Add the geometry to a ``set_object`` command's data; its uuid."""
        object_data.setdefault("geometries", []).append(self.lower(object_data))
        return self.uuid

    def lower(self, object_data: Any) -> dict:
        """The geometry's entry of a meshcat ``set_object`` command."""
        part = self.part
        attributes = {"position": _typed_array(part.vertices, 3)}
        if part.normals is not None:
            attributes["normal"] = _typed_array(part.normals, 3, normalized=True)
        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {"attributes": attributes, "index": _typed_array(part.faces, 1)},
        }


def _typed_array(array: np.ndarray, item_size: int, normalized: bool = False) -> dict:
    import umsgpack

    code, name = _TYPED[array.dtype]
    data = umsgpack.Ext(code, np.ascontiguousarray(array).tobytes())
    return {"itemSize": item_size, "type": name, "array": data, "normalized": normalized}


def has_mesh_file(obj: Any) -> bool:
    """Whether a geometry object is drawn from a mesh file :func:`mesh_parts` reads."""
    path = Path(obj.meshPath) if obj.meshPath else None
    return path is not None and path.suffix.lower() in MESH_SUFFIXES and path.is_file()


def joint_poses(robot: Robot, q: npt.ArrayLike) -> list[np.ndarray]:
    """Homogeneous poses oMi (4x4) [m] of joints 1..njoints-1 at q."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return [data.oMi[j].homogeneous for j in range(1, robot.model.njoints)]


def tool_positions(robot: Robot, qs: npt.ArrayLike) -> np.ndarray:
    """Measured-frame positions [m] in the base at each configuration, shape (N, 3)."""
    data = robot.model.createData()
    return np.array([camera_in_base(robot, data, q).translation for q in np.asarray(qs)])


def tool_poses(robot: Robot, qs: npt.ArrayLike) -> list[np.ndarray]:
    """Measured-frame poses (4x4) [m] in the base at each configuration."""
    data = robot.model.createData()
    return [camera_in_base(robot, data, q).homogeneous for q in np.asarray(qs)]


def board_poses(robot: Robot, plate: Plate, qs: npt.ArrayLike) -> list[np.ndarray] | None:
    """A target that rides on the robot (two chains): its poses (4x4) [m] in the base at each
    configuration, ``plate.oMc`` being its pose in its link; None for a target in the world."""
    if robot.target_frame is None:
        return None
    data = robot.model.createData()
    return [target_in_base(robot, data, q, plate.oMc).homogeneous for q in np.asarray(qs)]


def error_vectors(
    scene: CalibrationScene, qs: npt.ArrayLike | None = None
) -> dict[str, np.ndarray]:
    """Position error [m] of each model against ``scene.base`` at ``qs``, {label: (N, 3)}.

    In the aligned view the base is the truth in the identifiable parameters; without a truth it
    is the identified model (so ``nominal``'s vectors are the correction, with the sign flipped).
    """
    qs = scene.calibration_qs if qs is None else np.asarray(qs)
    base = tool_positions(scene.models[scene.base], scene.seen(scene.base, qs))
    return {
        label: tool_positions(robot, scene.seen(label, qs)) - base
        for label, robot in scene.models.items()
        if label != scene.base
    }


def colour_top(scene: CalibrationScene, options: ViewOptions) -> float:
    """The error [m] drawn red: ``options.colour_top`` or the identified's largest, rounded up."""
    if options.colour_top is not None:
        return options.colour_top
    if scene.base != "true" or "identified" not in scene.models:
        return 0.0
    errors = [
        np.linalg.norm(error_vectors(scene, qs)["identified"], axis=1).max()
        for qs in (scene.calibration_qs, scene.reference_qs)
        if len(qs)
    ]
    return nice_ceiling(max(errors))


def shown_configuration(scene: CalibrationScene, options: ViewOptions) -> int:
    """Index of the configuration drawn while the animation is not playing."""
    n = len(scene.calibration_qs)
    if options.shown is None:
        return 0
    if options.shown == "highest":
        return int(np.argmax(tool_positions(scene.arm, scene.calibration_qs)[:, 2]))
    if isinstance(options.shown, str) or not 0 <= options.shown < n:
        raise InvalidInput(
            f"shown must be 'highest' or an index in 0..{n - 1}; got {options.shown}"
        )
    return int(options.shown)


# --- building the scene -------------------------------------------------------------------------


def build_scene(vis: Any, scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> None:
    """Draw ``scene`` into a ``meshcat.Visualizer`` (server-backed or a :class:`SceneRecorder`).

    Nodes: ``arm`` (animated, with ``arm/sensor``: camera or triad and markers), ``plate`` or
    ``tracker``, ``errors`` (the animated arrows of the configuration shown; not for a plan),
    ``all_configurations`` (hidden, except for a plan) and ``reference_configurations`` (hidden,
    when there are reference configurations), ``floor``.
    """
    import meshcat.animation

    vis.delete()
    animation = meshcat.animation.Animation(default_framerate=1.0 / options.frame_duration)
    _draw_arm(vis["arm"], animation, scene, options)
    if scene.tracker is not None:
        _draw_tracker(vis["tracker"], scene.tracker, options)
    elif scene.arm.target_frame is None:  # a board in the hand is drawn with the arm
        _draw_plate(vis["plate"], scene.plate, options)
    top = 0.0 if scene.plan else colour_top(scene, options)
    if not scene.plan:
        _draw_current_errors(vis["errors"], animation, scene, options)
    every = vis["all_configurations"]
    _draw_every_configuration(every, scene, scene.calibration_qs, options, top)
    every.set_property("visible", scene.plan)
    if len(scene.reference_qs):
        reference = vis["reference_configurations"]
        _draw_error_markers(reference, scene, scene.reference_qs, options, top)
        reference.set_property("visible", False)
    _frame_view(vis, scene, options)
    vis["arm"].set_animation(animation, play=False, repetitions=1000)


def _material(colour: int, opacity: float = 1.0) -> Any:
    import meshcat.geometry as mg

    return mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1)


def _draw_arm(vis: Any, animation: Any, scene: CalibrationScene, options: ViewOptions) -> None:
    """Each geometry under the node of its joint; joint nodes animated over the configurations."""
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

    robot, qs = scene.arm, scene.seen(scene.arm_label, scene.calibration_qs)
    geometry = visual_model(robot)
    loader = MeshcatVisualizer(robot.model, None, geometry)
    loader.viewer = vis
    for obj in geometry.geometryObjects:
        node = vis[f"joint{obj.parentJoint}"][obj.name]
        if not _draw_mesh_file(node, obj):  # primitives, and files trimesh cannot read
            loader.viewerVisualGroupName = f"joint{obj.parentJoint}"
            loader.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL)
        T = applyScalingOnHomegeneousTransform(obj.placement.homogeneous, obj.meshScale)
        node.set_transform(T)
    shown = shown_configuration(scene, options)
    for j, T in enumerate(joint_poses(robot, qs[shown]), start=1):
        vis[f"joint{j}"].set_transform(T)
    poses = tool_poses(robot, qs)
    boards = board_poses(robot, scene.plate, qs)  # a board in the hand moves with it
    for k, q in enumerate(qs):
        with animation.at_frame(vis, k) as frame:
            for j, T in enumerate(joint_poses(robot, q), start=1):
                frame[f"joint{j}"].set_transform(T)
            frame["sensor"].set_transform(poses[k])
            if boards is not None:
                frame["board"].set_transform(boards[k])
    _draw_sensor(vis["sensor"], scene, options, 0xFF7F0E, 0.1)
    vis["sensor"].set_transform(poses[shown])
    if boards is not None:
        _draw_plate(vis["board"], Plate(pin.SE3(boards[shown])), options)


def _draw_mesh_file(node: Any, obj: Any) -> bool:
    """Draw a geometry object's mesh file as one mesh per material under ``node``.

    The URDF's own colour, when it gives one, paints every part. False (nothing drawn) when the
    object has no mesh file :func:`mesh_parts` reads.
    """
    import meshcat.geometry as mg

    if not has_mesh_file(obj):
        return False
    try:
        parts = mesh_parts(str(obj.meshPath))
    except InvalidInput as exc:
        log.warning("%s: drawn by meshcat's own loader (%s)", obj.name, exc)
        return False
    for i, part in enumerate(parts):
        colour, opacity = part.colour, part.opacity
        if obj.overrideMaterial:
            rgba = np.asarray(obj.meshColor, dtype=float)
            colour = (int(255 * rgba[0]) << 16) | (int(255 * rgba[1]) << 8) | int(255 * rgba[2])
            opacity = float(rgba[3])
        material = mg.MeshPhongMaterial(
            color=colour,
            opacity=opacity,
            transparent=opacity < 1,
            shininess=30,
            flatShading=part.normals is None,
        )
        node[f"part{i}"].set_object(mg.Mesh(MeshPartGeometry(part), material))
    return True


def _draw_sensor(
    vis: Any,
    scene: CalibrationScene,
    options: ViewOptions,
    colour: int,
    triad: float,
    body: bool = True,
) -> None:
    """The measured frame: a camera (frustum, and body) for camera kinds, a triad; markers."""
    import meshcat.geometry as mg

    vis["frame"].set_object(mg.triad(triad))
    if scene.tracker is None:
        _draw_camera(vis, options, colour, body)
    for i, p in enumerate(scene.markers):
        vis[f"marker{i}"].set_object(mg.Sphere(options.marker_radius), _material(MARKER_COLOUR))
        vis[f"marker{i}"].set_transform(pin.SE3(np.eye(3), p).homogeneous)


def _draw_camera(vis: Any, options: ViewOptions, colour: int, body: bool = True) -> None:
    """A camera to scale: a body box behind the optical centre and a view frustum along +z."""
    import meshcat.geometry as mg

    points = frustum_points(options.frustum_depth, options.frustum_half_angle)
    vis["frustum"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=colour))
    )
    if not body:
        return
    width, height, depth = options.camera_size
    # see-through: arrows that start at the optical centre may run inside the body
    vis["body"].set_object(mg.Box([width, height, depth]), _material(0x3A3F47, 0.55))
    vis["body"].set_transform(pin.SE3(np.eye(3), np.array([0, 0, -depth / 2])).homogeneous)


def _draw_plate(vis: Any, plate: Plate, options: ViewOptions) -> None:
    import meshcat.geometry as mg

    vertices, faces = plate_mesh(plate, options)
    vis["board"].set_object(mg.TriangularMeshGeometry(vertices, faces), _material(0xE8D8A0))
    vis["frame"].set_object(mg.triad(0.15))
    vis.set_transform(plate.oMc.homogeneous)


def _draw_tracker(vis: Any, oMw: pin.SE3, options: ViewOptions) -> None:
    """The tracker: a bar (long along its x) behind its origin, its triad, a view cone along z."""
    import meshcat.geometry as mg

    length, height, depth = options.tracker_size
    vis["body"].set_object(mg.Box([length, height, depth]), _material(TRACKER_COLOUR))
    vis["body"].set_transform(pin.SE3(np.eye(3), np.array([0, 0, -depth / 2])).homogeneous)
    vis["frame"].set_object(mg.triad(0.25))
    cone_depth, half_angle = options.tracker_cone
    points = frustum_points(cone_depth, half_angle)
    vis["cone"].set_object(
        mg.LineSegments(mg.PointsGeometry(points), mg.LineBasicMaterial(color=TRACKER_COLOUR))
    )
    vis.set_transform(oMw.homogeneous)


def _draw_current_errors(
    vis: Any, animation: Any, scene: CalibrationScene, options: ViewOptions
) -> None:
    """At the configuration the arm shows: a sphere at the base model's measured frame and an
    arrow to each other model's, scaled, animated with the arm.

    An arrow is a group at its start, turned so that its y axis points along the error, holding
    a unit shaft scaled to the arrow's length and a cone head at its end.
    """
    import meshcat.geometry as mg

    qs = scene.calibration_qs
    start = tool_positions(scene.models[scene.base], scene.seen(scene.base, qs))
    vis["base"].set_object(mg.Sphere(0.012), _material(COLOURS[scene.base]))
    head = 0.03
    for label, errors in error_vectors(scene, qs).items():
        node = vis[label]
        node["shaft"].set_object(mg.Cylinder(1.0, 0.005), _material(COLOURS[label]))
        node["head"].set_object(
            mg.Cylinder(head, radiusTop=0.0, radiusBottom=0.012), _material(COLOURS[label])
        )
        for k, error in enumerate(errors):
            parts = _arrow_parts(start[k], options.error_scale * error, head)
            with animation.at_frame(vis, k) as frame:
                for part, (T, scale) in parts.items():
                    track = frame[label] if part == "group" else frame[f"{label}/{part}"]
                    track.set_transform(T)
                    track.set_property("scale", "vector3", list(scale))
            if k == shown_configuration(scene, options):
                for part, (T, scale) in parts.items():
                    target = node if part == "group" else node[part]
                    target.set_transform(T @ np.diag([*scale, 1.0]))
    for k, p in enumerate(start):
        with animation.at_frame(vis, k) as frame:
            frame["base"].set_transform(pin.SE3(np.eye(3), p).homogeneous)
    shown = shown_configuration(scene, options)
    vis["base"].set_transform(pin.SE3(np.eye(3), start[shown]).homogeneous)


def _arrow_parts(
    start: npt.ArrayLike, vector: npt.ArrayLike, head: float
) -> dict[str, tuple[np.ndarray, tuple[float, float, float]]]:
    """(pose 4x4, scale) of an arrow's group, shaft and head (a cone of height ``head``) [m].

    The group sits at ``start`` with its y axis along ``vector``; the shaft (a unit cylinder)
    spans 0 .. length - h along y and the head, scaled to h = min(head, 0.4 length), the rest.
    """
    start, vector = np.asarray(start, dtype=float), np.asarray(vector, dtype=float)
    length = float(np.linalg.norm(vector))
    R = _y_towards(vector / length) if length > 1e-12 else np.eye(3)
    tip = max(min(head, 0.4 * length), 1e-9)
    shaft = max(length - tip, 1e-9)
    s = tip / head
    return {
        "group": (pin.SE3(R, start).homogeneous, (1.0, 1.0, 1.0)),
        "shaft": (pin.SE3(np.eye(3), np.array([0, shaft / 2, 0])).homogeneous, (1.0, shaft, 1.0)),
        "head": (pin.SE3(np.eye(3), np.array([0, length - tip / 2, 0])).homogeneous, (s, s, s)),
    }


def _draw_every_configuration(
    vis: Any, scene: CalibrationScene, qs: np.ndarray, options: ViewOptions, top: float
) -> None:
    """The measured frame (camera or triad, markers) at every configuration, error markers, and
    for a plan the tour joining the configurations in visiting order."""
    import meshcat.geometry as mg

    for k, T in enumerate(tool_poses(scene.arm, scene.seen(scene.arm_label, qs))):
        node = vis[f"config{k:03d}"]
        _draw_sensor(node, scene, options, CAMERA_COLOUR, 0.05, body=False)
        node.set_transform(T)
    if scene.plan:
        points = tool_positions(scene.arm, qs)
        segments = np.repeat(points, 2, axis=0)[1:-1].T
        vis["tour"].set_object(
            mg.LineSegments(mg.PointsGeometry(segments), mg.LineBasicMaterial(color=0x8A8F99))
        )
    elif top > 0:
        _draw_error_markers(vis["errors"], scene, qs, options, top)


def _draw_error_markers(
    vis: Any, scene: CalibrationScene, qs: np.ndarray, options: ViewOptions, top: float
) -> None:
    """At each configuration a sphere at the identified measured frame, coloured by its error."""
    import meshcat.geometry as mg

    if top <= 0 or "identified" not in scene.models:
        return
    positions = tool_positions(scene.models["identified"], scene.seen("identified", qs))
    errors = np.linalg.norm(error_vectors(scene, qs)["identified"], axis=1)
    for k, (p, e) in enumerate(zip(positions, errors, strict=True)):
        vis[f"error{k:03d}"].set_object(mg.Sphere(0.02), _material(error_colour(e, top)))
        vis[f"error{k:03d}"].set_transform(pin.SE3(np.eye(3), p).homogeneous)


def scene_bounds(scene: CalibrationScene) -> tuple[np.ndarray, float]:
    """Centre [m] and radius [m] of the base, the fixed frame and the measured-frame poses."""
    listed = [np.zeros(3), scene.fixed_frame.translation]
    listed += list(tool_positions(scene.arm, scene.calibration_qs))
    points = np.array(listed)
    low, high = points.min(axis=0), points.max(axis=0)
    return (low + high) / 2, float(np.linalg.norm(high - low) / 2) + 0.3


def _draw_floor(vis: Any, centre: np.ndarray, radius: float, cell: float = 0.25) -> None:
    """A square grid at z = 0 around the scene centre [m], and the base frame's axes."""
    import meshcat.geometry as mg

    half = cell * np.ceil(1.5 * radius / cell)
    ticks = np.arange(-half, half + cell / 2, cell)
    cx, cy = np.round(centre[:2] / cell) * cell
    points = []
    for t in ticks:
        points += [[cx + t, cy - half, 0], [cx + t, cy + half, 0]]
        points += [[cx - half, cy + t, 0], [cx + half, cy + t, 0]]
    geometry = mg.PointsGeometry(np.array(points).T)
    vis["grid"].set_object(mg.LineSegments(geometry, mg.LineBasicMaterial(color=0x9099A8)))
    vis["base"].set_object(mg.triad(0.3))


def camera_eye(radius: float, distance: float = ViewOptions.view_distance) -> np.ndarray:
    """Viewpoint [m] relative to the scene centre: in front of the arm, right, above.

    Args:
        radius: Scene radius [m].
        distance: Distance from the centre [scene radii].
    """
    return radius * distance * VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)


def _frame_view(vis: Any, scene: CalibrationScene, options: ViewOptions) -> None:
    """Centre the scene at the origin (the orbit target) and set the camera back from it.

    Meshcat's orbit controls always look at the world origin, so the scene is shifted instead.
    The camera node lives in a y-up frame: world (x, y, z) is (x, z, -y) there.
    """
    centre, radius = scene_bounds(scene)
    vis["/meshcat"].set_transform(pin.SE3(np.eye(3), -centre).homogeneous)
    # meshcat's own grid and axes cannot be moved (a transform drops the grid's rotation): hide
    # them and draw a floor grid and base axes inside the shifted scene instead.
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    _draw_floor(vis["floor"], centre, radius)
    eye = camera_eye(radius, options.view_distance)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])
    vis["/Background"].set_property("top_color", [0.93, 0.94, 0.96])
    vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])


# --- windows: static recording and live server --------------------------------------------------


class SceneRecorder:
    """A meshcat window that keeps the scene tree, as the server does, without any server."""

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        """Record one command (set_object, set_transform, set_property, set_animation, delete)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind, packed = data["type"], umsgpack.packb(data)
        path = [part for part in data["path"].split("/") if part]
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, parents first."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            out += [node.object] if node.object is not None else []
            out += node.properties
            out += [node.transform] if node.transform is not None else []
            out += [node.animation] if node.animation is not None else []
        return out


def recording_visualizer() -> tuple[Any, SceneRecorder]:
    """A ``meshcat.Visualizer`` writing into a new :class:`SceneRecorder`."""
    import meshcat

    recorder = SceneRecorder()
    return meshcat.Visualizer(window=recorder), recorder


def static_html(recorder: SceneRecorder, title: str = "pinocal", legend: str = "") -> str:
    """A self-contained page (viewer JavaScript inlined) that replays the recorded scene offline."""
    import base64

    from meshcat.servers.zmqserver import VIEWER_ROOT

    script = (Path(VIEWER_ROOT) / "main.min.js").read_text()
    replay = "\n".join(
        f'viewer.handle_command_bytearray(b64("{base64.b64encode(c).decode()}"));'
        for c in recorder.commands()
    )
    return _PAGE.format(title=title, script=script, replay=replay, legend=legend)


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: fixed; left: 8px; bottom: 8px; padding: 6px 9px; font: 13px sans-serif;
  background: rgba(255, 255, 255, 0.85); border-radius: 4px; max-width: 46em; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="legend"><b>{title}</b><br>{legend}</div>
<script>{script}</script>
<script>
function b64(s) {{
  const raw = atob(s); const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}}
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{replay}
</script>
</body>
</html>
"""


def legend(scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> str:
    """HTML legend of the colours, scales and toggles of a scene."""
    n = len(scene.calibration_qs)
    what = "planned" if scene.plan else "calibration"
    w = words(scene.observation)
    sensor = "tracker (grey bar, view cone)" if scene.tracker is not None else "target (beige)"
    sensor += f"; the {w.measured_frame}: {'a camera' if w.sensor == 'camera' else 'a triad'}"
    lines = [
        f"Arm at {what} configuration {shown_configuration(scene, options) + 1} of {n} "
        f"(Animations &rarr; play steps through them{'' if scene.plan else ', with the arrows'}); "
        f"{sensor}.",
    ]
    if scene.plan:
        lines.append(
            f"Measured frame at every planned configuration, joined in visiting order "
            f"(scene tree: <i>all_configurations</i>). {scene.note}"
        )
        return "<br>".join(lines)
    swatch = _swatches(scene)
    if scene.base == "true":
        truth = (
            "the truth expressed in the identifiable parameters (aligned view: the base offset "
            "and other combinations no calibration can see are left out)"
            if scene.view == "aligned"
            else "the raw truth (absolute view)"
        )
        lines.append(
            f"Arrows &times;{options.error_scale:g}: {w.measured_frame} position error of "
            f"{swatch['nominal']} and {swatch['identified']} from {swatch['true']}, {truth}."
        )
        top = colour_top(scene, options)
        lines.append(
            f"Tick <i>all_configurations</i> in the scene tree: every configuration at once, "
            f"spheres coloured by the identified model's error (green 0 &rarr; red &ge; "
            f"{top * 1e3:.3g} mm)."
        )
    else:
        lines.append(
            f"No truth: arrows &times;{options.error_scale:g} show the correction, from the "
            f"{swatch['identified']} to the {swatch['nominal']} model. "
            "Tick <i>all_configurations</i> in the scene tree for every configuration."
        )
    if len(scene.markers):
        lines.append(f"Orange spheres: the {len(scene.markers)} markers on the {w.measured_frame}.")
    if scene.bent:  # a calibration with joint compliance
        lines.append(
            f"{html_escape(scene.note)}: at the joint readings q, the arm is drawn at "
            "q + c &middot; &tau;<sub>g</sub>(q)."
        )
    return "<br>".join(lines)


def _swatches(scene: CalibrationScene) -> dict[str, str]:
    names = {"nominal": "nominal", "identified": "identified", "true": "true"}
    return {
        label: f'<span style="color:{CSS_COLOURS[label]}">&#9679; {names[label]}</span>'
        for label in COLOURS
    }


def export_static(
    scene: CalibrationScene,
    path: str | Path,
    options: ViewOptions = ViewOptions(),
    show: tuple[str, ...] = (),
) -> Path:
    """Write the scene as a self-contained HTML page (no server is started).

    Args:
        show: Top-level nodes hidden by default to show (e.g. ``all_configurations``).
    """
    vis, recorder = recording_visualizer()
    build_scene(vis, scene, options)
    for node in show:
        vis[node].set_property("visible", True)
    return write_text_atomic(path, static_html(recorder, scene.title, legend(scene, options)))


def serve(scene: CalibrationScene, options: ViewOptions = ViewOptions()) -> Any:
    """Start a Meshcat server on 127.0.0.1, draw the scene, return the visualizer.

    The caller owns the server: stop it with :func:`stop`.
    """
    import meshcat

    vis = meshcat.Visualizer(zmq_url=None)
    build_scene(vis, scene, options)
    return vis


def stop(vis: Any) -> None:
    """Terminate the server process a :func:`serve` visualizer started."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None:
        proc.terminate()
        proc.wait(timeout=10)
