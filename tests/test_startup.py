"""Start-up stays cheap: ``import pinocal`` and ``pinocal --help`` load no numerical library."""

import subprocess
import sys

import pinocal
from pinocal.cli import main

HEAVY = ("numpy", "pinocchio", "scipy", "matplotlib", "yourdfpy", "trimesh")


def _loaded_after(code: str) -> list[str]:
    """The heavy modules loaded by ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_import_pinocal_loads_nothing_heavy():
    assert _loaded_after("import pinocal") == []


def test_cli_parser_loads_nothing_heavy():
    code = "from pinocal.cli import build_parser\nbuild_parser().format_help()"
    assert _loaded_after(code) == []


def test_every_public_name_resolves_lazily():
    assert sorted(pinocal.__all__) == sorted(pinocal._SOURCES)
    assert set(pinocal.__all__) <= set(dir(pinocal))
    out = subprocess.run(
        [sys.executable, "-c", "from pinocal import *; print(Robot.__name__, calibrate.__name__)"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.split() == ["Robot", "calibrate"]


def test_unknown_attribute_is_an_attribute_error():
    try:
        pinocal.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("expected AttributeError")


def test_version_on_stdout(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.startswith("pinocal ")


def test_plan_markers_default_is_the_origin():
    import numpy as np

    from pinocal.cli import build_parser

    args = build_parser().parse_args(["plan", "--robot", "ur5", "--out", "x.csv"])
    assert np.array_equal(args.marker_positions, np.zeros((1, 3)))


def test_calibrate_no_report_writes_no_report(tmp_path):
    import json

    data = tmp_path / "ur5.csv"
    sim = [
        "simulate",
        "--robot",
        "ur5",
        "--n-poses",
        "12",
        "--repetitions",
        "2",
        "--out",
        str(data),
    ]
    assert main(sim) == 0
    out = tmp_path / "cal"
    assert (
        main(
            [
                "calibrate",
                "--robot",
                "ur5",
                "--data",
                str(data),
                "--out",
                str(out),
                "-q",
                "--no-report",
            ]
        )
        == 0
    )
    names = {path.name for path in out.iterdir()}
    assert {"calibration.json", "timing.json", "ur5_calibrated.urdf"} <= names
    assert "report.html" not in names and not any(name.endswith(".png") for name in names)
    stages = json.loads((out / "timing.json").read_text())["stages_s"]
    assert set(stages) == {"robot", "read", "fit", "urdf", "write"}
