"""``pinocal compensate`` (issue 22): joint targets in, compensated commands out."""

from __future__ import annotations

import json
import re

import numpy as np

from pinocal.compliance import compensate, compliance_of, compliance_record
from pinocal.model.error_models import GenericErrorModel, Payload
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import sample_reference_configurations
from pinocal.simulation.compliance import inject_compliance

PAYLOAD = Payload(2.0, (0.03, -0.02, 0.08))


def test_compensate_cli_writes_the_commands_and_keeps_other_columns(tmp_path, capsys):
    from pinocal.cli import main
    from pinocal.plan.planfile import format_plan

    geometric = GenericErrorModel(load_robot("ur10"))
    rng = np.random.default_rng(9)
    truth, p_true = inject_compliance(geometric, geometric.zeros(), rng, 1.0, PAYLOAD)
    calibration = tmp_path / "calibration.json"
    record = {
        "parameters": {},
        "compliance": compliance_record(compliance_of(truth, p_true), truth.robot),
    }
    calibration.write_text(json.dumps(record))
    targets = sample_reference_configurations(truth.robot, 5, rng)
    joints, out = tmp_path / "joints.csv", tmp_path / "compensated.csv"
    joints.write_text(format_plan(truth.robot, targets))
    argv = ["compensate", "--robot", "ur10", "--calibration", str(calibration)]
    argv += ["--in", str(joints), "--out", str(out)]
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert "compensated 5 configurations" in said
    amount = re.search(
        r"largest correction (-?[\d.e-]+) mrad \((-?[\d.e-]+) deg\) \((\w+), row (\d)", said
    )
    assert amount is not None, said
    mrad, deg, joint, row = amount.groups()
    corrections = compensate(truth.robot, compliance_of(truth, p_true), targets) - targets
    j, k = truth.robot.joint_names.index(joint), int(row) - 1
    assert np.abs(corrections).max() == abs(corrections[k, j])
    assert float(mrad) == float(f"{corrections[k, j] * 1e3:.3g}")
    assert float(deg) == float(f"{np.degrees(corrections[k, j]):.3g}")
    lines = out.read_text().splitlines()
    assert lines[0].split(",") == ["pose", *truth.robot.joint_names]
    assert [line.split(",")[0] for line in lines[1:]] == ["0", "1", "2", "3", "4"]
    commands = np.array([[float(v) for v in line.split(",")[1:]] for line in lines[1:]])
    assert np.abs(truth.deflect(p_true, commands) - targets).max() < 1e-12
    assert main(argv) == 2  # exists: refused without --force
    assert "--force" in capsys.readouterr().err
    assert main([*argv, "--force", "-q"]) == 0
    joints.write_text("pose,shoulder_pan_joint\n0,0.1\n")
    assert main([*argv, "--force"]) == 2
    assert "missing column(s) shoulder_lift_joint" in capsys.readouterr().err
