"""The target kind's synthetic measurements on the pose stack: pinocchio's actInv, bit for bit."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pinocal.model.kinematics import PoseStack
from pinocal.observations.target_in_camera import _act_inv


def test_act_inv_on_the_stack_is_pinocchios_bit_for_bit():
    rng = np.random.default_rng(11)
    poses = [pin.exp6(pin.Motion(rng.normal(0, 2, 6))) for _ in range(500)]
    oMc = pin.exp6(pin.Motion(rng.normal(0, 2, 6)))
    expected = np.array([T.actInv(oMc).homogeneous for T in poses])
    stack = PoseStack(np.array([T.homogeneous for T in poses]))
    assert np.array_equal(_act_inv(stack.homogeneous, oMc), expected)
