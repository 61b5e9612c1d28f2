"""The Meshcat scene: geometry helpers, the recorded scene tree, loading output folders, the CLI."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.io import pose_from_record, write_json_atomic
from pinocal.report import viewer
from pinocal.report.viewer.drawing import _arrow_parts
from pinocal.simulation.scenario import Case
from pinocal.workflows.demo import case_record, run_case


@pytest.fixture(scope="module")
def demo_folder(scenario, tmp_path_factory):
    """A small demo output folder (8 configurations, LM only) with results.json."""
    run = run_case(scenario, Case("small", 8, 2, 5), seed=1, methods=("lm",))
    folder = tmp_path_factory.mktemp("demo")
    results = {"robot": "space_arm", "seed": 1, "cases": [case_record(scenario, run)]}
    write_json_atomic(folder / "results.json", results)
    return folder


def test_frustum_is_a_pyramid_along_z():
    points = viewer.frustum_points(0.2, np.deg2rad(30))
    assert points.shape == (3, 16)
    assert np.allclose(points[:, ::4], 0) and np.allclose(points[2, 1::2], 0.2)
    assert np.allclose(np.abs(points[:2, 1::2]), 0.2 * np.tan(np.deg2rad(30)))


@pytest.mark.parametrize("end", [[1.0, 2.0, 3.0], [1.0, 0.0, 0.0], [0.0, 0.0, -2.0]])
def test_arrow_spans_start_to_end(end):
    start = np.array([0.5, -0.5, 0.2])
    T = viewer.arrow_transform(start, end)
    # meshcat's cylinder of height 1 runs along local y from -0.5 to 0.5
    assert np.allclose((T @ [0, 0.5, 0, 1])[:3], end)
    assert np.allclose((T @ [0, -0.5, 0, 1])[:3], start)
    assert viewer.arrow_transform(start, start) is None


def test_plate_mesh_has_four_holes():
    options = viewer.ViewOptions()
    plate = viewer.Plate()
    vertices, faces = viewer.plate_mesh(plate, options)
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces)
    area = plate.size**2 - 4 * np.pi * options.hole_radius**2
    assert mesh.volume == pytest.approx(area * options.plate_thickness, rel=1e-2)
    assert vertices[:, 2].max() == pytest.approx(0.0)


def test_recorder_keeps_the_scene_tree():
    import meshcat.geometry as mg

    vis, recorder = viewer.recording_visualizer()
    vis["a/b"].set_object(mg.Box([1, 1, 1]))
    vis["a/b"].set_transform(np.eye(4))
    vis["a/c"].set_object(mg.Sphere(1))
    vis["a/c"].delete()
    assert len(recorder.commands()) == 2
    assert "c" not in recorder.tree["meshcat"]["a"]
    vis.delete()
    assert recorder.commands() == []


def test_scene_of_a_demo_folder(demo_folder, scenario):
    scene = viewer.load_scene(demo_folder)
    assert set(scene.models) == {"nominal", "identified", "true"}
    assert scene.calibration_qs.shape == (8, 6) and scene.reference_qs.shape == (5, 6)
    assert np.allclose(scene.plate.oMc.homogeneous, scenario.plate.oMc.homogeneous)
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    root = recorder.tree["meshcat"]
    assert {"arm", "plate", "all_configurations", "errors", "floor"} <= set(root)
    assert "tracker" not in root
    assert {f"joint{j}" for j in range(1, 7)} <= set(root["arm"])
    assert {"frame", "frustum", "body"} <= set(root["arm"]["sensor"])
    assert recorder.tree.animation is not None  # meshcat sends animations to the root
    every = root["all_configurations"]
    assert {f"config{k:03d}" for k in range(8)} <= set(every)
    assert {f"error{k:03d}" for k in range(8)} <= set(every["errors"])
    assert {f"error{k:03d}" for k in range(5)} <= set(root["reference_configurations"])
    assert _visible(every) is False and _visible(root["reference_configurations"]) is False
    # one arrow per model other than the truth, animated with the arm
    assert {"base", "nominal", "identified"} <= set(root["errors"])
    assert {"shaft", "head"} <= set(root["errors"]["nominal"])
    assert root["plate"]["board"].object is not None


def _visible(node) -> bool | None:
    """The last ``visible`` property a recorded node received, None if none."""
    import umsgpack

    values = [umsgpack.unpackb(c) for c in node.properties]
    values = [v["value"] for v in values if v.get("property") == "visible"]
    return values[-1] if values else None


def test_static_page_is_self_contained(demo_folder, tmp_path):
    out = tmp_path / "scene.html"
    assert main(["view", str(demo_folder), "--static", str(out), "--error-scale", "20"]) == 0
    text = out.read_text()
    assert "MeshCat.Viewer" in text and "handle_command_bytearray" in text
    assert re.search(r"<(script|link|img|iframe)[^>]*\b(src|href)=", text) is None
    assert "&times;20" in text


def test_view_errors(tmp_path, demo_folder, capsys):
    with pytest.raises(InvalidInput, match="no calibration.json, results.json or plan.json"):
        viewer.load_scene(tmp_path)
    with pytest.raises(InvalidName, match="valid cases: small"):
        viewer.load_scene(demo_folder, case="case9")
    assert main(["view", str(tmp_path), "--static", str(tmp_path / "x.html")]) == 2
    assert "no calibration.json" in capsys.readouterr().err


def test_scene_of_a_calibration_record(scenario):
    model = scenario.error_model
    qs = np.zeros((3, 6)) + [0.0, 0.3, 0.4, 0.1, 0.5, 0.0]
    record = {
        "robot": {
            "name": "space_arm",
            "urdf": str(model.robot.urdf),
            "camera_frame": "camera",
            "camera_offset": None,
        },
        "error_model": "dh",
        "parameters": model.as_dict(0.5 * scenario.p_true),
        "calibration_qs": qs.tolist(),
        "plate_pose": pin.SE3ToXYZQUAT(scenario.plate.oMc).tolist(),
        "true_parameters": None,
    }
    scene = viewer.scene_from_calibration(record)
    assert set(scene.models) == {"nominal", "identified"}
    assert scene.error_qs.shape == (3, 6)  # no reference set: errors at the calibration ones
    with pytest.raises(InvalidInput, match="lacks calibration_qs"):
        viewer.scene_from_calibration({k: v for k, v in record.items() if k != "calibration_qs"})


def test_import_pinocal_does_not_import_meshcat():
    import subprocess
    import sys

    code = "import pinocal, sys; print('meshcat' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def _simulate_calibrate(
    folder, observation: str, extra: tuple[str, ...] = (), error_model: str = "generic"
) -> dict:
    """A UR5 simulated and calibrated through the CLI (15 configurations), its calibration.json
    (the generic model by default: it can represent the simulated truth)."""
    import json

    data = folder / "data.csv"
    simulate = ["simulate", "--robot", "ur5", "--observation", observation, *extra]
    simulate += ["--n-poses", "15", "--repetitions", "2", "--seed", "1", "--out", str(data)]
    assert main(simulate) == 0
    out = folder / "cal"
    calibrate = ["calibrate", "--robot", "ur5", "--observation", observation, "--quiet"]
    calibrate += ["--data", str(data), "--truth", str(folder / "data.truth.json")]
    calibrate += ["--error-model", error_model]
    assert main([*calibrate, "--no-report", "--out", str(out)]) == 0
    return json.loads((out / "calibration.json").read_text())


@pytest.fixture(scope="module")
def ur5_camera(tmp_path_factory):
    return _simulate_calibrate(tmp_path_factory.mktemp("ur5cam"), "target-in-camera")


@pytest.fixture(scope="module")
def ur5_points(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ur5pts")
    return _simulate_calibrate(folder, "point-in-tracker", ("--markers", "3"))


def test_aligned_arrows_are_shorter_than_absolute(ur5_camera):
    """The raw truth differs from the identified model by the unidentifiable base offset; the
    truth in the identifiable parameters does not, so its arrows show what was achieved."""
    aligned = viewer.scene_from_calibration(ur5_camera, "aligned")
    absolute = viewer.scene_from_calibration(ur5_camera, "absolute")
    lengths = {
        view: {k: np.linalg.norm(v, axis=1) for k, v in viewer.error_vectors(scene).items()}
        for view, scene in (("aligned", aligned), ("absolute", absolute))
    }
    assert np.median(lengths["aligned"]["identified"]) < 0.5 * np.median(
        lengths["absolute"]["identified"]
    )
    # what the calibration achieved: identified far closer to the (aligned) truth than nominal
    assert lengths["aligned"]["identified"].mean() < 0.4 * lengths["aligned"]["nominal"].mean()
    assert lengths["aligned"]["identified"].max() < 3e-3  # [m], 0.8 mm noise, 30 measurements
    with pytest.raises(InvalidName, match="valid views: aligned, absolute"):
        viewer.scene_from_calibration(ur5_camera, "raw")


def test_tracker_scene_has_tracker_and_markers(ur5_points):
    scene = viewer.scene_from_calibration(ur5_points)
    assert scene.observation == "point-in-tracker" and scene.tracker is not None
    assert scene.markers.shape == (3, 3)
    pose = ur5_points["fixed_frame_pose"]
    assert np.allclose(scene.tracker.translation, pose["xyz"])
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    root = recorder.tree["meshcat"]
    assert "plate" not in root
    assert {"body", "frame", "cone"} <= set(root["tracker"])
    sensor = root["arm"]["sensor"]
    assert {"marker0", "marker1", "marker2", "frame"} <= set(sensor) and "frustum" not in sensor
    assert {"marker0", "marker1", "marker2"} <= set(root["all_configurations"]["config014"])
    page = viewer.legend(scene)
    assert "tracker" in page and "3 markers" in page


def test_view_of_a_plan(tmp_path):
    plan = tmp_path / "plan.csv"
    assert (
        main(
            [
                "plan",
                "--robot",
                "ur5",
                "--n-poses",
                "8",
                "--candidates",
                "300",
                "--observation",
                "tool-in-tracker",
                "--seed",
                "0",
                "--out",
                str(plan),
            ]
        )
        == 0
    )
    scene = viewer.load_scene(tmp_path / "plan.json")
    assert scene.plan and scene.calibration_qs.shape == (8, 6) and scene.tracker is not None
    assert viewer.load_scene(tmp_path).calibration_qs.shape == (8, 6)  # the folder works too
    out = tmp_path / "plan_scene.html"  # plan.html is the report plan wrote
    assert main(["view", str(tmp_path / "plan.json"), "--static", str(out)]) == 0
    assert "8 configurations" in out.read_text() and "Predicted RMS pose error" in out.read_text()
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    root = recorder.tree["meshcat"]
    assert "errors" not in root and "tour" in root["all_configurations"]
    assert _visible(root["all_configurations"]) is True


def test_pose_from_record_reads_both_forms():
    xyzquat = [0.1, 0.2, 0.3, 0.0, 0.0, np.sin(0.25), np.cos(0.25)]
    labelled = {"xyz": xyzquat[:3], "quat_xyzw": xyzquat[3:]}
    a, b = pose_from_record(xyzquat), pose_from_record(labelled)
    assert np.allclose(a.homogeneous, b.homogeneous)
    with pytest.raises(InvalidInput, match="xyz"):
        pose_from_record({"xyz": [0, 0, 0]})


def test_arrow_parts_span_the_vector():
    start, vector = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.05, -0.2])
    parts = _arrow_parts(start, vector, 0.03)
    group = parts["group"][0]
    T, scale = parts["head"]
    tip = group @ T @ np.diag([*scale, 1.0]) @ [0, 0.015, 0, 1]  # the cone's apex
    assert np.allclose(tip[:3], start + vector)
    T, scale = parts["shaft"]
    assert np.allclose((group @ T @ np.diag([*scale, 1.0]) @ [0, -0.5, 0, 1])[:3], start)


def test_mesh_parts_one_per_material():
    """The UR5's shoulder.dae (housing, ring, blue cap) gives three parts: every triangle of every
    material, at the vertices Pinocchio's collision library reads from the same file."""
    import trimesh

    from pinocal.model.robot import load_robot

    geometry = viewer.visual_model(load_robot("ur5"))
    obj = next(o for o in geometry.geometryObjects if o.name.startswith("shoulder"))
    parts = viewer.mesh_parts(obj.meshPath)
    assert len(parts) == len({p.colour for p in parts}) == 3
    loaded = trimesh.load(obj.meshPath, force="scene", process=False)
    assert sum(len(p.faces) for p in parts) == sum(len(m.faces) for m in loaded.dump())
    vertices = np.vstack([p.vertices for p in parts]).astype(float)
    reference = np.asarray(obj.geometry.vertices())
    assert np.allclose(vertices.min(axis=0), reference.min(axis=0), atol=1e-6)
    assert np.allclose(vertices.max(axis=0), reference.max(axis=0), atol=1e-6)
    for p in parts:
        assert p.faces.dtype == np.uint16 and p.faces.max() < len(p.vertices)
        lengths = np.linalg.norm(p.normals.astype(float), axis=1)
        unit = lengths > 0  # a few vertices of no triangle have no normal
        assert np.allclose(lengths[unit], 127, atol=2) and np.mean(unit) > 0.99
    with pytest.raises(InvalidInput, match="not a mesh"):
        viewer.mesh_parts(__file__)


def test_ur5_static_page_sends_each_mesh_once(tmp_path):
    """40 configurations are transforms of one arm: each material of each mesh file is sent once,
    as a binary mesh, and the page is a few MB (it was 10 MB of Collada text)."""
    import umsgpack

    from pinocal.model.robot import load_robot

    robot = load_robot("ur5")
    rng = np.random.default_rng(0)
    qs = rng.uniform(-2, 2, (40, 6))
    scene = viewer.CalibrationScene("ur5", {"nominal": robot, "identified": robot}, qs)
    vis, recorder = viewer.recording_visualizer()
    viewer.build_scene(vis, scene)
    commands = [umsgpack.unpackb(c) for c in recorder.commands()]
    arm = [c for c in commands if c["type"] == "set_object" and "/arm/joint" in c["path"]]
    geometry = viewer.visual_model(robot)
    expected = [viewer.mesh_parts(obj.meshPath) for obj in geometry.geometryObjects]
    assert len(arm) == sum(len(p) for p in expected)
    kinds = {g["type"] for c in arm for g in c["object"]["geometries"]}
    assert kinds == {"BufferGeometry"}  # no Collada text for the viewer to merge
    page = viewer.export_static(scene, tmp_path / "ur5.html")
    size = page.stat().st_size
    assert size < 4e6, size
    one = viewer.CalibrationScene("ur5", scene.models, qs[:1])
    single = viewer.export_static(one, tmp_path / "one.html").stat().st_size
    assert (size - single) / 39 < 8e3  # per configuration: its transforms, a triad and frustum


def test_scene_of_a_reduced_level_shows_the_generic_truth(tmp_path):
    """A dh fit's truth file holds generic errors (what simulate injects): the scene draws it
    with the level's generic model, the aligned truth in the directions the level identified."""
    record = _simulate_calibrate(tmp_path, "target-in-camera", error_model="dh")
    assert record["error_model"] == "dh"
    assert not set(record["true_parameters"]) <= set(record["parameters"])
    for view in ("aligned", "absolute"):
        scene = viewer.scene_from_calibration(record, view)
        assert set(scene.models) == {"nominal", "identified", "true"}
        errors = {k: np.linalg.norm(v, axis=1) for k, v in viewer.error_vectors(scene).items()}
        assert errors["identified"].mean() < errors["nominal"].mean(), view


def test_the_scene_of_a_plan_keeps_its_measured_frame_offset(tmp_path):
    """plan --offset adds a frame ``camera`` the URDF does not have: the scene mounts it again
    on the frame that carried it (it used to load the bare robot and fail on ``camera``)."""
    from pinocal.model.robot import camera_pose, load_robot
    from pinocal.plan.planfile import write_plan

    offset = [0.01, 0.02, 0.1, 0.0, 0.3, 0.0]
    robot = load_robot("ur5", "tool0", offset)
    qs = np.random.default_rng(0).uniform(-1.0, 1.0, (3, 6))
    write_plan(tmp_path / "plan.csv", robot, qs)
    record = {
        "robot": "ur5",
        "urdf": None,
        "observation": "tool-in-tracker",
        "offset": offset,
        "measured_frame": robot.camera_frame,
        "offset_frame": "tool0",
        "planned": {},
        "random": {},
    }
    scene = viewer.scene_from_plan(record, tmp_path / "plan.json")
    shown = scene.models["nominal"]
    assert shown.camera_frame == "camera"
    for q in qs:
        expected = camera_pose(robot, robot.model.createData(), q)
        assert camera_pose(shown, shown.model.createData(), q).isApprox(expected, 1e-12)
    bare = load_robot("ur5", "tool0")
    assert not camera_pose(bare, bare.model.createData(), qs[0]).isApprox(expected, 1e-3)
