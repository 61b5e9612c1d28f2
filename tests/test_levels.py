"""Error-model levels, priors and model selection (issue 11)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.prior import PriorSpec, read_prior
from pinocal.fit.uncertainty import covariance, covariance_dense
from pinocal.model.error_models.levels import LEVELS, LevelErrorModel, level_model
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import format_measurements, format_points, parse_measurements
from pinocal.report.significance import parameter_table
from pinocal.simulation.camera import NoiseModel, Plate
from pinocal.simulation.sensors import default_tracker, random_markers
from pinocal.workflows.crossval import Candidate, concatenate, fit, kfold, ladder, select
from pinocal.workflows.pipeline import (
    make_error_model,
    random_errors,
    run_calibration,
    sensor_errors,
    simulate_dataset,
)

ROBOTS = {}


def _robot(name: str):  # noqa: ANN202
    if name not in ROBOTS:
        ROBOTS[name] = load_robot(name)
    return ROBOTS[name]


def _data(robot, truth, p_true, kind, n, rng, frame, markers, noise=NoiseModel()):  # noqa: ANN001, ANN202
    data = simulate_dataset(truth, p_true, frame, n, 1, noise, rng, kind, markers)
    fmt = format_points if kind == "point-in-tracker" else format_measurements
    return parse_measurements(fmt(data.qs, data.raw, robot), robot, observation=kind)


def _setup(name: str, kind: str, level: str, seed: int):  # noqa: ANN202
    robot = _robot(name)
    rng = np.random.default_rng(seed)
    frame = Plate(default_tracker(robot, rng))
    markers = random_markers(3, rng) if kind == "point-in-tracker" else None
    truth = make_error_model(robot, level)
    p_true = random_errors(truth, rng, 1e-3, np.deg2rad(0.2))
    return robot, rng, frame, markers, truth, p_true


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("level", ["frames", "offsets", "dh"])
def test_a_level_is_a_fixed_linear_map_of_generic_components(name, level):
    model = level_model(_robot(name), level)
    assert isinstance(model, LevelErrorModel)
    generic = model.generic
    p = np.random.default_rng(0).normal(0.0, 1e-2, model.size)
    joints, mount = model.placements(p)
    joints_g, mount_g = generic.placements(model.T @ p)
    for a, b in zip([*joints, mount], [*joints_g, mount_g], strict=True):
        assert np.allclose(a.homogeneous, b.homogeneous, atol=1e-15)
    G = generic.placement_jacobian(model.T @ p) @ model.T
    assert np.allclose(model.placement_jacobian(p), G, atol=1e-15)
    for column in model.T.T:  # each parameter moves one placement
        assert len({int(i) // 6 for i in np.flatnonzero(column)}) == 1


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_levels_are_nested(name):
    robot = _robot(name)
    maps = [level_model(robot, level).T for level in LEVELS[:3]]
    maps.append(np.eye(maps[0].shape[0]))
    for small, big in zip(maps, maps[1:], strict=False):
        assert np.linalg.matrix_rank(np.hstack([small, big])) == np.linalg.matrix_rank(big)


@pytest.mark.parametrize("level", ["offsets", "dh"])
def test_level_placement_jacobian_matches_finite_differences(level):
    model = level_model(_robot("panda"), level)
    p = np.random.default_rng(1).normal(0.0, 1e-2, model.size)
    G, eps = model.placement_jacobian(p), 1e-6
    before = [*model.placements(p)[0], model.placements(p)[1]]
    for k in range(model.size):
        dp = p.copy()
        dp[k] += eps
        after = [*model.placements(dp)[0], model.placements(dp)[1]]
        for j, (A, B) in enumerate(zip(before, after, strict=True)):
            fd = pin.log6(A.actInv(B)).vector / eps
            assert np.allclose(G[6 * j : 6 * j + 6, k], fd, atol=1e-6)  # O(eps) truncation


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_an_offset_is_a_shift_of_the_joint_value(name):
    from pinocal.model.kinematics import Kinematics

    model = level_model(_robot(name), "offsets")
    kin = Kinematics(model)
    q = np.random.default_rng(2).uniform(-1.0, 1.0, model.robot.model.nq)
    for j, joint in enumerate(model.robot.joint_names):
        p = model.vector({f"{joint}.offset": 0.05})
        shifted = q.copy()
        shifted[model.robot.model.joints[j + 1].idx_q] += 0.05
        a, b = kin.poses(p, [q])[0], kin.poses(model.zeros(), [shifted])[0]
        assert np.allclose(a.homogeneous, b.homogeneous, atol=1e-12)


def test_unknown_level_lists_the_levels():
    with pytest.raises(InvalidName, match="frames, offsets, dh, generic"):
        make_error_model(_robot("ur5"), "full")


@pytest.mark.parametrize("level", ["frames", "offsets", "dh"])
def test_noise_free_recovery_per_level(level):
    """Truth drawn from the level, fitted by the level: held-out noise-free data reproduced."""
    kind = "tool-in-tracker"
    robot, rng, frame, markers, truth, p_true = _setup("ur5", kind, level, seed=4)
    exact = NoiseModel(0.0, 0.0)
    train = _data(robot, truth, p_true, kind, 20, rng, frame, markers, exact)
    test = _data(robot, truth, p_true, kind, 30, rng, frame, markers, exact)
    cal = run_calibration(truth, train, "plate", "lm", NoiseModel(), rng, test, observation=kind)
    held = cal.validation["calibrated"]
    assert held["position_rms_mm"] < 1e-6 and held["orientation_rms_mrad"] < 1e-6


def test_prior_lowers_held_out_error_with_15_configurations():
    """Mean over seeds of the noise-free held-out error: with the truth's tolerances, lower."""
    kind, spec = "point-in-tracker", PriorSpec(1e-3, np.deg2rad(0.2))
    errors = {None: [], "prior": []}
    for seed in range(4):
        robot, rng, frame, markers, truth, p_true = _setup("ur5", kind, "generic", seed)
        train = _data(robot, truth, p_true, kind, 15, rng, frame, markers)
        test = _data(robot, truth, p_true, kind, 60, rng, frame, markers, NoiseModel(0.0, 0.0))
        for label, prior in ((None, None), ("prior", spec)):
            problem, x = fit(robot, Candidate("generic", prior), train, kind, "plate", NoiseModel())
            errors[label].append(sensor_errors(problem, x, test)["position_rms_mm"])
    assert np.mean(errors["prior"]) < np.mean(errors[None])


def test_prior_standard_errors_are_the_posterior_ones():
    kind = "tool-in-tracker"
    robot, rng, frame, markers, truth, p_true = _setup("ur5", kind, "generic", seed=2)
    train = _data(robot, truth, p_true, kind, 15, rng, frame, markers)
    spec = PriorSpec(1e-4, np.deg2rad(0.01))  # tight: it dominates
    problem, x = fit(robot, Candidate("generic", spec), train, kind, "plate", NoiseModel())
    C = covariance(problem, x, NoiseModel())
    assert np.allclose(C.covariance, covariance_dense(problem, x, NoiseModel()).covariance)
    sigmas = dict(zip(truth.names, problem.prior.sigmas, strict=True))
    for name, se in zip(problem.names, C.standard_errors, strict=False):
        assert se <= sigmas.get(name, np.inf) * (1 + 1e-9)  # never above its tolerance
    # The same estimated set with and without the prior: the prior's information lowers each SE.
    plain, x_plain = fit(robot, Candidate("generic"), train, kind, "plate", NoiseModel())
    with_prior = problem.with_free(plain.free)
    se_prior = covariance(with_prior, x_plain, NoiseModel()).standard_errors
    se_plain = covariance(plain, x_plain, NoiseModel()).standard_errors
    finite = np.isfinite(problem.prior.sigmas[list(plain.free)])
    n = len(plain.free)
    assert np.all(se_prior[:n][finite] < se_plain[:n][finite])


def test_prior_file_names_and_units(tmp_path):
    model = make_error_model(_robot("ur5"), "dh")
    path = tmp_path / "prior.json"
    path.write_text(json.dumps({"wrist_1_joint.a": 2.0, "wrist_1_joint.alpha": 0.5}))
    prior = read_prior(path, model, 1e-3)
    finite = {n: s for n, s in zip(model.names, prior.sigmas, strict=True) if np.isfinite(s)}
    assert finite == pytest.approx(
        {"wrist_1_joint.a": 2e-3, "wrist_1_joint.alpha": np.deg2rad(0.5)}
    )
    path.write_text(json.dumps({"elbow.zz": 1.0}))
    with pytest.raises(InvalidName, match="wrist_1_joint.a"):
        read_prior(path, model, 1e-3)


@pytest.mark.parametrize("level", ["frames", "offsets", "dh"])
def test_auto_picks_the_true_level(level):
    kind = "tool-in-tracker"
    robot, rng, frame, markers, truth, p_true = _setup("ur5", kind, level, seed=1)
    data = _data(robot, truth, p_true, kind, 40, rng, frame, markers)
    selection = select(robot, data, kind, NoiseModel(), ladder(None), np.random.default_rng(0), 4)
    assert selection.best.level == level, selection.reason
    assert [row.candidate.level for row in selection.rows] == list(LEVELS)


def test_kfold_partitions_and_rejects_bad_k():
    folds = kfold(10, 3, np.random.default_rng(0))
    assert sorted(np.concatenate(folds).tolist()) == list(range(10))
    with pytest.raises(InvalidInput, match="2 <= K <= 10"):
        kfold(10, 11, np.random.default_rng(0))


def test_sessions_concatenate():
    kind = "point-in-tracker"
    robot, rng, frame, markers, truth, p_true = _setup("ur5", kind, "frames", seed=0)
    a, b = (_data(robot, truth, p_true, kind, n, rng, frame, markers) for n in (3, 4))
    both = concatenate([a, b])
    assert len(both) == 7 and both.config.max() == 6 and len(both.xyz) == len(a.xyz) + len(b.xyz)


def test_parameter_table_flags_implausible_estimates():
    rows = parameter_table(
        ["a", "b"], {"a": "m", "b": "rad"}, {"a": 0.03, "b": 0.01}, {"a": 0.001, "b": 0.02}
    )
    assert rows[0]["significance"] == pytest.approx(30.0) and "beyond 20 mm" in rows[0]["warning"]
    assert rows[1]["warning"] is None and rows[1]["significance"] == pytest.approx(0.5)


def test_calibrate_auto_with_cv_and_prior_writes_the_ladder(tmp_path):
    from pinocal.cli import main

    data = tmp_path / "d.csv"
    common = ["--robot", "ur5", "--observation", "tool-in-tracker"]
    sim = ["simulate", *common, "--error-model", "offsets", "--n-poses", "24", "--repetitions", "1"]
    assert main([*sim, "--holdout", "10", "--seed", "3", "--out", str(data)]) == 0
    out = tmp_path / "out"
    argv = [
        "calibrate",
        *common,
        "--data",
        str(data),
        "--validate",
        str(tmp_path / "d.holdout.csv"),
    ]
    argv += ["--cv", "3", "--error-model", "auto", "--prior-mm", "1", "--out", str(out), "-q"]
    assert main(argv) == 0
    record = json.loads((out / "calibration.json").read_text())
    selection = record["model_selection"]
    assert record["error_model"] == selection["chosen_level"] == "offsets", selection["reason"]
    assert selection["protocol"] == "cv" and selection["folds"] == 3
    assert {"d.holdout.csv"} == set(selection["rows"][0]["sessions"])
    assert any(row["prior"] == "1 mm" for row in selection["rows"])
    assert record["prior"] == (None if selection["chosen_prior"] is None else record["prior"])
    assert all("significance" in row for row in record["parameter_table"])
    report = (out / "report.html").read_text()
    assert "Error-model levels on held-out data" in report and "Parameter significance" in report
    assert "<svg" in report and not list(out.glob("*.png"))  # figures embedded, none beside


def test_auto_without_held_out_data_chooses_by_leave_one_out(tmp_path):
    import json

    from pinocal.cli import main

    data = tmp_path / "d.csv"
    common = ["--robot", "ur5", "--observation", "tool-in-tracker"]
    assert main(["simulate", *common, "--n-poses", "20", "--out", str(data), "-q"]) == 0
    argv = ["calibrate", *common, "--data", str(data), "--error-model", "auto", "--no-report"]
    assert main([*argv, "--out", str(tmp_path / "o"), "-q"]) == 0
    selection = json.loads((tmp_path / "o" / "calibration.json").read_text())["model_selection"]
    assert selection["protocol"] == "loo" and selection["folds"] is None
    labels = [row["label"] for row in selection["rows"]]
    assert labels[:5] == ["frames", "offsets", "dh", "generic (D-H directions)", "generic"]


def test_the_ladder_speaks_in_the_data_units():
    """Scores of pixel data are reprojection errors [px]: the pick's reason, the record and its
    score description say px (and mm for everything else)."""
    from pinocal.workflows.crossval import Row, Selection, pick

    rows = [
        Row(Candidate("frames"), 6, 2.0, None, 2.0, {}),
        Row(Candidate("generic"), 24, 0.5, None, 0.5, {}),
    ]
    chosen, reason = pick(rows, unit="px")
    assert chosen == 1 and "0.5000 px" in reason and "mm" not in reason
    record = Selection(tuple(rows), chosen, reason, "cv", 3, 0, unit="px").as_dict()
    assert record["unit"] == "px" and "[px]" in record["score"]
    assert Selection(tuple(rows), chosen, reason, "cv", 3, 0).as_dict()["unit"] == "mm"


def test_dh_of_two_branches_from_the_root_spans_the_generic_model(tmp_path):
    """TIAGo with its torso fixed: the head and the arm both start at the root, and only their
    relative placement is seen. ``dh`` pairs the arm's first axis with the head's (the relative
    columns); without them it lacked 3 of the generic model's identifiable directions."""
    from pinocal.fit.problem import Problem

    tiago = load_robot("tiago", "xtion_rgb_optical_frame", target_frame="arm_tool_link")
    text = tiago.urdf.read_text()
    fixed = text.replace(
        '<joint name="torso_lift_joint" type="prismatic">',
        '<joint name="torso_lift_joint" type="fixed">',
    )
    assert fixed != text
    (tmp_path / "tiago.urdf").write_text(fixed)
    robot = load_robot(
        tmp_path / "tiago.urdf", "xtion_rgb_optical_frame", target_frame="arm_tool_link"
    )
    roots = [n for j, n in enumerate(robot.joint_names) if robot.model.parents[j + 1] == 0]
    assert roots == ["arm_1_joint", "head_1_joint"]
    board = Plate(pin.SE3(pin.rpy.rpyToMatrix(1.619, 0, -1.716), np.zeros(3)))
    ranks = {}
    for level in ("dh", "generic"):
        model = make_error_model(robot, level)
        rng = np.random.default_rng(0)
        data = simulate_dataset(model, model.zeros(), board, 30, 1, NoiseModel(0.0, 0.0), rng)
        problem = Problem(model, data.measurements(), "plate")
        s = np.linalg.svd(
            problem.residuals_and_jacobian(np.zeros(problem.size))[1], compute_uv=False
        )
        ranks[level] = int(np.sum(s > 1e-9 * s[0]))
    pair = [n for n in make_error_model(robot, "dh").names if n.startswith("arm_1_joint.")]
    assert pair == ["arm_1_joint.offset", "arm_1_joint.a", "arm_1_joint.alpha", "arm_1_joint.beta"]
    assert ranks["dh"] == ranks["generic"] == 42
