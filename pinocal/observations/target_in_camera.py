"""The ``target-in-camera`` kind: an eye-in-hand camera reports the target pose ``tMc``.

The measured frame is the camera; the target (plate) pose in the base ``oMc`` is the nuisance.
Three formulations, each giving 6-D errors (position dp [m], orientation delta [rad]):

- ``adjacent`` (the paper): for k = 1..N-1, model ``dT_k = oMt_k^-1 oMt_{k+1}``, measured
  ``dT_k^meas = tMc_k tMc_{k+1}^-1``, error ``log6(dT_k^-1 dT_k^meas)``. The plate pose cancels.
- ``all-pairs``: the same for every pair k < l.
- ``plate``: absolute errors ``log6(tMc_k^-1 oMt_k^-1 oMc)`` with the plate pose oMc estimated as 6
  nuisance parameters, ``oMc = oMc0 exp6(xi)``.

Writing ``E = M^-1 dT`` (M the measurement), the relative error is ``-log6(E)`` and a change
``oMt_k <- oMt_k exp6(J_k dp)`` gives ``d error = -Jlog6(E) (J_l - Ad(dT^-1) J_k) dp``.

The kind evaluates these on stacked arrays over all configurations (:mod:`pinocal.model.lie`); the
functions below that take lists of ``pin.SE3`` are the loop-per-configuration reference they
equal to ~1e-15.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.exceptions import InvalidName
from pinocal.model.engine import check_engine
from pinocal.model.kinematics import PoseStack
from pinocal.model.lie import (
    absolute_pose,
    act_inv,
    action_inverse,
    inverse,
    log6_jlog6,
    relative_pose,
    skew,
)
from pinocal.observations.base import (
    AXES,
    NoiseBlocks,
    Nuisance,
    ObservationKind,
    frame_correction,
    local_noise_map,
    local_noise_maps,
    pose_noise_block,
)
from pinocal.observations.measurements import Measurements
from pinocal.observations.words import WORDS, Words

FORMULATIONS = ("adjacent", "all-pairs", "plate")


def pairs(n: int, formulation: str) -> list[tuple[int, int]]:
    """Index pairs (k, l) compared by a relative formulation over n configurations."""
    if formulation == "adjacent":
        return [(k, k + 1) for k in range(n - 1)]
    return [(k, l) for k in range(n) for l in range(k + 1, n)]


def relative_measurements(
    measurements: Measurements, index: list[tuple[int, int]]
) -> list[pin.SE3]:
    """Measured relative camera motions tMc_k tMc_l^-1 for each pair."""
    return [measurements.pose(k) * measurements.pose(l).inverse() for k, l in index]


def relative_residuals(
    poses: Sequence[pin.SE3], measured: list[pin.SE3], index: list[tuple[int, int]]
) -> np.ndarray:
    """Errors log6(dT^-1 dT^meas) of each pair, shape (len(index), 6)."""
    return np.array(
        [
            pin.log6(poses[k].actInv(poses[l]).actInv(M)).vector
            for (k, l), M in zip(index, measured, strict=True)
        ]
    )


def relative_jacobian(
    poses: list[pin.SE3],
    jacobians: np.ndarray,
    measured: list[pin.SE3],
    index: list[tuple[int, int]],
) -> np.ndarray:
    """d residual / dp of each pair, shape (len(index), 6, n)."""
    out = np.empty((len(index), 6, jacobians.shape[2]))
    for i, ((k, l), M) in enumerate(zip(index, measured, strict=True)):
        dT = poses[k].actInv(poses[l])
        E = M.actInv(dT)
        out[i] = -pin.Jlog6(E) @ (jacobians[l] - dT.toActionMatrixInverse() @ jacobians[k])
    return out


def plate_residuals(poses: list[pin.SE3], measurements: Measurements, oMc: pin.SE3) -> np.ndarray:
    """Absolute errors log6(tMc^-1 oMt^-1 oMc), shape (N, 6)."""
    return np.array(
        [pin.log6(measurements.pose(k).actInv(T.actInv(oMc))).vector for k, T in enumerate(poses)]
    )


def plate_jacobian(
    poses: list[pin.SE3], jacobians: np.ndarray, measurements: Measurements, oMc: pin.SE3
) -> tuple[np.ndarray, np.ndarray]:
    """d residual / dp, shape (N, 6, n), and d residual / dxi of the plate, shape (N, 6, 6)."""
    dp = np.empty_like(jacobians)
    dxi = np.empty((len(poses), 6, 6))
    for k, T in enumerate(poses):
        tMc_model = T.actInv(oMc)
        Jlog = pin.Jlog6(measurements.pose(k).actInv(tMc_model))
        dp[k] = -Jlog @ tMc_model.toActionMatrixInverse() @ jacobians[k]
        dxi[k] = Jlog
    return dp, dxi


def initial_plate_pose(poses: Sequence[pin.SE3], measurements: Measurements) -> pin.SE3:
    """The plate pose seen from the first configuration: oMt_0 tMc_0."""
    return poses[0] * measurements.pose(0)


def stacked_plate(
    poses: PoseStack, jacobians: np.ndarray | None, tMc: np.ndarray, oMc: pin.SE3
) -> tuple[np.ndarray, ...]:
    """:func:`plate_residuals` and (if ``jacobians`` is given) :func:`plate_jacobian`, stacked.

    Args:
        poses: Camera poses oMt, N of them.
        jacobians: Their LOCAL Jacobians, (N, 6, n), or None for the errors only.
        tMc: Measured plate poses, (N, 4, 4) [m].
        oMc: The plate pose.
    """
    R, p = act_inv(poses.rotations, poses.translations, oMc.rotation, oMc.translation)
    RE, pE = act_inv(tMc[:, :3, :3], tMc[:, :3, 3], R, p)
    if jacobians is None:
        return log6_jlog6(RE, pE, jacobian=False)
    e, Jlog = log6_jlog6(RE, pE)
    return e, -(Jlog @ action_inverse(R, p)) @ jacobians, Jlog


def stacked_relative(
    poses: PoseStack, jacobians: np.ndarray | None, measured: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, ...]:
    """:func:`relative_residuals` and (if ``jacobians`` is given) :func:`relative_jacobian`.

    Args:
        poses: Camera poses oMt, N of them.
        jacobians: Their LOCAL Jacobians, (N, 6, n), or None for the errors only.
        measured: Measured relative motions of the pairs, (P, 4, 4) [m].
        index: The pairs (k, l), (P, 2) int.
    """
    k, l = index[:, 0], index[:, 1]
    Rs, ps = poses.rotations, poses.translations
    RdT, pdT = act_inv(Rs[k], ps[k], Rs[l], ps[l])  # dT = oMt_k^-1 oMt_l
    RM, pM = measured[:, :3, :3], measured[:, :3, 3]
    (e,) = log6_jlog6(*act_inv(RdT, pdT, RM, pM), jacobian=False)
    if jacobians is None:
        return (e,)
    _, Jlog = log6_jlog6(*act_inv(RM, pM, RdT, pdT))
    return e, -Jlog @ (jacobians[l] - action_inverse(RdT, pdT) @ jacobians[k])


def check_formulation(formulation: str) -> str:
    """Return ``formulation`` if it is one of :data:`FORMULATIONS`."""
    if formulation not in FORMULATIONS:
        raise InvalidName("formulation", formulation, FORMULATIONS)
    return formulation


def action_matrix(T: np.ndarray) -> np.ndarray:
    """``toActionMatrix`` of a stack (N, 4, 4): [[R, [p]x R], [0, R]], shape (N, 6, 6)."""
    R, p = T[:, :3, :3], T[:, :3, 3]
    out = np.zeros((len(T), 6, 6))
    out[:, :3, :3] = out[:, 3:, 3:] = R
    out[:, :3, 3:] = skew(p) @ R
    return out


def _act_inv(T: np.ndarray, oMc: pin.SE3) -> np.ndarray:
    """``T_k^-1 oMc`` of each pose of T (N, 4, 4), as ``pin.SE3.actInv`` computes it: the same
    products summed in the same order (bit for bit), on the stack instead of N SE3 objects."""
    R, d = T[:, :3, :3], oMc.translation - T[:, :3, 3]
    Rc = oMc.rotation
    out = np.zeros_like(T)
    out[:, 3, 3] = 1.0
    for i in range(3):  # R^T Rc and R^T (t_c - t), each element as Eigen sums it
        for j in range(3):
            out[:, i, j] = R[:, 0, i] * Rc[0, j] + R[:, 1, i] * Rc[1, j] + R[:, 2, i] * Rc[2, j]
        out[:, i, 3] = R[:, 0, i] * d[:, 0] + R[:, 1, i] * d[:, 1] + R[:, 2, i] * d[:, 2]
    return out


@dataclass(frozen=True)
class TargetInCamera(ObservationKind):
    """Target poses ``tMc`` seen by a camera on the arm (CSV ``x y z qx qy qz qw``).

    Attributes:
        measurements: The measured target poses.
        formulation: ``plate`` (absolute, target pose estimated), ``adjacent`` or ``all-pairs``
            (relative poses of pairs: the target pose cancels).
        engine: Compiled or numpy errors (:mod:`pinocal.model.engine`; the same values).
    """

    name: ClassVar[str] = "target-in-camera"
    words: ClassVar[Words] = WORDS["target-in-camera"]
    dim: ClassVar[int] = 6
    angular: ClassVar[tuple[bool, ...]] = (False,) * 3 + (True,) * 3
    measurements: Measurements
    formulation: str = "plate"
    engine: str = "auto"
    _pairs: list[tuple[int, int]] = field(init=False, repr=False, compare=False)
    _measured: list[pin.SE3] = field(init=False, repr=False, compare=False)
    _stacked: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)
    _inverses: np.ndarray = field(init=False, repr=False, compare=False)

    @classmethod
    def from_measurements(
        cls, measurements: Measurements, formulation: str = "plate", engine: str = "auto"
    ) -> TargetInCamera:
        return cls(measurements, formulation, engine)

    def __post_init__(self) -> None:
        check_formulation(self.formulation)
        check_engine(self.engine)
        index = [] if self.formulation == "plate" else pairs(len(self), self.formulation)
        measured = relative_measurements(self.measurements, index)
        object.__setattr__(self, "_pairs", index)
        object.__setattr__(self, "_measured", measured)
        stacked = (  # the pairs and their measured motions as arrays, for the stacked path
            np.array(index, dtype=int).reshape(-1, 2),
            np.array([M.homogeneous for M in measured]).reshape(-1, 4, 4),
        )
        object.__setattr__(self, "_stacked", stacked)
        object.__setattr__(self, "_inverses", inverse(self.measurements.tMc))  # cMt, compiled path

    @property
    def nuisance_names(self) -> tuple[str, ...]:
        return tuple(f"plate.{c}" for c in AXES) if self.formulation == "plate" else ()

    def reference(self, poses: Sequence[pin.SE3]) -> Nuisance:
        if self.formulation != "plate":
            return Nuisance(None)
        return Nuisance(initial_plate_pose(poses, self.measurements))  # the first pose only

    def nuisance(self, xi: npt.ArrayLike, reference: Nuisance) -> Nuisance:
        if reference.frame is None:
            return reference
        return Nuisance(frame_correction(reference.frame, np.asarray(xi, dtype=float)))

    def errors(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        stack = PoseStack.of(poses)
        index, measured = self._stacked
        if self.formulation == "plate":
            assert nuisance.frame is not None  # the plate formulation estimates the target
            frame = nuisance.frame.homogeneous
            fast = absolute_pose(stack.homogeneous, frame, self._inverses, True, engine=self.engine)
            if fast is not None:
                return fast[0]
            return stacked_plate(stack, None, self.measurements.tMc, nuisance.frame)[0]
        fast = relative_pose(stack.homogeneous, index, measured, engine=self.engine)
        return fast[0] if fast is not None else stacked_relative(stack, None, measured, index)[0]

    def linearise(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        stack = PoseStack.of(poses)
        xi = np.asarray(xi, dtype=float)
        if self.formulation != "plate":
            index, measured = self._stacked
            found = relative_pose(stack.homogeneous, index, measured, jacobians, self.engine)
            e, D = found or stacked_relative(stack, jacobians, measured, index)
            return e, D, np.zeros((len(e), 6, 0))
        oMc = self.nuisance(xi, reference).frame
        assert oMc is not None  # the plate formulation estimates the target
        Jx = pin.Jexp6(xi)
        T = stack.homogeneous
        fast = absolute_pose(T, oMc.homogeneous, self._inverses, True, jacobians, Jx, self.engine)
        if fast is not None:
            return fast[0], fast[1], fast[2]
        e, dp, dxi = stacked_plate(stack, jacobians, self.measurements.tMc, oMc)
        return e, dp, dxi @ Jx

    def _errors_loop(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """:meth:`errors`, one configuration at a time (the reference)."""
        if self.formulation == "plate":
            return plate_residuals(list(poses), self.measurements, nuisance.frame)
        return relative_residuals(list(poses), self._measured, self._pairs)

    def _linearise_loop(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`linearise`, one configuration at a time (the reference)."""
        poses = list(poses)
        if self.formulation != "plate":
            e = relative_residuals(poses, self._measured, self._pairs)
            D = relative_jacobian(poses, jacobians, self._measured, self._pairs)
            return e, D, np.zeros((len(e), 6, 0))
        oMc = self.nuisance(xi, reference).frame
        e = plate_residuals(poses, self.measurements, oMc)
        dp, dxi = plate_jacobian(poses, jacobians, self.measurements, oMc)
        return e, dp, dxi @ pin.Jexp6(np.asarray(xi, dtype=float))

    def measure(
        self, qs: np.ndarray | None, poses: Sequence[pin.SE3], nuisance: Nuisance
    ) -> Measurements:
        oMc = nuisance.frame if nuisance.frame is not None else pin.SE3.Identity()
        tMc = _act_inv(PoseStack.of(poses).homogeneous, oMc)  # each T.actInv(oMc)
        qs = self.qs if qs is None else np.asarray(qs, dtype=float)
        return Measurements(qs, tMc, np.ones(len(tMc), dtype=int), self.measurements.joint_names)

    def noise_jacobian(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        return self.noise_blocks(poses, nuisance).dense()

    def noise_blocks(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        """The blocks on stacked arrays (:meth:`noise_blocks_loop` is the reference)."""
        T, M = PoseStack.of(poses).homogeneous, self.measurements.tMc
        maps = local_noise_maps(M)
        if self.formulation == "plate":
            assert nuisance.frame is not None  # the plate formulation estimates the target
            E = inverse(M) @ inverse(T) @ nuisance.frame.homogeneous  # M^-1 T^-1 oMc
            R, p = E[:, :3, :3], E[:, :3, 3]
            J = log6_jlog6(R, p)[1]
            blocks = -J @ action_inverse(R, p) @ maps
            return NoiseBlocks(blocks[:, None], np.arange(len(M))[:, None], len(M))
        k, l = np.array(self._pairs, dtype=int).reshape(-1, 2).T
        Ml = M[l]
        E = inverse(inverse(T[k]) @ T[l]) @ M[k] @ inverse(Ml)  # dT^-1 M_k M_l^-1
        Jl = log6_jlog6(E[:, :3, :3], E[:, :3, 3])[1] @ action_matrix(Ml)
        blocks = np.stack([Jl @ maps[k], -Jl @ maps[l]], axis=1)
        return NoiseBlocks(blocks, np.stack([k, l], axis=1), len(M))

    def noise_blocks_loop(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        """:meth:`noise_blocks`, one configuration at a time with Pinocchio (the reference)."""
        meas, N = self.measurements, len(self)
        if self.formulation == "plate":
            blocks = np.empty((N, 1, 6, 6))
            for k, T in enumerate(poses):
                M = meas.pose(k)
                blocks[k, 0] = pose_noise_block(M.actInv(T.actInv(nuisance.frame)), M)
            return NoiseBlocks(blocks, np.arange(N)[:, None], N)
        maps = [local_noise_map(meas.pose(k)) for k in range(N)]
        blocks = np.empty((len(self._pairs), 2, 6, 6))
        for i, (k, l) in enumerate(self._pairs):
            M = meas.pose(k) * meas.pose(l).inverse()
            dT = poses[k].actInv(poses[l])
            Jl = pin.Jlog6(dT.actInv(M)) @ meas.pose(l).toActionMatrix()
            blocks[i, 0], blocks[i, 1] = Jl @ maps[k], -Jl @ maps[l]
        return NoiseBlocks(blocks, np.array(self._pairs, dtype=int).reshape(-1, 2), N)

    def noise_variances(self, sigma_position: float, sigma_angle: float) -> np.ndarray:
        diag = np.array([sigma_position] * 3 + [sigma_angle] * 3) ** 2
        reps = np.asarray(self.measurements.repetitions)
        return (diag[None, :] / reps[:, None]).ravel()  # each pose's six, in order

    def subset(self, index: npt.ArrayLike) -> TargetInCamera:
        return TargetInCamera(self.measurements.subset(index), self.formulation, self.engine)

    def row_configurations(self) -> np.ndarray:
        if self.formulation == "plate":
            return np.arange(len(self))
        return np.array([k for k, _ in self._pairs], dtype=int)
