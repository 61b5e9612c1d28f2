"""The relative-pose calibration of the space arm identifies 22 parameters, not the paper's 23."""

import pytest

from pinocal.fit.identifiability import analyse
from pinocal.fit.problem import Problem


@pytest.mark.parametrize("formulation", ["adjacent", "all-pairs", "plate"])
def test_space_arm_drops_theta1_and_d1(scenario, noise_free, formulation):
    ident = analyse(Problem(scenario.error_model, noise_free, formulation))
    assert ident.dropped == ("theta1", "d1")
    assert ident.rank == 22 and len(ident.identified) == 22
    assert all("no effect" in ident.reasons[name] for name in ident.dropped)
    assert "d1" in ident.summary()


def test_two_configurations_identify_less(scenario, noise_free):
    ident = analyse(Problem(scenario.error_model, noise_free.subset([0, 1, 2]), "adjacent"))
    assert ident.rank <= 12  # two relative poses carry 12 equations
