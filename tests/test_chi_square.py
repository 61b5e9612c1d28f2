"""The chi-square survival function equals scipy's (chdtrc) without importing it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pinocal.fit.chi_square import survival


@pytest.mark.parametrize("dof", [1, 2, 3, 7, 40, 234, 5000, 54_000, 1_000_000])
def test_survival_equals_scipy(dof):
    special = pytest.importorskip("scipy.special")
    sd = math.sqrt(2 * dof)
    for x in [1e-3 * dof, 0.5 * dof, dof - 2 * sd, dof, dof + sd, dof + 5 * sd, 3.0 * dof]:
        if x <= 0:
            continue
        want = float(special.chdtrc(dof, x))
        assert survival(dof, x) == pytest.approx(want, rel=1e-8, abs=1e-12)


def test_survival_limits_and_refusal():
    assert survival(3, 0.0) == 1.0 and survival(3, math.inf) == 0.0
    assert math.isnan(survival(3, math.nan))
    assert survival(2, 2.0) == pytest.approx(np.exp(-1.0), rel=1e-14)  # dof 2: exp(-x / 2)
    with pytest.raises(ValueError, match="degrees of freedom"):
        survival(0, 1.0)
