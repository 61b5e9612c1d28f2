"""pinocal.fit.lapack: scipy's pivoted QR and Cholesky solve, bit for bit, without scipy.linalg's
~0.25 s import (a calibration does not load it)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg
import scipy.linalg.lapack

from pinocal.fit.lapack import cholesky_solve, pivoted_qr


def _matrices():
    rng = np.random.default_rng(11)
    tall = rng.normal(size=(240, 30))
    tied = np.hstack([tall[:, :5], tall[:, :5]])  # equal columns: the pivots tie exactly
    deficient = tall[:, :8] @ rng.normal(size=(8, 20))  # rank 8 of 20
    scaled = tall * np.logspace(-6, 3, 30)
    wide = rng.normal(size=(6, 40))
    fortran = np.asfortranarray(rng.normal(size=(300, 140)))  # the blocked code path
    return [tall, tied, deficient, scaled, wide, fortran, tall[:, :1], tall[::2, ::3]]


@pytest.mark.parametrize("a", _matrices(), ids=lambda a: "x".join(map(str, a.shape)))
def test_pivoted_qr_is_scipys(a):
    before = a.copy()
    R, perm = pivoted_qr(a)
    _, R_scipy, perm_scipy = scipy.linalg.qr(a, mode="economic", pivoting=True)
    assert np.array_equal(R, R_scipy) and np.array_equal(perm, perm_scipy)
    assert perm.dtype == perm_scipy.dtype and R.shape == R_scipy.shape
    assert np.array_equal(a, before)  # the caller's array is left as it was


def test_pivoted_qr_refuses_what_scipy_refuses():
    with pytest.raises(ValueError, match="infs or NaNs"):
        pivoted_qr(np.array([[1.0, np.nan], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="2-D"):
        pivoted_qr(np.ones(3))
    R, perm = pivoted_qr(np.empty((5, 0)))
    assert R.shape == (0, 0) and perm.shape == (0,)


def test_cholesky_solve_is_dposv():
    rng = np.random.default_rng(2)
    M = rng.normal(size=(30, 12))
    A, b = M.T @ M, rng.normal(size=12)
    x, info = cholesky_solve(A, b)
    _, want, want_info = scipy.linalg.lapack.dposv(A, b, lower=True)
    assert info == want_info == 0 and np.array_equal(x, want)
    assert cholesky_solve(-A, b)[1] > 0  # not positive definite: said, not raised


def test_a_calibration_does_not_import_scipy_linalg(tmp_path):
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from pinocal.fit.lapack import cholesky_solve, pivoted_qr\n"
        "pivoted_qr(np.eye(3)); cholesky_solve(np.eye(2), np.ones(2))\n"
        "from pinocal.cli import main\n"
        f"assert main(['simulate', '--robot', 'ur5', '--n-poses', '12', '--seed', '1', "
        f"'--out', {str(tmp_path / 'd.csv')!r}, '-q']) == 0\n"
        f"assert main(['calibrate', '--robot', 'ur5', '--data', {str(tmp_path / 'd.csv')!r}, "
        f"'--out', {str(tmp_path / 'cal')!r}, '-q']) == 0\n"
        "print(sorted(m for m in sys.modules if m.startswith('scipy.linalg')))\n"
        "import scipy.linalg\n"  # and scipy.linalg imports as usual after it, sharing it
        "assert scipy.linalg.lapack._flapack is sys.modules['scipy.linalg._flapack']\n"
    )
    found = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    assert found.stdout.strip() == "['scipy.linalg._flapack']", found.stdout  # the wrappers alone
