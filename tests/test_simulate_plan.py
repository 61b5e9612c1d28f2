"""``simulate --plan``: measurements at the planned configurations, with the plan's target."""

import json

import numpy as np

from pinocal.cli import main
from pinocal.io import pose_from_record
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import read_measurements
from pinocal.plan.planfile import read_plan


def test_simulate_at_planned_configurations(tmp_path):
    plan = tmp_path / "plan.csv"
    robot = ["--robot", "ur5"]
    assert (
        main(
            [
                "plan",
                *robot,
                "--n-poses",
                "8",
                "--candidates",
                "300",
                "--seed",
                "2",
                "--out",
                str(plan),
            ]
        )
        == 0
    )
    data = tmp_path / "d.csv"
    assert (
        main(
            [
                "simulate",
                *robot,
                "--plan",
                str(plan),
                "--repetitions",
                "2",
                "--seed",
                "3",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    ur5 = load_robot("ur5")
    np.testing.assert_allclose(read_measurements(data, ur5).qs, read_plan(plan, ur5), atol=1e-12)
    planned = json.loads(plan.with_name("plan.json").read_text())["fixed_frame_pose"]
    assert set(planned) == {"xyz", "quat_xyzw"}  # labelled, as in calibration.json
    truth = json.loads(data.with_name("d.truth.json").read_text())["plate_pose"]
    np.testing.assert_allclose(
        pose_from_record(truth).homogeneous, pose_from_record(planned).homogeneous, atol=1e-12
    )
