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

The modules: ``scene`` (the options and the scene), ``loading`` (a scene from an output folder),
``geometry`` (shapes, meshes, poses, errors), ``drawing`` (into a meshcat window), ``page``
(the static page, the legend, the live server); the package holds what a caller uses, the rest
stays in its module.

The names below are imported on first use (module ``__getattr__``): ``calibrate``'s report
reads a calibration's error model from :mod:`~pinocal.report.viewer.loading` without the
drawing and page modules.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinocal.lazy import lazy_names

# public name -> the module that defines it
_SOURCES = {
    "build_scene": "pinocal.report.viewer.drawing",
    "camera_eye": "pinocal.report.viewer.drawing",
    "scene_bounds": "pinocal.report.viewer.drawing",
    "arrow_transform": "pinocal.report.viewer.geometry",
    "board_poses": "pinocal.report.viewer.geometry",
    "error_vectors": "pinocal.report.viewer.geometry",
    "frustum_points": "pinocal.report.viewer.geometry",
    "joint_poses": "pinocal.report.viewer.geometry",
    "mesh_parts": "pinocal.report.viewer.geometry",
    "plate_mesh": "pinocal.report.viewer.geometry",
    "tool_poses": "pinocal.report.viewer.geometry",
    "visual_model": "pinocal.report.viewer.geometry",
    "load_scene": "pinocal.report.viewer.loading",
    "scene_from_calibration": "pinocal.report.viewer.loading",
    "scene_from_demo": "pinocal.report.viewer.loading",
    "scene_from_plan": "pinocal.report.viewer.loading",
    "export_static": "pinocal.report.viewer.page",
    "legend": "pinocal.report.viewer.page",
    "recording_visualizer": "pinocal.report.viewer.page",
    "serve": "pinocal.report.viewer.page",
    "static_html": "pinocal.report.viewer.page",
    "stop": "pinocal.report.viewer.page",
    "CAMERA_FOV_DEG": "pinocal.report.viewer.scene",
    "CalibrationScene": "pinocal.report.viewer.scene",
    "ViewOptions": "pinocal.report.viewer.scene",
    "Plate": "pinocal.simulation.camera",
}

__all__ = [
    "CAMERA_FOV_DEG",
    "CalibrationScene",
    "Plate",
    "ViewOptions",
    "arrow_transform",
    "board_poses",
    "build_scene",
    "camera_eye",
    "error_vectors",
    "export_static",
    "frustum_points",
    "joint_poses",
    "legend",
    "load_scene",
    "mesh_parts",
    "plate_mesh",
    "recording_visualizer",
    "scene_bounds",
    "scene_from_calibration",
    "scene_from_demo",
    "scene_from_plan",
    "serve",
    "static_html",
    "stop",
    "tool_poses",
    "visual_model",
]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from __getattr__
    from pinocal.report.viewer.drawing import build_scene, camera_eye, scene_bounds
    from pinocal.report.viewer.geometry import (
        arrow_transform,
        board_poses,
        error_vectors,
        frustum_points,
        joint_poses,
        mesh_parts,
        plate_mesh,
        tool_poses,
        visual_model,
    )
    from pinocal.report.viewer.loading import (
        load_scene,
        scene_from_calibration,
        scene_from_demo,
        scene_from_plan,
    )
    from pinocal.report.viewer.page import (
        export_static,
        legend,
        recording_visualizer,
        serve,
        static_html,
        stop,
    )
    from pinocal.report.viewer.scene import CAMERA_FOV_DEG, CalibrationScene, ViewOptions
    from pinocal.simulation.camera import Plate


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals(), __all__)
