"""Observation kinds: Jacobians, noise-free recovery, the marker gauge, the hand-eye start."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import assert_jacobian_matches_central_differences

from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem
from pinocal.fit.solvers import calibrate
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.kinematics import Kinematics
from pinocal.model.robot import load_robot
from pinocal.observations.handeye import hand_eye_B, solve_hand_eye
from pinocal.observations.point_in_tracker import register_points
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker, random_markers
from pinocal.workflows.pipeline import (
    mount_columns,
    random_errors,
    sensor_errors,
    simulate_dataset,
    start_parameters,
)

TRACKER_KINDS = ("tool-in-tracker", "point-in-tracker")
ROBOTS = {}


def _model(name: str) -> GenericErrorModel:
    if name not in ROBOTS:
        ROBOTS[name] = GenericErrorModel(load_robot(name))
    return ROBOTS[name]


def _dataset(model, kind, n, rng, noise, p_true, frame, markers=None, repetitions=1):  # noqa: ANN001
    return simulate_dataset(model, p_true, frame, n, repetitions, noise, rng, kind, markers)


def _setup(robot: str, kind: str, seed: int, n: int = 30, noise: NoiseModel | None = None):
    model = _model(robot)
    rng = np.random.default_rng(seed)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    frame = Plate(default_tracker(model.robot, rng))
    markers = random_markers(3, rng) if kind == "point-in-tracker" else None
    noise = NoiseModel(0.0, 0.0) if noise is None else noise
    data = _dataset(model, kind, n, rng, noise, p_true, frame, markers)
    held = _dataset(model, kind, 100, rng, NoiseModel(0.0, 0.0), p_true, frame, markers)
    return model, p_true, data.measurements(), held.measurements()


@pytest.mark.parametrize("kind", TRACKER_KINDS)
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_residual_jacobian_matches_central_differences(robot, kind):
    model, _, measurements, _ = _setup(robot, kind, seed=3, n=6, noise=NoiseModel())
    problem = Problem(model, measurements, "plate", observation=kind)
    rng = np.random.default_rng(4)
    x = rng.normal(0, 1e-2, problem.size)
    assert_jacobian_matches_central_differences(problem, x)


@pytest.mark.parametrize("kind", TRACKER_KINDS)
@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_noise_free_recovery_on_new_configurations(robot, kind):
    """Held-out tracker measurements of 100 new configurations are reproduced to < 1e-6 mm."""
    model, _, measurements, held = _setup(robot, kind, seed=5)
    full = Problem(model, measurements, "plate", observation=kind)
    problem = full.with_free(analyse(consistent_problem(full)).free)
    result = calibrate(problem, "lm")
    errors = sensor_errors(problem, result.x, held)
    assert errors["position_max_mm"] < 1e-6
    if kind == "tool-in-tracker":
        assert errors["orientation_max_mrad"] < 1e-6


def test_one_marker_on_the_last_axis_loses_the_rotation_about_it():
    """The markers absorb the mount; one marker on the last joint's axis cannot see that joint's
    rotation about its own axis, which the analysis then drops (ur5: tool0 z is wrist 3's axis)."""
    model = _model("ur5")
    rng = np.random.default_rng(6)
    frame = Plate(default_tracker(model.robot, rng))
    on_axis = np.array([[0.0, 0.0, 0.05]])
    dropped = {}
    for name, markers in {"one": on_axis, "three": random_markers(3, rng)}.items():
        data = _dataset(
            model, "point-in-tracker", 30, rng, NoiseModel(0, 0), model.zeros(), frame, markers
        )
        problem = Problem(model, data.measurements(), "plate", observation="point-in-tracker")
        dropped[name] = set(analyse(consistent_problem(problem)).dropped)
        assert {f"tool0_mount.{c}" for c in ("tx", "ty", "tz", "rx", "ry", "rz")} <= dropped[name]
    assert len(dropped["one"]) > len(dropped["three"]), dropped


def test_register_points_recovers_the_tracker_and_markers_exactly():
    model = _model("panda")
    rng = np.random.default_rng(7)
    frame = Plate(default_tracker(model.robot, rng))
    markers = random_markers(2, rng)
    data = _dataset(
        model, "point-in-tracker", 10, rng, NoiseModel(0, 0), model.zeros(), frame, markers
    )
    poses = Kinematics(model).poses(model.zeros(), data.qs)
    found = register_points(data.measurements(), poses)
    assert np.linalg.norm(pin.log6(found.frame.actInv(frame.oMc)).vector) < 1e-9
    np.testing.assert_allclose(found.points, markers, atol=1e-9)


@pytest.mark.parametrize("kind", ["tool-in-tracker", "target-in-camera"])
def test_hand_eye_solves_the_noise_free_equation(kind):
    model = _model("ur5")
    rng = np.random.default_rng(8)
    p_true = model.zeros()
    mount = pin.SE3(pin.rpy.rpyToMatrix(0.4, -1.2, 2.5), np.array([0.05, -0.02, 0.1]))
    p_true[mount_columns(model)] = pin.log6(mount).vector
    frame = Plate(default_tracker(model.robot, rng))
    if kind == "target-in-camera":
        frame = Plate(pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0])))
    qs = rng.uniform(-2.0, 2.0, (8, 6))
    data = simulate_dataset(model, p_true, frame, 8, 1, NoiseModel(0, 0), rng, kind, qs=qs)
    measurements = data.measurements()
    A = Kinematics(model).poses(model.zeros(), measurements.qs)
    X, Z = solve_hand_eye(A, hand_eye_B(kind, measurements))
    assert np.linalg.norm(pin.log6(X.actInv(mount)).vector) < 1e-8
    assert np.linalg.norm(pin.log6(Z.actInv(frame.oMc)).vector) < 1e-8


@pytest.mark.parametrize("degrees", [90.0, 180.0])
@pytest.mark.parametrize("kind", ["tool-in-tracker", "target-in-camera"])
def test_hand_eye_start_reaches_the_optimum_of_a_start_at_the_truth(kind, degrees):
    """Noisy data, true mount turned 90 or 180 deg: LM from the data's guess = LM from the truth."""
    model = _model("ur5")
    rng = np.random.default_rng(9)
    p_true = random_errors(model, rng, 1e-3, np.deg2rad(0.2))
    turn = pin.SE3(pin.rpy.rpyToMatrix(np.deg2rad(degrees), 0, 0), np.zeros(3))
    columns = mount_columns(model)
    p_true[columns] = pin.log6(turn * pin.exp6(p_true[columns])).vector
    if kind == "target-in-camera":
        from pinocal.workflows.pipeline import place_plate

        frame = place_plate(model.apply(p_true), rng)
    else:
        frame = Plate(default_tracker(model.robot, rng))
    data = simulate_dataset(model, p_true, frame, 30, 1, NoiseModel(), rng, kind)
    new_qs = simulate_dataset(model, p_true, frame, 20, 1, NoiseModel(), rng, kind).qs
    measurements = data.measurements()
    p_guess = start_parameters(model, measurements, kind, "hand-eye")
    off = pin.exp6(p_guess[columns]).actInv(pin.exp6(p_true[columns]))
    assert np.linalg.norm(pin.log6(off).vector) < 0.1  # within tens of mrad, not pi
    p_truth_start = model.zeros()
    p_truth_start[columns] = p_true[columns]
    fits = []
    for p0 in (p_guess, p_truth_start):
        full = Problem(model, measurements, "plate", None, 0.21, p0, kind)
        problem = full.with_free(analyse(consistent_problem(full)).free)
        result = calibrate(problem, "lm")
        assert result.success
        # What the sensor would report at new configurations (the base gauge cancels).
        poses = Kinematics(model).poses(result.parameters, new_qs)
        fits.append(problem.kind.measure(new_qs, poses, problem.nuisance(result.x)).tMc)
    assert np.abs(fits[0] - fits[1]).max() < 1e-9


def test_corrected_urdf_marker_links_reproduce_held_out_points(tmp_path):
    """point-in-tracker through the CLI: the corrected URDF's marker links, seen from the fitted
    tracker pose, give the held-out tracker readings (noise-free) to 1e-9 m."""
    import json

    from pinocal.cli import main
    from pinocal.observations.datafile import read_measurements

    data = tmp_path / "d.csv"
    common = ["--robot", "ur5", "--observation", "point-in-tracker"]
    assert (
        main(
            [
                "simulate",
                *common,
                "--noise-mm",
                "0",
                "--repetitions",
                "1",
                "--n-poses",
                "25",
                "--holdout",
                "15",
                "--seed",
                "3",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    out = tmp_path / "out"
    held = data.with_name("d.holdout.csv")
    assert (
        main(
            [
                "calibrate",
                *common,
                "--data",
                str(data),
                "--validate",
                str(held),
                "--out",
                str(out),
                "-q",
            ]
        )
        == 0
    )
    record = json.loads((out / "calibration.json").read_text())
    assert record["observation"] == "point-in-tracker" and len(record["points"]) == 3
    pose = record["fixed_frame_pose"]
    oMw = pin.XYZQUATToSE3(np.array(pose["xyz"] + pose["quat_xyzw"]))
    model = pin.buildModelFromUrdf(str(out / record["corrected_urdf"]))
    model_data = model.createData()
    measured = read_measurements(held, load_robot("ur5"), "point-in-tracker")
    full_q = pin.neutral(model)
    names = load_robot("ur5").joint_names
    for k, i, xyz in zip(measured.config, measured.point, measured.xyz, strict=True):
        for name, value in zip(names, measured.qs[k], strict=True):
            full_q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, model_data, full_q)
        marker = model.getFrameId(f"{record['corrected_frame']}_marker_{measured.point_ids[i]}")
        predicted = oMw.actInv(model_data.oMf[marker].translation)
        assert np.abs(predicted - xyz).max() < 1e-9
