"""Calibration planning: safe, visible, reproducible, better than random; plan file and CLI.

Safety and visibility are checked independently of the planner: forward kinematics and collision
meshes from yourdfpy (floor, target), a collision model built here from the URDF and SRDF
(self-collision), and the view computed from the plate corners with plain numpy.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pinocal.cli import main
from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.model.error_models import GenericErrorModel
from pinocal.model.robot import (
    angles_from_configuration,
    configuration_from_angles,
    joint_limits,
    load_robot,
)
from pinocal.plan import (
    Setup,
    View,
    candidate_pool,
    criteria,
    plan_calibration,
    read_plan,
    write_plan,
)
from pinocal.plan.candidates import sees
from pinocal.plan.planfile import parse_plan
from pinocal.plan.select import greedy
from pinocal.plan.tour import joint_distances, path_length, tour
from pinocal.plan.updates import Forms

PLATE = pin.SE3(np.eye(3), np.array([0.55, 0.0, 0.0]))
N_POSES, N_CANDIDATES = 10, 600


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def setup():
    return Setup("target-in-camera", PLATE, View())


@pytest.fixture(scope="module")
def plan(ur5, setup):
    model = GenericErrorModel(ur5)
    return plan_calibration(
        model, setup, N_POSES, np.random.default_rng(3), "D", n_candidates=N_CANDIDATES
    )


def _share(robot):
    return next(p for p in robot.urdf.parents if p.name == "share")


@pytest.fixture(scope="module")
def urdf(ur5):
    import yourdfpy

    share = str(_share(ur5))
    return yourdfpy.URDF.load(
        str(ur5.urdf),
        load_meshes=False,
        load_collision_meshes=True,
        build_collision_scene_graph=True,
        filename_handler=lambda fname: fname.replace("package://", share + "/"),
    )


def _world_vertices(urdf, values):
    """Collision-mesh vertices of every link in the base, {link: (V, 3)} [m], by yourdfpy."""
    urdf.update_cfg(values)
    scene, out = urdf.collision_scene, {}
    for node in scene.graph.nodes_geometry:
        T, name = scene.graph[node]
        link = scene.graph.transforms.parents[node]
        out[link] = scene.geometry[name].vertices @ T[:3, :3].T + T[:3, 3]
    return out


def test_planned_configurations_are_within_limits_and_distinct(ur5, plan):
    values = angles_from_configuration(ur5, plan.qs)
    low, high = joint_limits(ur5)
    assert plan.qs.shape == (N_POSES, ur5.model.nq)
    assert np.all(values >= low) and np.all(values <= high)
    assert len({tuple(np.round(v, 9)) for v in values}) == N_POSES


def test_planned_configurations_see_the_whole_plate(ur5, plan, urdf):
    view, half = View(), 0.15
    corners = np.array([[0, 0, 0], [half, half, 0], [-half, half, 0], [-half, -half, 0]])
    corners = np.vstack([corners, [half, -half, 0]])
    oMp = PLATE.homogeneous
    for values in angles_from_configuration(ur5, plan.qs):
        urdf.update_cfg(values)
        oMc = urdf.get_transform("tool0")  # yourdfpy's FK, not Pinocchio's
        cMp = np.linalg.inv(oMc) @ oMp
        points = corners @ cMp[:3, :3].T + cMp[:3, 3]
        distance = np.linalg.norm(points, axis=1)
        angle = np.degrees(np.arccos(points[:, 2] / distance))
        assert np.all(angle <= np.degrees(view.fov) / 2 + 1e-9)
        assert np.all((distance >= view.min_range) & (distance <= view.max_range))
        to_camera = -points[0] / distance[0]
        tilt = np.degrees(np.arccos(np.clip(cMp[:3, 2] @ to_camera, -1, 1)))
        assert tilt <= np.degrees(view.max_tilt) + 1e-9


def test_planned_configurations_clear_the_floor_and_the_plate(ur5, plan, urdf):
    inverse = np.linalg.inv(PLATE.homogeneous)
    for values in angles_from_configuration(ur5, plan.qs):
        for link, v in _world_vertices(urdf, values).items():
            if link not in ("base_link", "shoulder_link"):  # these stand on the floor
                assert v[:, 2].min() >= 0.0, link
            local = v @ inverse[:3, :3].T + inverse[:3, 3]
            in_plate = np.all(np.abs(local[:, :2]) <= 0.15, axis=1)
            in_plate &= (local[:, 2] >= -0.01) & (local[:, 2] <= 0.0)  # the 1 cm thick plate
            assert not np.any(in_plate), link


def test_planned_configurations_are_free_of_self_collision(ur5, plan):
    """A collision model built here from the URDF and the SRDF, not the planner's."""
    model = pin.buildModelFromUrdf(str(ur5.urdf))
    geom = pin.buildGeomFromUrdf(
        model, str(ur5.urdf), pin.GeometryType.COLLISION, package_dirs=[str(_share(ur5))]
    )
    geom.addAllCollisionPairs()
    srdf = ur5.urdf.parent.parent / "srdf" / "ur5.srdf"
    pin.removeCollisionPairs(model, geom, str(srdf))
    data, geom_data = model.createData(), geom.createData()
    assert len(geom.collisionPairs) > 10
    for q in plan.qs:
        assert not pin.computeCollisions(model, data, geom, geom_data, q, False)


def test_the_planner_rejects_colliding_configurations(ur5, setup):
    pool = candidate_pool(ur5, setup, 50, np.random.default_rng(0), seeds=10)
    assert pool.rejected["collision"] > 0 or pool.rejected["view"] > 0
    folded = np.array([0.0, -1.6, 2.9, -1.3, 1.6, 0.0])  # elbow folded into the upper arm
    from pinocal.plan.candidates import CollisionChecker

    assert not CollisionChecker(ur5, setup).free(folded)


def test_the_plan_is_reproducible_with_its_seed(ur5, setup, plan):
    model = GenericErrorModel(ur5)
    again = plan_calibration(
        model, setup, N_POSES, np.random.default_rng(3), "D", n_candidates=N_CANDIDATES
    )
    np.testing.assert_array_equal(again.qs, plan.qs)
    other = plan_calibration(
        model, setup, N_POSES, np.random.default_rng(4), "D", n_candidates=N_CANDIDATES
    )
    assert not np.array_equal(other.qs, plan.qs)


def test_d_optimal_beats_random_on_the_criterion(plan):
    assert plan.planned.criterion > plan.random.criterion
    assert plan.planned.o1 > 0
    assert plan.planned.position_rms < plan.random.position_rms
    assert np.median(plan.planned.standard_errors / plan.random.standard_errors) < 1


def test_exchange_never_loses_to_the_greedy_start(plan):
    assert plan.selection.score >= plan.selection.greedy_score
    assert plan.selection.passes >= 1


def test_incremental_scores_equal_direct_evaluation():
    """The Woodbury updates of scores_with against the criterion computed from scratch."""
    rng = np.random.default_rng(1)
    G = rng.normal(size=(7, 6, 9))
    M = np.einsum("krd,kre->de", G[:3], G[:3]) + 0.1 * np.eye(9)
    W = criteria.reference_weight(rng.normal(size=(5, 6, 9)))
    for criterion in criteria.CRITERIA:
        fast = criteria.scores_with(criterion, M, G, 6, W=W)
        slow = [criteria.score(criterion, M + g.T @ g, 6, W) for g in G]
        np.testing.assert_allclose(fast, slow, rtol=1e-9)


def test_rank_r_updates_of_the_forms_equal_direct_evaluation():
    """Forms after adding and removing blocks: P, H, Z and both score kinds as if from scratch."""
    rng = np.random.default_rng(2)
    G = rng.normal(size=(20, 6, 11))
    W = criteria.reference_weight(rng.normal(size=(8, 6, 11)))
    M = np.einsum("krd,kre->de", G[:4], G[:4]) + 1e-3 * np.eye(11)
    forms = Forms.of(G, M, W).updated(7).updated(9).updated(2, -1.0)
    M = M + G[7].T @ G[7] + G[9].T @ G[9] - G[2].T @ G[2]
    direct = Forms.of(G, M, W)
    for name in ("P", "H", "Z"):
        np.testing.assert_allclose(getattr(forms, name), getattr(direct, name), atol=1e-9)
    traces = [criteria.value("pose", M + g.T @ g, 6, W) for g in G]
    np.testing.assert_allclose(forms.weighted_traces(), traces, rtol=1e-9)
    gains = [np.linalg.slogdet(M + g.T @ g)[1] - np.linalg.slogdet(M)[1] for g in G]
    np.testing.assert_allclose(forms.log_det_gains(), gains, rtol=1e-9)


def test_pose_criterion_is_the_mean_predicted_variance_at_the_references():
    """trace W M^-1 = mean over references of the trace of G_k M^-1 G_k^T."""
    rng = np.random.default_rng(3)
    G_ref, M = rng.normal(size=(5, 6, 9)), np.eye(9) * 2.0 + 0.1
    W = criteria.reference_weight(G_ref)
    direct = np.mean([np.trace(g @ np.linalg.inv(M) @ g.T) for g in G_ref])
    assert criteria.value("pose", M, 6, W) == pytest.approx(direct, rel=1e-12)
    with pytest.raises(InvalidInput, match="pose criterion needs a"):
        criteria.value("pose", M, 6)


@pytest.fixture(scope="module")
def pose_plan(ur5, setup):
    model = GenericErrorModel(ur5)
    return plan_calibration(model, setup, 10, np.random.default_rng(7), "pose", n_candidates=400)


def test_pose_plan_beats_random_on_its_criterion(pose_plan):
    assert pose_plan.n_reference == 50  # the pool's uniform part, max(50, 400 // 50)
    assert pose_plan.planned.criterion < pose_plan.random.criterion
    assert pose_plan.selection.score >= pose_plan.selection.greedy_score


def test_pose_plan_holds_the_references_apart_and_is_reproducible(ur5, setup, pose_plan):
    again = plan_calibration(
        GenericErrorModel(ur5), setup, 10, np.random.default_rng(7), "pose", n_candidates=400
    )
    np.testing.assert_array_equal(again.qs, pose_plan.qs)
    assert pose_plan.planned.criterion == again.planned.criterion
    assert np.all(pose_plan.selection.index >= pose_plan.n_reference)


@pytest.mark.parametrize("criterion", ["E", "A"])
def test_other_criteria_beat_random(ur5, setup, criterion):
    model = GenericErrorModel(ur5)
    p = plan_calibration(model, setup, 8, np.random.default_rng(5), criterion, n_candidates=300)
    if criterion == "E":
        assert p.planned.criterion > p.random.criterion
    else:  # A: the trace of the covariance, smaller is better
        assert p.planned.criterion < p.random.criterion


def test_greedy_picks_the_most_informative_block():
    G = np.zeros((3, 1, 2))
    G[0, 0], G[1, 0], G[2, 0] = [1.0, 0.0], [3.0, 0.0], [0.0, 2.0]
    assert list(greedy(G, 2, 2)) == [1, 2]


def test_tour_is_no_longer_than_the_selection_order(ur5, plan):
    rng = np.random.default_rng(0)
    shuffled = plan.qs[rng.permutation(len(plan.qs))]
    D = joint_distances(ur5, shuffled)
    order = tour(ur5, shuffled)
    assert sorted(order) == list(range(len(shuffled)))
    assert path_length(D, order) <= path_length(D, np.arange(len(shuffled))) + 1e-12


def test_existing_data_raise_the_information(ur5, setup, plan):
    model = GenericErrorModel(ur5)
    more = plan_calibration(
        model, setup, 5, np.random.default_rng(6), "D", n_candidates=300, existing=plan.qs
    )
    assert more.n_existing == N_POSES
    assert more.planned.log_det > plan.planned.log_det


def test_plan_file_round_trip(ur5, plan, tmp_path):
    path = write_plan(tmp_path / "plan.csv", ur5, plan.qs)
    assert path.read_text().splitlines()[0] == "pose," + ",".join(ur5.joint_names)
    np.testing.assert_allclose(read_plan(path, ur5), plan.qs, atol=1e-15)


def test_plan_file_errors_name_the_problem(ur5):
    with pytest.raises(InvalidInput, match="missing column.*required: pose, shoulder_pan_joint"):
        parse_plan("pose,shoulder_pan_joint\n0,0\n", ur5)
    header = "pose," + ",".join(ur5.joint_names)
    with pytest.raises(InvalidInput, match="outside the URDF limits"):
        parse_plan(f"{header}\n0,9,0,0,0,0,0\n", ur5)
    with pytest.raises(InvalidInput, match="is not a number"):
        parse_plan(f"{header}\n0,a,0,0,0,0,0\n", ur5)
    # one reader with ros capture's: integer ids, and a refused row named by its id
    with pytest.raises(InvalidInput, match="p.csv: pose 7, column 'shoulder_pan_joint'.*outside"):
        parse_plan(f"{header}\n3,0,0,0,0,0,0\n7,9,0,0,0,0,0\n", ur5, "p.csv")
    with pytest.raises(InvalidInput, match="line 2: pose id 0.5 is not an integer"):
        parse_plan(f"{header}\n0.5,0,0,0,0,0,0\n", ur5)


def test_unknown_criterion_lists_the_valid_ones(ur5, setup):
    with pytest.raises(InvalidName, match="valid criterions: D, E, A, pose"):
        plan_calibration(GenericErrorModel(ur5), setup, 5, np.random.default_rng(0), "G")


def test_point_in_tracker_plan(ur5):
    tracker = pin.SE3(pin.rpy.rpyToMatrix(0.0, -np.pi / 2, 0.0), np.array([2.0, 0.0, 0.4]))
    view = View(np.deg2rad(90.0), 0.5, 3.5, np.deg2rad(80.0))
    setup = Setup("point-in-tracker", tracker, view, markers=np.array([[0.0, 0.05, 0.05]]))
    p = plan_calibration(
        GenericErrorModel(ur5), setup, 10, np.random.default_rng(2), "D", n_candidates=300
    )
    assert p.planned.criterion > p.random.criterion
    assert 0 < len(p.identified) < GenericErrorModel(ur5).size  # one marker: mount not seen


def test_cli_writes_plan_and_record(tmp_path):
    out = tmp_path / "plan.csv"
    argv = ["plan", "--robot", "ur5", "--plate", "0.55,0,0,0,0,0", "--n-poses", "6"]
    assert main([*argv, "--candidates", "200", "--seed", "1", "--out", str(out)]) == 0
    record = json.loads((tmp_path / "plan.json").read_text())
    assert record["criterion"] == "pose" and record["n_poses"] == 6  # the default
    assert record["planned"]["criterion"] < record["random"]["criterion"]  # [m^2], smaller
    held_out = record["planned"]["predicted_held_out_error"]["position_rms_mm"]
    assert 0 < held_out < record["random"]["predicted_held_out_error"]["position_rms_mm"]
    assert set(record["planned"]["standard_errors"]) == set(record["identified"])
    assert len(read_plan(out, load_robot("ur5"))) == 6
    assert main([*argv, "--candidates", "200", "--out", str(out)]) == 2  # exists, no --force


def test_vectorised_frame_kinematics_equals_pinocchio(ur5):
    from pinocal.plan.candidates import FrameKinematics, sample_angles

    qs = configuration_from_angles(ur5, sample_angles(ur5, 50, np.random.default_rng(8)))
    poses = FrameKinematics(ur5).poses(qs)
    data = ur5.model.createData()
    for q, oMf in zip(qs, poses, strict=True):
        pin.forwardKinematics(ur5.model, data, q)
        expected = pin.updateFramePlacement(ur5.model, data, ur5.camera_frame_id).homogeneous
        np.testing.assert_allclose(oMf, expected, atol=1e-12)


@pytest.mark.parametrize("observation", ["target-in-camera", "point-in-tracker"])
def test_the_quick_view_test_equals_the_full_one(ur5, setup, observation):
    """sees() tests the first point before the rest: the same answer as in_view on every pose."""
    from pinocal.plan.candidates import FrameKinematics, in_view, sample_angles

    if observation != "target-in-camera":
        tracker = pin.SE3(pin.rpy.rpyToMatrix(0.0, -np.pi / 2, 0.0), np.array([2.0, 0.0, 0.4]))
        view = View(np.deg2rad(90.0), 0.5, 3.5, np.deg2rad(80.0))
        setup = Setup(observation, tracker, view, markers=np.array([[0.0, 0.05, 0.05]]))
    rng = np.random.default_rng(9)
    qs = configuration_from_angles(ur5, sample_angles(ur5, 4000, rng))
    pool = candidate_pool(ur5, setup, 30, rng, seeds=10).qs  # many that do see it
    oMfs = FrameKinematics(ur5).poses(np.vstack([qs, pool]))
    oMt = setup.oMt.homogeneous
    if observation == "target-in-camera":
        sMg = np.linalg.inv(oMfs) @ oMt
    else:
        sMg = np.linalg.inv(oMt) @ oMfs
    full = in_view(sMg, setup.seen_points, setup.view)
    assert full[-30:].all() and full.sum() >= 30
    np.testing.assert_array_equal(sees(oMfs, setup), full)


def test_reflection_folds_into_the_limits_and_keeps_what_is_inside():
    from pinocal.plan.candidates import reflect

    lower, upper = np.array([-1.0, 0.0]), np.array([2.0, 0.5])
    inside = np.array([[0.3, 0.2], [-1.0, 0.5]])
    np.testing.assert_allclose(reflect(inside, lower, upper), inside, atol=1e-15)
    out = np.array([[2.5, -0.1], [-1.5, 1.2], [8.5, -0.9]])
    np.testing.assert_allclose(reflect(out, lower, upper), [[1.5, 0.1], [-0.5, 0.2], [1.5, 0.1]])


def test_the_pool_is_safe_and_its_chains_are_distributed_as_its_uniform_part(ur5, setup):
    """Chain states and independent uniform samples: same marginals (two-sample KS, each joint)."""
    from scipy.stats import ks_2samp

    from pinocal.plan.candidates import CollisionChecker, FrameKinematics

    pool = candidate_pool(ur5, setup, 900, np.random.default_rng(10), seeds=300)
    assert pool.uniform == 300 and len(pool) == 900
    values = angles_from_configuration(ur5, pool.qs)
    low, high = joint_limits(ur5)
    assert np.all(values >= low) and np.all(values <= high)
    assert sees(FrameKinematics(ur5).poses(pool.qs), setup).all()
    checker = CollisionChecker(ur5, setup)
    assert all(checker.free(q) for q in pool.qs[::20])
    for j in range(ur5.model.nv):
        assert ks_2samp(values[:300, j], values[300:, j]).pvalue > 1e-3, j


def test_rank_k_exchange_updates_equal_a_refactorisation_to_1e_10():
    """A removal then an addition (one exchange) by Woodbury against Forms from scratch."""
    rng = np.random.default_rng(11)
    G = rng.normal(size=(40, 6, 12))
    W = criteria.reference_weight(rng.normal(size=(10, 3, 12)))
    chosen = np.arange(5)
    M = np.einsum("krd,kre->de", G[chosen], G[chosen])
    forms = Forms.of(G, M, W).updated(2, -1.0).updated(17)
    M = M - G[2].T @ G[2] + G[17].T @ G[17]
    direct = Forms.of(G, M, W)
    for name in ("P", "H", "Z"):
        a, b = getattr(forms, name), getattr(direct, name)
        assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b)), name
    np.testing.assert_allclose(forms.weighted_traces(), direct.weighted_traces(), rtol=1e-10)


def test_optimal_design_is_a_floor_for_every_plan():
    """phi*/N bounds trace W M^-1 of every N-subset; at convergence max d_k = phi (equivalence)."""
    from pinocal.plan.design import optimal_design
    from pinocal.plan.select import select

    rng = np.random.default_rng(12)
    G = rng.normal(size=(200, 3, 6)) * rng.uniform(0.2, 2.0, size=(200, 1, 1))
    W = criteria.reference_weight(rng.normal(size=(30, 3, 6)))
    design = optimal_design(G, W, tolerance=1e-4)
    assert design.lower <= design.value <= design.lower * (1 + 1e-3)
    assert np.isclose(design.weights.sum(), 1.0)
    n = 12
    chosen = select(G, 6, n, "pose", np.random.default_rng(0), W=W).index
    planned = criteria.value("pose", np.einsum("krd,kre->de", G[chosen], G[chosen]), 6, W)
    assert planned >= design.floor(n)
    for _ in range(20):
        index = rng.choice(len(G), n, replace=False)
        value = criteria.value("pose", np.einsum("krd,kre->de", G[index], G[index]), 6, W)
        assert value >= planned * (1 - 1e-9) or value >= design.floor(n)


def test_the_held_out_prediction_is_in_the_sensor_frame(plan, pose_plan):
    """The predicted held-out error [m]: planned below random, and pose lowest on it."""
    assert 0 < plan.planned.held_out_rms < plan.random.held_out_rms < 5e-3
    assert pose_plan.planned.held_out_rms < pose_plan.random.held_out_rms


def test_too_few_configurations_to_plan_are_refused_with_the_number_needed(tmp_path, capsys):
    """4 poses give 24 equations for ur5's 24 identifiable parameters and the fixed frame's 6."""
    from pinocal.cli import main

    out = tmp_path / "plan.csv"
    args = ["plan", "--robot", "ur5", "--n-poses", "4", "--candidates", "300", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "plan at least 5 configurations" in err and "Traceback" not in err
    assert not out.exists()


def test_without_an_srdf_every_pair_but_adjacent_links_is_checked():
    """so101 has no SRDF and several geometries per link: the pairs checked are those of
    geometries on two joints neither of which is the other's parent, counted here directly
    (removing adjacent pairs through the vector's references once skipped every other one)."""
    from itertools import combinations

    from pinocal.plan.candidates import CollisionChecker

    so101 = load_robot("so101")
    checker = CollisionChecker(so101, Setup("target-in-camera", PLATE, View(), floor=None))
    assert checker.srdf is None
    objects, parents = checker.geom.geometryObjects, so101.model.parents
    expected = set()
    for i, j in combinations(range(checker.n_geometries), 2):
        a, b = objects[i].parentJoint, objects[j].parentJoint
        if a != b and parents[a] != b and parents[b] != a:
            expected.add((i, j))
    checked = {
        (p.first, p.second) for p in checker.geom.collisionPairs if p.second < checker.n_geometries
    }
    assert len(expected) > 50
    assert checked == expected
