"""The candidate pool: random configurations that are safe and see the target.

A candidate is inside the joint limits (sampled uniformly within them), away from singularity, in
view of the sensor, and free of collision: between the arm's own links (the URDF's collision
geometry through Pinocchio and coal, pairs disabled by the robot's SRDF or, without one, adjacent
links skipped), with the floor (a half-space) and with the target (a box). A URDF without collision
geometry is checked on its joint and measured-frame origins against the floor and the target only.

The view is a cone of full angle ``fov`` on the sensor's z axis and a distance range. For
``target-in-camera`` the sensor is the camera (the measured frame) and the points that must be seen
are the plate centre and corners; for the tracker kinds the sensor is the fixed tracker and the
points are the markers (``point-in-tracker``) or the measured frame's origin (``tool-in-tracker``).
The tilt is the angle between the seen frame's z axis (plate normal, or the measured frame's z)
and the line of sight back to the sensor.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidInput
from pinocal.model.robot import Robot, configuration_from_angles, joint_limits
from pinocal.model.two_chains import relative_jacobian

log = logging.getLogger(__name__)
CAMERA_KIND = "target-in-camera"
PLATE_THICKNESS = 0.01  # [m] of the target box behind the plate surface
TRACKER_BOX = 0.2  # [m] edge of the box that stands for a tracker, behind its origin
FLOOR_BOX = np.array([100.0, 100.0, 1.0])  # [m] the floor: a slab whose top is the floor plane


@dataclass(frozen=True)
class View:
    """When the sensor sees the target.

    Attributes:
        fov: Full angle of the view cone about the sensor's z axis [rad].
        min_range, max_range: Distance range of every seen point from the sensor [m].
        max_tilt: Largest angle between the seen frame's z axis and the line of sight [rad].
        min_singular_value: Smallest singular value of the measured frame's 6 x nq Jacobian
            (keeps candidates away from singular configurations).
    """

    fov: float = np.deg2rad(60.0)
    min_range: float = 0.3
    max_range: float = 1.5
    max_tilt: float = np.deg2rad(60.0)
    min_singular_value: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 < self.fov < np.pi:
            raise InvalidInput(f"fov must be in (0, 180) deg, got {np.rad2deg(self.fov):g}")
        if not 0.0 <= self.min_range < self.max_range:
            raise InvalidInput(
                f"range must satisfy 0 <= min < max, got {self.min_range:g}, {self.max_range:g} m"
            )


def tracker_view() -> View:
    """Defaults for a fixed tracker: a wide cone and a long range."""
    return View(fov=np.deg2rad(90.0), min_range=0.5, max_range=5.0, max_tilt=np.deg2rad(80.0))


def _plate_points(size: float) -> np.ndarray:
    h = size / 2
    return np.array([[0, 0, 0], [h, h, 0], [-h, h, 0], [-h, -h, 0], [h, -h, 0]], dtype=float)


@dataclass(frozen=True)
class Setup:
    """Where the fixed frame is and what must be seen.

    Attributes:
        observation: Observation kind (``target-in-camera``, ``tool-in-tracker``,
            ``point-in-tracker``).
        oMt: Pose of the fixed frame in the base: the plate (camera kinds) or the tracker [m].
        view: Visibility limits.
        plate_size: Edge of the square plate [m] (camera kind).
        markers: Marker positions in the measured frame, shape (K, 3) [m] (point kind).
        floor: Height of the floor plane in the base frame [m]; None for no floor.
        clearance: Margin kept from the floor and the target [m].
    """

    observation: str
    oMt: pin.SE3
    view: View = field(default_factory=View)
    plate_size: float = 0.3
    markers: np.ndarray = field(default_factory=lambda: np.zeros((1, 3)))
    floor: float | None = 0.0
    clearance: float = 0.01

    @property
    def seen_points(self) -> np.ndarray:
        """Points that must be in view, in the seen frame (plate or measured frame), (P, 3)."""
        if self.observation == CAMERA_KIND:
            return _plate_points(self.plate_size)
        if self.observation == "point-in-tracker":
            return np.asarray(self.markers, dtype=float).reshape(-1, 3)
        return np.zeros((1, 3))


def in_view(sMg: np.ndarray, points: np.ndarray, view: View) -> np.ndarray:
    """Which poses of a seen frame g put every one of its points in the view of the sensor s.

    Args:
        sMg: Poses of the seen frame in the sensor frame, homogeneous, shape (B, 4, 4) [m].
        points: Points in the seen frame, (P, 3) [m]; the first one is its centre for the tilt.
        view: The limits.

    Returns:
        Shape (B,) booleans.
    """
    R, t = sMg[:, :3, :3], sMg[:, :3, 3]
    p = np.einsum("bij,pj->bpi", R, points) + t[:, None, :]  # (B, P, 3)
    distance = np.linalg.norm(p, axis=2)
    ok = np.all((distance >= view.min_range) & (distance <= view.max_range), axis=1)
    ok &= np.all(p[:, :, 2] >= distance * np.cos(view.fov / 2), axis=1)
    facing = -np.einsum("bi,bi->b", R[:, :, 2], p[:, 0]) / np.maximum(distance[:, 0], 1e-12)
    return ok & (facing >= np.cos(view.max_tilt))


def sees(oMfs: np.ndarray, setup: Setup) -> np.ndarray:
    """Which measured-frame poses oMf (B, 4, 4) see the fixed frame (see the module docstring).

    The first seen point alone is tested first (range and cone: a necessary condition, cheap),
    and the whole test runs on the poses that pass: most poses of a joint box see nothing.
    """
    R, t = oMfs[:, :3, :3], oMfs[:, :3, 3]
    oMt = setup.oMt.homogeneous
    points = setup.seen_points
    if setup.observation == CAMERA_KIND:  # the sensor is the camera: sMg = oMf^-1 oMt
        first = np.einsum("bji,bj->bi", R, oMt[:3, :3] @ points[0] + oMt[:3, 3] - t)
    else:  # the sensor is the fixed tracker: sMg = oMt^-1 oMf
        first = (np.einsum("bij,j->bi", R, points[0]) + t - oMt[:3, 3]) @ oMt[:3, :3]
    view = setup.view
    distance = np.linalg.norm(first, axis=1)
    near = (distance >= view.min_range) & (distance <= view.max_range)
    near &= first[:, 2] >= distance * np.cos(view.fov / 2)
    ok = np.zeros(len(oMfs), dtype=bool)
    index = np.flatnonzero(near)
    if len(index):
        if setup.observation == CAMERA_KIND:
            sMg = rigid_inverse(oMfs[index]) @ oMt
        else:
            sMg = rigid_inverse(oMt[None]) @ oMfs[index]
        ok[index] = in_view(sMg, points, view)
    return ok


def rigid_inverse(aMb: np.ndarray) -> np.ndarray:
    """bMa of rigid transforms aMb, homogeneous, shape (B, 4, 4)."""
    out = np.zeros_like(aMb)
    Rt = np.swapaxes(aMb[:, :3, :3], 1, 2)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -np.einsum("bij,bj->bi", Rt, aMb[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


class FrameKinematics:
    """Vectorised forward kinematics of the nominal measured frame: many configurations at once.

    Pinocchio computes one configuration per call (a few microseconds of Python each); a pool
    needs millions, of which a fraction of a percent see the target. This is the chain product of
    :func:`pinocal.model.batch.camera_poses_batch` with the model's own placements.
    """

    def __init__(self, robot: Robot):
        from pinocal.model.batch import Chain

        model = robot.model
        self.chain = Chain.of(robot)
        self.joints = np.array([M.homogeneous for M in model.jointPlacements[1:]])[None]
        self.frame = model.frames[robot.camera_frame_id].placement.homogeneous[None]
        # Two chains: the target's own chain, whose frame the poses are then expressed in.
        target = robot.target_frame
        self.target = None if target is None else FrameKinematics(Robot(model, target))

    def poses(self, qs: np.ndarray) -> np.ndarray:
        """oMf of configurations qs (B, nq), homogeneous, shape (B, 4, 4) [m]; for two chains
        the camera's pose in the target frame, ``oMl^-1 oMf``."""
        from pinocal.model.batch import camera_poses_batch

        out = np.zeros((len(qs), 4, 4))
        out[:, :3] = camera_poses_batch(self.chain, self.joints, self.frame, qs)[0]
        out[:, 3, 3] = 1.0
        if self.target is not None:
            return rigid_inverse(self.target.poses(qs)) @ out
        return out


def target_box(setup: Setup) -> tuple[pin.SE3, np.ndarray]:
    """Pose in the base and edge lengths [m] of the box that stands for the fixed frame's body."""
    if setup.observation == CAMERA_KIND:
        size = np.array([setup.plate_size, setup.plate_size, PLATE_THICKNESS])
    else:
        size = np.full(3, TRACKER_BOX)
    centre = pin.SE3(np.eye(3), np.array([0.0, 0.0, -size[2] / 2]))
    return setup.oMt * centre, size


def package_dirs(urdf: Path) -> list[str]:
    """Folders that may hold the URDF's ``package://`` meshes: its ancestors.

    example-robot-data's meshes resolve from the folder that contains ``example-robot-data/``
    (STACK.md); a ROS-style package resolves from its parent.
    """
    return [str(p) for p in Path(urdf).resolve().parents][:8]


def find_srdf(robot: Robot) -> Path | None:
    """The robot's SRDF (disabled collision pairs): example-robot-data's, or ``../srdf/<stem>``."""
    if robot.urdf is None:
        return None
    try:
        path = _example_robot_srdf(robot.name)
    except Exception as exc:  # noqa: BLE001 - a loader that fails is no SRDF
        log.debug("no SRDF from example-robot-data for %s: %s", robot.name, exc)
        path = None
    if path is not None and path.is_file():
        return path
    guess = Path(robot.urdf).parent.parent / "srdf" / f"{Path(robot.urdf).stem}.srdf"
    return guess if guess.is_file() else None


def _example_robot_srdf(name: str) -> Path | None:
    """example-robot-data's SRDF path of robot ``name``, read from its loader's class attributes.

    Instantiating the loader would build the robot's models first (about a second).
    """
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS.get(name)
    if loader is None or not loader.srdf_filename:
        return None
    model_path = loader.model_path
    if model_path is None:
        where = f"{loader.path}/{loader.urdf_subpath}/{loader.urdf_filename}"
        model_path = robots_loader.getModelPath(where)
    return Path(model_path, loader.path, loader.srdf_subpath, loader.srdf_filename)


def adjacent_pairs(model: pin.Model, geom: pin.GeometryModel) -> list[pin.CollisionPair]:
    """The collision pairs of ``geom`` between geometries of a joint and of its parent joint, as
    copies: the vector hands out references, which each removal shifts to the next pair (removing
    through them skipped every other adjacent pair of a link with several geometries)."""
    parents, objects = model.parents, geom.geometryObjects
    return [
        pin.CollisionPair(pair.first, pair.second)
        for pair in geom.collisionPairs
        if parents[objects[pair.first].parentJoint] == objects[pair.second].parentJoint
        or parents[objects[pair.second].parentJoint] == objects[pair.first].parentJoint
    ]


class CollisionChecker:
    """Self-, floor and target collision of configurations (see the module docstring).

    It owns its geometry model and data; :meth:`free` only reads the configuration.

    Attributes:
        n_geometries: Collision geometries of the arm (0 if the URDF has none).
        n_pairs: Collision pairs checked.
        srdf: The SRDF used to disable pairs, if any.
    """

    def __init__(self, robot: Robot, setup: Setup, srdf: Path | None = None):
        self.robot, self.setup = robot, setup
        self.model = robot.model
        self.data = self.model.createData()
        self.geom = self._arm_geometry()
        self.n_geometries = self.geom.ngeoms
        self.srdf = srdf if srdf is not None else find_srdf(robot)
        self._self_pairs()
        self._environment_pairs()
        self.n_pairs = len(self.geom.collisionPairs)
        self.geom_data = self.geom.createData()
        box_pose, size = target_box(setup)
        self._box_inverse, self._box_half = box_pose.inverse(), size / 2 + setup.clearance

    def _arm_geometry(self) -> pin.GeometryModel:
        if self.robot.urdf is None:
            return pin.GeometryModel()
        try:
            return pin.buildGeomFromUrdf(
                self.model,
                str(self.robot.urdf),
                pin.GeometryType.COLLISION,
                package_dirs=package_dirs(self.robot.urdf),
            )
        except (RuntimeError, ValueError, OSError) as exc:
            log.warning("%s: no collision geometry (%s)", self.robot.urdf, exc)
            return pin.GeometryModel()

    def _self_pairs(self) -> None:
        if self.geom.ngeoms == 0:
            log.warning("%s has no collision geometry: self-collision not checked", self.robot.name)
            return
        self.geom.addAllCollisionPairs()  # skips geometries of the same joint
        if self.srdf is not None:
            pin.removeCollisionPairs(self.model, self.geom, str(self.srdf))
            return
        for pair in adjacent_pairs(self.model, self.geom):
            self.geom.removeCollisionPair(pair)

    def _environment_pairs(self) -> None:
        import coal

        n_arm = self.geom.ngeoms
        box_pose, size = target_box(self.setup)
        margin = self.setup.clearance
        box = pin.GeometryObject("target", 0, 0, box_pose, coal.Box(*(size + 2 * margin)))
        box_id = self.geom.addGeometryObject(box)
        floor_id = None
        if self.setup.floor is not None:
            # A large thin box, not a coal.Halfspace: mesh-halfspace tests every triangle.
            top = self.setup.floor + margin
            under = pin.SE3(np.eye(3), np.array([0.0, 0.0, top - FLOOR_BOX[2] / 2]))
            floor = pin.GeometryObject("floor", 0, 0, under, coal.Box(*FLOOR_BOX))
            floor_id = self.geom.addGeometryObject(floor)
        for i in range(n_arm):
            joint = self.geom.geometryObjects[i].parentJoint
            self.geom.addCollisionPair(pin.CollisionPair(i, box_id))
            if floor_id is not None and joint > 1:  # the base and first link stand on the floor
                self.geom.addCollisionPair(pin.CollisionPair(i, floor_id))

    def free(self, q: npt.ArrayLike) -> bool:
        """Whether configuration q (nq,) collides with nothing."""
        q = np.asarray(q, dtype=float)
        if self.n_geometries:
            return not pin.computeCollisions(
                self.model, self.data, self.geom, self.geom_data, q, True
            )
        return self._origins_free(q)

    def _origins_free(self, q: np.ndarray) -> bool:
        """Without geometry: joint origins (below the first) and the measured frame, as points."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        origins = [self.data.oMi[j].translation for j in range(2, self.model.njoints)]
        origins.append(self.data.oMf[self.robot.camera_frame_id].translation)
        points = np.array(origins)
        floor = self.setup.floor
        if floor is not None and np.any(points[:, 2] < floor + self.setup.clearance):
            return False
        local = points @ self._box_inverse.rotation.T + self._box_inverse.translation
        return not np.any(np.all(np.abs(local) <= self._box_half, axis=1))


@dataclass(frozen=True)
class Candidates:
    """A pool of safe, visible configurations.

    Attributes:
        qs: Configurations, shape (C, nq) [rad or m].
        tried: Configurations tested to find them (uniform samples and chain proposals).
        rejected: How many were rejected by each test (``view``, ``singular``, ``collision``).
        uniform: The first ``uniform`` configurations are independent uniform samples of the
            safe visible set; the others are later states of random-walk chains started from
            them (uniformly distributed too, but each correlated with its chain's start).
    """

    qs: np.ndarray
    tried: int
    rejected: dict[str, int]
    uniform: int = -1

    def __post_init__(self) -> None:
        if self.uniform < 0:
            object.__setattr__(self, "uniform", len(self.qs))

    def __len__(self) -> int:
        return len(self.qs)


def sample_angles(robot: Robot, n: int, rng: np.random.Generator) -> np.ndarray:
    """n joint-value vectors uniform within the limits, (n, nv); continuous joints in [-pi, pi]."""
    lower, upper = _bounds(robot)
    return rng.uniform(lower, upper, size=(n, robot.model.nv))


def _bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    lower, upper = joint_limits(robot)
    unbounded = np.isinf(lower) | np.isinf(upper)
    return np.where(unbounded, -np.pi, lower), np.where(unbounded, np.pi, upper)


def reflect(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Values folded back into [lower, upper] by reflection at the bounds (any distance out).

    A Gaussian step followed by this fold is a symmetric proposal: the density of going from a
    to b equals that of going from b to a, so a random walk that moves only inside a set keeps
    the uniform distribution on it.
    """
    width = upper - lower
    phase = np.mod(values - lower, 2 * width)
    return lower + np.where(phase > width, 2 * width - phase, phase)


class _Tester:
    """Tests joint-value vectors, counting why the rejected ones were."""

    def __init__(self, robot: Robot, setup: Setup, checker: CollisionChecker):
        self.robot, self.setup, self.checker = robot, setup, checker
        self.kinematics = FrameKinematics(robot)
        self.data = robot.model.createData()
        self.tried = 0
        self.rejected = {"view": 0, "singular": 0, "collision": 0}

    def safe(self, angles: np.ndarray) -> np.ndarray:
        """Which joint-value vectors (B, nv) are safe and see the target, (B,) booleans.

        The view is tested on all at once; singularity and collisions (coal, the slow tests)
        only on the few that see the target.
        """
        qs = configuration_from_angles(self.robot, angles)
        ok = sees(self.kinematics.poses(qs), self.setup)
        self.tried += len(angles)
        self.rejected["view"] += int(len(angles) - ok.sum())
        for k in np.flatnonzero(ok):
            if not self._far_from_singular(qs[k]):
                self.rejected["singular"] += 1
                ok[k] = False
            elif not self.checker.free(qs[k]):
                self.rejected["collision"] += 1
                ok[k] = False
        return ok

    def _far_from_singular(self, q: np.ndarray) -> bool:
        model, frame, target = (
            self.robot.model,
            self.robot.camera_frame_id,
            self.robot.target_frame_id,
        )
        if target is not None:  # two chains: the camera's motion relative to the target
            J = relative_jacobian(model, self.data, frame, target, q)
        else:
            J = pin.computeFrameJacobian(model, self.data, q, frame, pin.LOCAL)
        return bool(np.linalg.svd(J, compute_uv=False)[-1] > self.setup.view.min_singular_value)


def _uniform(
    tester: _Tester, n: int, rng: np.random.Generator, max_tries: int, batch: int
) -> np.ndarray:
    """Up to n joint-value vectors by rejection: uniform in the joint box, kept if safe.

    Batches grow from 1024 to ``batch`` as the rate of safe samples so far asks (a whole batch
    is tested, and its collision tests cost more than its view tests when many see the target).
    """
    found: list[np.ndarray] = []
    count, size = 0, 1024
    while count < n and tester.tried < max_tries:
        angles = sample_angles(tester.robot, size, rng)
        kept = angles[tester.safe(angles)][: n - count]
        found.append(kept)
        count += len(kept)
        rate = max(count, 1) / tester.tried
        size = int(np.clip(1.2 * (n - count) / rate, 1024, batch))
    return np.concatenate(found) if found else np.zeros((0, tester.robot.model.nv))


def _walks(
    tester: _Tester,
    starts: np.ndarray,
    n: int,
    rng: np.random.Generator,
    step: float,
    thin: int,
    max_tries: int,
) -> np.ndarray:
    """Up to n more joint-value vectors from random-walk chains inside the safe visible set.

    Each chain starts at one of ``starts`` (uniform samples of the set) and proposes a Gaussian
    step folded into the limits (:func:`reflect`, symmetric); it moves if the proposal is safe
    and stays otherwise. That is the Metropolis chain whose stationary distribution is uniform on
    the set, and a chain started from that distribution stays in it: every state is a uniform
    sample. Every ``thin`` steps, each chain that moved since its last record is recorded.
    """
    lower, upper = _bounds(tester.robot)
    sigma = np.minimum(step, 0.1 * (upper - lower))  # [rad], or [m] for a short prismatic joint
    chains = starts.copy()
    last = starts.copy()
    found: list[np.ndarray] = []
    count, steps = 0, 0
    while count < n and tester.tried < max_tries:
        proposals = reflect(chains + rng.normal(0.0, 1.0, chains.shape) * sigma, lower, upper)
        moved = tester.safe(proposals)
        chains[moved] = proposals[moved]
        steps += 1
        if steps % thin == 0:
            new = np.any(chains != last, axis=1)
            kept = chains[new][: n - count]
            found.append(kept.copy())
            count += len(kept)
            last = chains.copy()
    return np.concatenate(found) if found else np.zeros((0, len(lower)))


def candidate_pool(
    robot: Robot,
    setup: Setup,
    n: int,
    rng: np.random.Generator,
    checker: CollisionChecker | None = None,
    seeds: int | None = None,
    step: float = 0.3,
    max_tries: int = 20_000_000,
    batch: int = 65_536,
    thin: int = 3,
) -> Candidates:
    """n configurations that are safe and see the target, distributed uniformly on that set.

    Rejection sampling finds ``seeds`` of them: configurations uniform in the joint box, forward
    kinematics of a whole batch at once (:class:`FrameKinematics`), the view tested on all,
    singularity and collisions on the few that see the target. The visible set is a small part
    of the joint box (0.1-1 % for an arm looking at a plate), so random-walk chains started from
    those seeds fill the rest (:func:`_walks`): their states are uniform on the set too, only
    correlated along each chain.

    Args:
        robot: The arm.
        setup: Fixed frame, view and floor.
        n: Pool size.
        rng: Random generator.
        checker: Collision checker of ``robot`` and ``setup`` (built if None).
        seeds: Configurations found by rejection before the chains; None samples all n by
            rejection (independent samples).
        step: Standard deviation of a chain's step in each joint [rad] (at most a tenth of its
            range).
        max_tries: Budget of configurations tested.
        batch: Configurations sampled at a time by rejection.
        thin: Chain steps between records.

    Raises:
        InvalidInput: Fewer than n were found in ``max_tries`` tests (the message says which
            test rejected most of them).
    """
    tester = _Tester(
        robot, setup, checker if checker is not None else CollisionChecker(robot, setup)
    )
    uniform = n if seeds is None else min(max(int(seeds), 1), n)
    angles = _uniform(tester, uniform, rng, max_tries, batch)
    if 0 < len(angles) < n:
        angles = np.vstack(
            [angles, _walks(tester, angles, n - len(angles), rng, step, thin, max_tries)]
        )
    if len(angles) < n:
        worst = max(tester.rejected, key=lambda test: tester.rejected[test])
        raise InvalidInput(
            f"found only {len(angles)} of {n} safe configurations that see the target in "
            f"{tester.tried} tries (most rejected: {worst}, {tester.rejected}); move the target "
            "(--plate), widen --fov or --range, or ask for fewer --candidates"
        )
    qs = configuration_from_angles(robot, angles)
    return Candidates(qs, tester.tried, dict(tester.rejected), min(uniform, len(angles)))
