"""``pinocal demo`` writes the paper's tables, results.json and figures."""

import json

from pinocal.cli import main


def test_demo_writes_results(demo_folder):
    out = demo_folder  # `pinocal demo --seed 5 --quiet`, run once a session (conftest.py)
    results = json.loads((out / "results.json").read_text())
    assert results["robot"] == "space_arm"
    case1, case2 = results["cases"]
    assert (case1["n_calibration"], case2["n_calibration"]) == (16, 40)
    assert case2["unidentifiable"] == ["theta1", "d1"] and len(case2["identified"]) == 22
    for solver in ("pso", "lm"):
        s = case2["solvers"][solver]
        assert {"time_s", "nfev", "cost_history", "parameters", "reference"} <= set(s)
        for label in ("nominal", "identified"):
            for view in ("absolute", "aligned", "relative"):
                assert set(s["reference"][label][view]) == {
                    "position_max_mm",
                    "position_rms_mm",
                    "position_mean_mm",
                    "orientation_max_mrad",
                    "orientation_rms_mrad",
                    "orientation_mean_mrad",
                }
    lm = case2["solvers"]["lm"]["reference"]
    assert (
        lm["identified"]["aligned"]["position_rms_mm"] < lm["nominal"]["aligned"]["position_rms_mm"]
    )
    units = results["units"]
    assert set(units["parameters"]) == set(case2["solvers"]["lm"]["parameters"])
    assert units["parameters"]["theta1"] == "rad" and units["parameters"]["d1"] == "m"
    assert {"cost", "k_w", "configurations", "plate_pose"} <= set(units)
    # Compiling the PSO's kernels is its warm-up, not case 1's solving time (it was 100x case
    # 2's); 0.5 s of slack for a loaded machine, compiling takes seconds.
    pso1, pso2 = (c["solvers"]["pso"] for c in (case1, case2))
    assert pso1["warm_up_s"] > 0 and pso2["warm_up_s"] > 0
    assert pso1["time_s"] < 2 * pso2["time_s"] + 0.5
    for png in ("convergence.png", "calibration_errors.png", "reference_errors.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_demo_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["demo", "--out", str(out), "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine"
