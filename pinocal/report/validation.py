"""Accuracy of a model at reference configurations, in the three views of SPEC section 3.

- ``absolute``: camera pose in the base, unidentifiable parameters left at nominal;
- ``aligned``: the same with the unidentifiable parameters (the gauge) taken from the truth: the
  model is compared with the truth expressed in its identifiable parameters
  (:func:`equivalent_truth`); for the D-H model (dropped theta1, d1, a pure base motion) this is
  exactly "theta1 and d1 from the truth";
- ``relative``: relative pose between every pair of reference configurations (needs no gauge).

Position error is |p_true - p_model| [mm]; orientation error |log3(R_true^T R_model)| [mrad].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from pinocal.model.error_models.base import ErrorModel
from pinocal.model.kinematics import Kinematics

VIEWS = ("absolute", "aligned", "relative")


@dataclass(frozen=True)
class ErrorStats:
    """Max / RMS / mean of position [mm] and orientation [mrad] errors."""

    position_max_mm: float
    position_rms_mm: float
    position_mean_mm: float
    orientation_max_mrad: float
    orientation_rms_mrad: float
    orientation_mean_mrad: float

    @classmethod
    def of(cls, position: npt.ArrayLike, orientation: npt.ArrayLike) -> ErrorStats:
        """Statistics of errors given in [m] and [rad]."""
        mm, mrad = np.asarray(position) * 1e3, np.asarray(orientation) * 1e3
        return cls(
            float(mm.max()),
            _rms(mm),
            float(mm.mean()),
            float(mrad.max()),
            _rms(mrad),
            float(mrad.mean()),
        )

    def as_dict(self) -> dict[str, float]:
        """The six figures keyed by name."""
        return asdict(self)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


def pose_errors(true: Sequence[pin.SE3], model: Sequence[pin.SE3]) -> tuple[np.ndarray, np.ndarray]:
    """Per-pose position [m] and orientation [rad] errors, shapes (N,), (N,)."""
    position = np.array(
        [np.linalg.norm(a.translation - b.translation) for a, b in zip(true, model, strict=True)]
    )
    orientation = np.array(
        [
            np.linalg.norm(pin.log3(a.rotation.T @ b.rotation))
            for a, b in zip(true, model, strict=True)
        ]
    )
    return position, orientation


def relative_poses(poses: Sequence[pin.SE3]) -> list[pin.SE3]:
    """oMt_k^-1 oMt_l for every pair k < l."""
    return [poses[k].actInv(poses[l]) for k in range(len(poses)) for l in range(k + 1, len(poses))]


def view_errors(
    error_model: ErrorModel,
    p_true: npt.ArrayLike,
    p_model: npt.ArrayLike,
    qs: npt.ArrayLike,
    free: tuple[int, ...],
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-pose (position [m], orientation [rad]) errors in each view."""
    return models_view_errors(error_model, p_true, {"model": p_model}, qs, free)["model"]


def models_view_errors(
    error_model: ErrorModel,
    p_true: npt.ArrayLike,
    models: Mapping[str, npt.ArrayLike],
    qs: npt.ArrayLike,
    free: tuple[int, ...],
    equivalent: npt.ArrayLike | None = None,
) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """:func:`view_errors` of several parameter vectors {label: p}, the truth computed once
    (``equivalent``: the aligned view's truth, if already known; else
    :func:`equivalent_truth` of the pose kinds)."""
    kin = Kinematics(error_model)
    true = kin.poses(p_true, qs)
    true_relative = relative_poses(true)
    if equivalent is None:
        equivalent = equivalent_truth(error_model, p_true, free, qs)
    equivalent = kin.poses(np.asarray(equivalent, dtype=float), qs)
    out = {}
    for label, p_model in models.items():
        model = kin.poses(p_model, qs)
        out[label] = {
            "absolute": pose_errors(true, model),
            "aligned": pose_errors(equivalent, model),
            "relative": pose_errors(true_relative, relative_poses(model)),
        }
    return out


def view_stats(
    error_model: ErrorModel,
    p_true: npt.ArrayLike,
    p_model: npt.ArrayLike,
    qs: npt.ArrayLike,
    free: tuple[int, ...],
) -> dict[str, ErrorStats]:
    """:class:`ErrorStats` of each view."""
    errors = view_errors(error_model, p_true, p_model, qs, free)
    return {view: ErrorStats.of(*errors[view]) for view in VIEWS}


def equivalent_truth(
    error_model: ErrorModel,
    p_true: npt.ArrayLike,
    free: tuple[int, ...],
    qs: npt.ArrayLike,
    observation: str = "target-in-camera",
    points: npt.ArrayLike | None = None,
    true_model: ErrorModel | None = None,
) -> np.ndarray:
    """The truth expressed with only the ``free`` parameters (the others at zero).

    With a generic error model the dropped parameters are not only gauge but also redundant with
    kept ones; this fits the kept ones to noise-free measurements of the truth at ``qs`` (fixed
    frame estimated), which reproduces the truth exactly when the dropped set is structurally
    redundant. For the D-H model (dropped theta1, d1: pure gauge) it returns the true free values.

    Args:
        error_model: The model to express the truth in (a level, for a level's calibration).
        p_true: The true parameters, in ``true_model`` [m, rad].
        free: Indices of the parameters of ``error_model`` to fit.
        qs: Configurations, shape (N, nq).
        observation: What "the same" means: the measured-frame poses (pose kinds and pixels),
            or the marker positions (``point-in-tracker``: its mount is not seen, the marker
            positions absorb it as in the calibration).
        points: Marker positions in the measured frame, (K, 3) [m] (point kind; default a
            0.1 m triangle).
        true_model: The model of ``p_true`` (default ``error_model``).
    """
    from pinocal.fit.problem import Problem
    from pinocal.fit.solvers import calibrate

    qs = np.asarray(qs, dtype=float)
    true_model = error_model if true_model is None else true_model
    if observation == "point-in-tracker":
        from pinocal.observations import Nuisance
        from pinocal.plan.information import exact_measurements

        markers = np.eye(3) * 0.1 if points is None else np.asarray(points, dtype=float)
        nuisance = Nuisance(pin.SE3.Identity(), markers.reshape(-1, 3))
        data = exact_measurements(true_model, observation, qs, nuisance, np.asarray(p_true))
        return calibrate(
            Problem(error_model, data, "plate", free, 1.0, None, observation)
        ).parameters
    from pinocal.observations.measurements import Measurements

    true = Kinematics(true_model).poses(p_true, qs)
    tMc = np.array([T.inverse().homogeneous for T in true])  # plate at the base origin
    data = Measurements(qs, tMc, np.ones(len(qs), dtype=int), error_model.robot.joint_names)
    problem = Problem(error_model, data, "plate", free, 1.0)
    return calibrate(problem, "lm").parameters


def model_errors(
    error_model: ErrorModel, p_reference: npt.ArrayLike, p_model: npt.ArrayLike, qs: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pose (position [m], orientation [rad]) errors of p_model against p_reference."""
    kin = Kinematics(error_model)
    return pose_errors(kin.poses(p_reference, qs), kin.poses(p_model, qs))


def base_aligned_errors(
    true: list[pin.SE3], model: list[pin.SE3]
) -> tuple[np.ndarray, np.ndarray, pin.SE3]:
    """Errors after the best constant base change G (model -> G model), and G.

    Relative-pose and plate calibrations cannot see where the base is: this is the gauge.
    """
    from pinocal.observations.measurements import average_poses

    G = average_poses([T * M.inverse() for T, M in zip(true, model, strict=True)])
    position, orientation = pose_errors(true, [G * M for M in model])
    return position, orientation, G
