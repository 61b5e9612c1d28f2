"""The ``tool-in-tracker`` kind: a fixed tracker reports the pose of the measured frame, ``wMf``.

Motion-capture rigid bodies, laser-tracker 6-DOF probes and a camera fixed in the cell that looks at
a target on the flange (eye-to-hand) all report the measured frame f in a fixed tracker frame w.
The tracker pose in the base ``oMw`` is the nuisance. The error of configuration k is

    e_k = log6(wMf_k^-1 · oMw^-1 · oMf(q_k)),

whose linear part is the position error in the measured frame's axes (for small errors, the
tracker-frame position error rotated: the same norm) and whose angular part is the orientation
error, so it is whitened by the tracker's own (x, y, z, roll, pitch, yaw) noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.engine import check_engine
from pinocal.model.kinematics import PoseStack
from pinocal.model.lie import absolute_pose, act_inv, action_inverse, inverse, log6_jlog6
from pinocal.observations.base import (
    AXES,
    NoiseBlocks,
    Nuisance,
    ObservationKind,
    absolute_only,
    frame_correction,
    pose_noise_block,
)
from pinocal.observations.measurements import Measurements
from pinocal.observations.words import WORDS, Words


@dataclass(frozen=True)
class ToolInTracker(ObservationKind):
    """Measured-frame poses ``wMf`` in a fixed tracker frame (CSV ``x y z qx qy qz qw``).

    Attributes:
        measurements: The measured poses (``Measurements.tMc`` holds wMf here).
        engine: Compiled or numpy errors (:mod:`pinocal.model.engine`; the same values).
    """

    name: ClassVar[str] = "tool-in-tracker"
    words: ClassVar[Words] = WORDS["tool-in-tracker"]
    dim: ClassVar[int] = 6
    angular: ClassVar[tuple[bool, ...]] = (False,) * 3 + (True,) * 3
    measurements: Measurements
    engine: str = "auto"
    _inverses: np.ndarray = field(init=False, repr=False, compare=False)

    @classmethod
    def from_measurements(
        cls, measurements: Measurements, formulation: str = "plate", engine: str = "auto"
    ) -> ToolInTracker:
        absolute_only(cls.name, formulation)
        return cls(measurements, engine)

    @property
    def nuisance_names(self) -> tuple[str, ...]:
        return tuple(f"tracker.{c}" for c in AXES)

    def reference(self, poses: Sequence[pin.SE3]) -> Nuisance:
        return Nuisance(poses[0] * self.measurements.pose(0).inverse())

    def nuisance(self, xi: npt.ArrayLike, reference: Nuisance) -> Nuisance:
        return Nuisance(frame_correction(reference.frame, np.asarray(xi, dtype=float)))

    def __post_init__(self) -> None:
        check_engine(self.engine)
        inverses = inverse(self.measurements.tMc)  # fMw, for the compiled path
        object.__setattr__(self, "_inverses", inverses)

    def errors(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        stack, oMw = PoseStack.of(poses), nuisance.frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        T = stack.homogeneous
        fast = absolute_pose(T, oMw.homogeneous, self._inverses, False, engine=self.engine)
        return fast[0] if fast is not None else self._stacked(stack, None, nuisance.frame)[0]

    def linearise(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xi = np.asarray(xi, dtype=float)
        oMw = self.nuisance(xi, reference).frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        stack, Jx = PoseStack.of(poses), pin.Jexp6(xi)
        T = stack.homogeneous
        fast = absolute_pose(T, oMw.homogeneous, self._inverses, False, jacobians, Jx, self.engine)
        if fast is not None:
            return fast[0], fast[1], fast[2]
        e, dp, dw = self._stacked(stack, jacobians, oMw)
        return e, dp, dw @ Jx

    def _stacked(
        self, poses: PoseStack, jacobians: np.ndarray | None, oMw: pin.SE3
    ) -> tuple[np.ndarray, ...]:
        """Errors and (if ``jacobians`` is given) d e / dp, d e / d(tracker twist), stacked."""
        R, p = act_inv(oMw.rotation, oMw.translation, poses.rotations, poses.translations)
        wMf = self.measurements.tMc
        RE, pE = act_inv(wMf[:, :3, :3], wMf[:, :3, 3], R, p)
        if jacobians is None:
            return log6_jlog6(RE, pE, jacobian=False)
        e, Jlog = log6_jlog6(RE, pE)
        return e, Jlog @ jacobians, -Jlog @ action_inverse(R, p)

    def _errors_loop(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        """:meth:`errors`, one configuration at a time (the reference)."""
        oMw = nuisance.frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        return np.array(
            [
                pin.log6(self.measurements.pose(k).actInv(oMw.actInv(T))).vector
                for k, T in enumerate(poses)
            ]
        )

    def _linearise_loop(
        self, poses: Sequence[pin.SE3], jacobians: np.ndarray, xi: np.ndarray, reference: Nuisance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`linearise`, one configuration at a time (the reference)."""
        xi = np.asarray(xi, dtype=float)
        oMw = self.nuisance(xi, reference).frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        N = len(poses)
        e, dp, dw = np.empty((N, 6)), np.empty_like(jacobians), np.empty((N, 6, 6))
        for k, T in enumerate(poses):
            X = oMw.actInv(T)  # wMf of the model
            E = self.measurements.pose(k).actInv(X)
            Jlog = pin.Jlog6(E)
            e[k] = pin.log6(E).vector
            dp[k] = Jlog @ jacobians[k]
            dw[k] = -Jlog @ X.toActionMatrixInverse()
        return e, dp, dw @ pin.Jexp6(xi)

    def measure(
        self, qs: np.ndarray | None, poses: Sequence[pin.SE3], nuisance: Nuisance
    ) -> Measurements:
        oMw = nuisance.frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        wMf = np.array([oMw.actInv(T).homogeneous for T in poses])
        qs = self.qs if qs is None else np.asarray(qs, dtype=float)
        return Measurements(qs, wMf, np.ones(len(wMf), dtype=int), self.measurements.joint_names)

    def noise_jacobian(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> np.ndarray:
        return self.noise_blocks(poses, nuisance).dense()

    def noise_blocks(self, poses: Sequence[pin.SE3], nuisance: Nuisance) -> NoiseBlocks:
        oMw = nuisance.frame
        assert oMw is not None  # the absolute formulation estimates the fixed frame
        N = len(self)
        blocks = np.empty((N, 1, 6, 6))
        for k, T in enumerate(poses):
            M = self.measurements.pose(k)
            blocks[k, 0] = pose_noise_block(M.actInv(oMw.actInv(T)), M)
        return NoiseBlocks(blocks, np.arange(N)[:, None], N)

    def noise_variances(self, sigma_position: float, sigma_angle: float) -> np.ndarray:
        diag = np.array([sigma_position] * 3 + [sigma_angle] * 3) ** 2
        reps = np.asarray(self.measurements.repetitions)
        return (diag[None, :] / reps[:, None]).ravel()  # each pose's six, in order

    def subset(self, index: npt.ArrayLike) -> ToolInTracker:
        return ToolInTracker(self.measurements.subset(index), self.engine)
