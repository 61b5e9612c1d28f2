"""Issue 27.3: one ``calibrate`` estimates the noise once, and analyses a problem once."""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from pinocal.cli import main
from pinocal.fit import identifiability
from pinocal.fit.identifiability import analyse, consistent_problem
from pinocal.fit.problem import Problem
from pinocal.model.robot import load_robot
from pinocal.simulation.camera import sample_reference_configurations
from pinocal.workflows import noise_estimate, pipeline
from pinocal.workflows.pipeline import make_error_model, place_plate, simulate_dataset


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


def test_an_equal_problem_is_analysed_once(monkeypatch):
    robot = load_robot("ur5")
    rng = np.random.default_rng(4)
    plate = place_plate(robot, rng)
    noise = pipeline.NoiseModel()
    data = simulate_dataset(
        make_error_model(robot, "generic"), np.zeros(42), plate, 12, 1, noise, rng
    ).measurements()
    calls = []
    original = identifiability._analysed

    def counted(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(identifiability, "_analysed", counted)
    monkeypatch.setattr(identifiability, "_ANALYSED", {})
    # two problems built apart (two models of one level, as two rungs of the ladder build them)
    first, second = (
        consistent_problem(Problem(make_error_model(robot, "generic"), data, "plate"))
        for _ in range(2)
    )
    a, b = analyse(first), analyse(second)
    assert len(calls) == 1
    assert a == dataclasses.replace(b, singular_values=a.singular_values)
    assert np.array_equal(a.singular_values, b.singular_values)
    assert b.reasons  # the structural gauge of the generic model
    a.reasons.clear()  # a caller's change does not reach the next caller
    assert analyse(first).reasons == b.reasons
    other = consistent_problem(Problem(make_error_model(robot, "dh"), data, "plate"))
    analyse(other)
    assert len(calls) == 2
    qs = sample_reference_configurations(robot, 12, rng)
    analyse(consistent_problem(first, qs))  # other configurations: analysed again
    assert len(calls) == 3
