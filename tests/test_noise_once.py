"""Issue 27.3: one ``calibrate`` of data without repetitions estimates the noise once."""

from __future__ import annotations

import json

from pinocal.cli import main
from pinocal.workflows import noise_estimate, pipeline


def test_calibrate_estimates_the_noise_once(tmp_path, monkeypatch):
    data = tmp_path / "one.csv"
    argv = ["simulate", "--robot", "ur5", "--n-poses", "30", "--repetitions", "1"]
    assert main([*argv, "--seed", "3", "--out", str(data), "-q"]) == 0
    calls = []
    original = noise_estimate.fit_noise

    def counted(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(noise_estimate, "fit_noise", counted)
    monkeypatch.setattr(pipeline, "fit_noise", counted)
    out = tmp_path / "cal"
    assert main(["calibrate", "--robot", "ur5", "--data", str(data), "--out", str(out), "-q"]) == 0
    assert len(calls) == 1
    noise = json.loads((out / "calibration.json").read_text())["noise"]
    assert noise["source"] == "estimated"
    assert 0.5 < noise["sigma_position_mm"] < 1.2  # simulated at 0.8 mm
