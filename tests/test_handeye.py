"""The hand-eye start's closed form (numpy) against OpenCV's Shah solver on the same equations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinocal.exceptions import NotIdentifiable
from pinocal.observations.handeye import _orthonormal, solve_hand_eye


def _opencv(A: list[pin.SE3], B: list[pin.SE3]) -> tuple[pin.SE3, pin.SE3]:
    """X and Z as the hand-eye start computed them before (OpenCV, Shah's method)."""
    cv2 = pytest.importorskip("cv2")
    R_x, t_x, R_z, t_z = cv2.calibrateRobotWorldHandEye(
        [T.rotation for T in B],
        [T.translation.reshape(3, 1) for T in B],
        [T.rotation for T in A],
        [T.translation.reshape(3, 1) for T in A],
        method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    )
    X = pin.SE3(_orthonormal(R_x), np.ravel(t_x)).inverse()
    return X, pin.SE3(_orthonormal(R_z), np.ravel(t_z)).inverse()


def _equations(rng: np.random.Generator, n: int, noise: float):
    """Random X, Z, and n pairs (A_k, B_k) of A_k X = Z B_k, B_k perturbed by ``noise`` [m, rad]."""
    X, Z = pin.exp6(pin.Motion(rng.normal(0, 1, 6))), pin.exp6(pin.Motion(rng.normal(0, 1, 6)))
    A = [pin.exp6(pin.Motion(rng.normal(0, 1, 6))) for _ in range(n)]
    B = [Z.inverse() * a * X * pin.exp6(pin.Motion(rng.normal(0, noise, 6))) for a in A]
    return X, Z, A, B


@pytest.mark.parametrize("seed", range(6))
def test_hand_eye_equals_opencv_shah(seed):
    rng = np.random.default_rng(seed)
    _, _, A, B = _equations(rng, 3 + 7 * seed, 1e-2)
    X, Z = solve_hand_eye(A, B)
    X_cv, Z_cv = _opencv(A, B)
    assert np.abs(X.homogeneous - X_cv.homogeneous).max() < 1e-9
    assert np.abs(Z.homogeneous - Z_cv.homogeneous).max() < 1e-9


def test_hand_eye_recovers_noise_free_x_and_z():
    X_true, Z_true, A, B = _equations(np.random.default_rng(7), 10, 0.0)
    X, Z = solve_hand_eye(A, B)
    assert np.abs(X.homogeneous - X_true.homogeneous).max() < 1e-9
    assert np.abs(Z.homogeneous - Z_true.homogeneous).max() < 1e-9


def test_hand_eye_refuses_fewer_than_three_configurations():
    _, _, A, B = _equations(np.random.default_rng(1), 2, 0.0)
    with pytest.raises(NotIdentifiable, match="at least 3 configurations"):
        solve_hand_eye(A, B)


def test_calibrate_of_a_pose_kind_does_not_import_opencv(tmp_path):
    import subprocess
    import sys

    data, out = tmp_path / "data.csv", tmp_path / "cal"
    code = (
        "import sys\nfrom pinocal.cli import main\n"
        f"main(['simulate', '--robot', 'ur5', '--n-poses', '12', '--out', {str(data)!r}, '-q'])\n"
        f"main(['calibrate', '--robot', 'ur5', '--data', {str(data)!r}, '--out', {str(out)!r},"
        " '--error-model', 'generic', '--no-report', '-q'])\n"
        "print('cv2' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert (out / "calibration.json").exists()
    assert done.stdout.split()[-1] == "False"
