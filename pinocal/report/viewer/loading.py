"""A scene from an output folder: a demo's results.json, a calibration.json or a plan.json."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.io import pose_from_record
from pinocal.model.robot import Robot, camera_pose, load_robot
from pinocal.observations.words import words
from pinocal.report.record_model import error_model_of
from pinocal.report.truth import truth_model as generic_of
from pinocal.report.viewer.geometry import tool_positions
from pinocal.report.viewer.scene import TRACKER_KINDS, VIEWS, CalibrationScene
from pinocal.simulation.camera import Plate

log = logging.getLogger(__name__)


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
