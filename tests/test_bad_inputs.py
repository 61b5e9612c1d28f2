"""Every bad input gets its exit code and a one-line message naming what is wrong."""

import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pinocal.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from bad_inputs import CASES, _good, run  # noqa: E402


@pytest.fixture(scope="module")
def good_files(tmp_path_factory):
    """The cases' good data file (good.csv and its truth), simulated once: _good makes it only
    where it is missing, so each case's copy is the file it would have simulated itself."""
    folder = tmp_path_factory.mktemp("good")
    _good(folder)
    return sorted(folder.iterdir())


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input(tmp_path, case, good_files):
    for path in good_files:
        shutil.copy(path, tmp_path / path.name)
    code, text = run(case, tmp_path)
    assert code == case.code, text
    message = text.splitlines()[-1]
    assert message.startswith("pinocal calibrate: ")
    assert __import__("re").search(case.pattern, message), message
    assert not (tmp_path / "out" / "ur5_calibrated.urdf").exists()


def test_small_quaternion_error_is_normalised_with_a_warning(tmp_path, caplog):
    data = tmp_path / "d.csv"
    assert (
        main(
            [
                "simulate",
                "--robot",
                "space_arm",
                "--n-poses",
                "12",
                "--repetitions",
                "1",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    rows = [line.split(",") for line in data.read_text().splitlines()]
    rows[1][-4:] = [repr(float(v) * (1 + 1e-4)) for v in rows[1][-4:]]  # |q| = 1.0001
    data.write_text("\n".join(",".join(r) for r in rows) + "\n")
    with caplog.at_level(logging.WARNING):
        assert (
            main(
                [
                    "calibrate",
                    "--robot",
                    "space_arm",
                    "--data",
                    str(data),
                    "--out",
                    str(tmp_path / "out"),
                ]
            )
            == 0
        )
    assert "line 2: quaternion norm" in caplog.text and "normalised" in caplog.text  # not --quiet


def test_same_seed_gives_identical_files(tmp_path):
    data, out = tmp_path / "d.csv", tmp_path / "cal"
    names = ("d.csv", "d.truth.json", "cal/calibration.json", "cal/ur5_calibrated.urdf")
    runs = []
    for _ in range(2):
        assert (
            main(
                [
                    "simulate",
                    "--robot",
                    "ur5",
                    "--n-poses",
                    "15",
                    "--seed",
                    "4",
                    "--force",
                    "--out",
                    str(data),
                ]
            )
            == 0
        )
        assert (
            main(
                [
                    "calibrate",
                    "--robot",
                    "ur5",
                    "--data",
                    str(data),
                    "--method",
                    "pso+lm",
                    "--max-iterations",
                    "50",
                    "--force",
                    "--out",
                    str(out),
                    "--quiet",
                ]
            )
            == 0
        )
        runs.append({name: (tmp_path / name).read_bytes() for name in names})
    assert runs[0] == runs[1]


def test_demo_is_deterministic_apart_from_timings(tmp_path, demo_folder):
    # the first run is the session's (conftest.demo_folder, also read by test_cli_demo.py)
    assert main(["demo", "--out", str(tmp_path / "b"), "--seed", "5", "--quiet"]) == 0

    def strip(obj):
        if isinstance(obj, dict):
            return {k: strip(v) for k, v in obj.items() if k not in ("time_s", "warm_up_s")}
        return [strip(v) for v in obj] if isinstance(obj, list) else obj

    a, b = (json.loads((o / "results.json").read_text()) for o in (demo_folder, tmp_path / "b"))
    assert strip(a) == strip(b)


def test_ctrl_c_stops_cleanly_and_writes_nothing(tmp_path):
    out = tmp_path / "demo"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    # A job started in the background of a non-interactive shell (as a CI runner may) inherits
    # SIGINT ignored, and Python then keeps ignoring it: give the demo a terminal's Ctrl-C.
    argv = [sys.executable, "-m", "pinocal.cli", "-v", "demo", "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # -v logs "case case2: ..." on stderr as the demo's second case starts its work (a fixed
    # sleep from the start raced the start-up on a loaded machine): interrupt it at once. Not
    # later: the case's work now takes about a second, and a SIGINT in the writing that follows
    # (matplotlib's import, a C++ extension's initialisation) ended the process by the signal
    # (-2) or by abort (-6) in 2 runs of 18; nor in case 1, while numba loads its kernels (-2).
    seen = b""
    while b"case case2" not in seen:
        line = proc.stderr.readline()
        assert line, f"the demo ended before its work started: {seen!r}"
        seen += line
    time.sleep(0.05)
    assert proc.poll() is None, "the demo ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=60)  # stderr
    assert proc.returncode == 130
    assert "interrupted" in (seen + rest).decode(errors="replace")
    assert not out.exists() and not list(tmp_path.glob(".demo*"))
