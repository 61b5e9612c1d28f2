"""Feed ``pinocal calibrate`` bad inputs and print, for each, the message and the exit code.

Usage: python scripts/bad_inputs.py [--markdown]
The same cases are run by tests/test_bad_inputs.py.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import logging
import shutil
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinocal.cli import main as pinocal
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import format_measurements
from pinocal.simulation.camera import NoiseModel, Plate, simulate_raw


@dataclass(frozen=True)
class Case:
    """A bad input: how to make it, the expected exit code, and a regex of the message."""

    name: str
    make: Callable[[Path], list[str]]  # writes files into a folder, returns the CLI arguments
    code: int
    pattern: str


def _good(folder: Path, n: int = 12) -> Path:
    path = folder / "good.csv"
    if not path.exists():
        pinocal(
            [
                "simulate",
                "--robot",
                "space_arm",
                "--n-poses",
                str(n),
                "--repetitions",
                "2",
                "--seed",
                "1",
                "--out",
                str(path),
                "--force",
            ]
        )
    return path


def _edited(folder: Path, edit: Callable[[list[list[str]]], None]) -> Path:
    rows = [line.split(",") for line in _good(folder).read_text().splitlines()]
    edit(rows)
    path = folder / "bad.csv"
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    return path


def _calibrate(data: Path, *extra: str, robot: str = "space_arm") -> list[str]:
    return [
        "calibrate",
        "--robot",
        robot,
        "--data",
        str(data),
        "--out",
        str(data.parent / "out"),
        "--quiet",
        *extra,
    ]


def _set(row: int, column: int, value: str) -> Callable[[list[list[str]]], None]:
    def edit(rows: list[list[str]]) -> None:
        rows[row][column] = value

    return edit


def _poor(folder: Path) -> Path:
    """Configurations in which only joint 1 moves: most parameters are invisible."""
    robot = load_robot("space_arm")
    qs = np.zeros((12, 6))
    qs[:, 1], qs[:, 2], qs[:, 4] = -0.6, 1.2, 0.7
    qs[:, 0] = np.linspace(-1, 1, 12)
    raw = simulate_raw(robot, Plate(), qs, np.random.default_rng(0), NoiseModel(), 1)
    path = folder / "poor.csv"
    path.write_text(format_measurements(qs, raw, robot))
    return path


def _write(folder: Path, name: str, text: str) -> Path:
    (folder / name).write_text(text)
    return folder / name


CASES = (
    Case(
        "missing URDF",
        lambda f: (
            _calibrate(_good(f))[:1]
            + ["--urdf", str(f / "nope.urdf"), "--data", str(_good(f)), "--out", str(f / "out")]
        ),
        2,
        "nope.urdf: URDF file not found",
    ),
    Case(
        "malformed URDF",
        lambda f: [
            "calibrate",
            "--urdf",
            str(_write(f, "bad.urdf", "<robot name='x'><link name='a'>")),
            "--data",
            str(_good(f)),
            "--out",
            str(f / "o"),
        ],
        2,
        "bad.urdf: malformed URDF",
    ),
    Case(
        "unknown camera frame",
        lambda f: _calibrate(_good(f), "--camera-frame", "camra"),
        2,
        "unknown frame 'camra' \\(did you mean 'camera'\\?\\); valid frames: .*camera",
    ),
    Case(
        "unknown robot",
        lambda f: _calibrate(_good(f), robot="r2d2"),
        2,
        "unknown robot 'r2d2'; valid robots: .*ur5",
    ),
    Case(
        "missing data file",
        lambda f: _calibrate(f / "none.csv"),
        2,
        "none.csv: cannot read measurement file",
    ),
    Case(
        "missing column",
        lambda f: _calibrate(_edited(f, _set(0, 3, "joint9"))),
        2,
        "line 1: missing column\\(s\\) joint3 \\(did you mean 'joint9' for 'joint3'\\?\\); "
        "required: pose, joint1",
    ),
    Case(
        "duplicate column",
        lambda f: _calibrate(_edited(f, _set(0, 3, "joint2"))),
        2,
        "line 1: duplicate column 'joint2'",
    ),
    Case(
        "non-numeric value",
        lambda f: _calibrate(_edited(f, _set(4, 2, "0.1rad"))),
        2,
        "line 5, column 'joint2': '0.1rad' is not a number",
    ),
    Case(
        "NaN value",
        lambda f: _calibrate(_edited(f, _set(3, 8, "nan"))),
        2,
        "line 4, column 'y': 'nan' is not finite",
    ),
    Case(
        "infinite value",
        lambda f: _calibrate(_edited(f, _set(3, 7, "inf"))),
        2,
        "line 4, column 'x': 'inf' is not finite",
    ),
    Case(
        "quaternion far from unit",
        lambda f: _calibrate(_edited(f, _set(2, 13, "2.0"))),
        2,
        "line 3: quaternion .* has norm",
    ),
    Case(
        "plate position in millimetres",
        lambda f: _calibrate(_edited(f, _set(5, 9, "850.0"))),
        2,
        "line 6: plate position .* is farther than 100 m; x, y, z must be in metres",
    ),
    Case(
        "joint outside limits",
        lambda f: _calibrate(_edited(f, _set(6, 2, "2.5"))),
        2,
        "line 7, column 'joint2': 2.5 is outside the URDF limits",
    ),
    Case(
        "too few configurations",
        lambda f: _calibrate(_good(f / "few" if (f / "few").mkdir() is None else f, 2)),
        2,
        "identify only .* at least \\d+ well-spread configurations",
    ),
    Case(
        "configurations too poor",
        lambda f: _calibrate(_poor(f)),
        2,
        "identify only \\d+ of the 24 parameters.*spread the configurations.*Not identifiable here",
    ),
    Case(
        "fit did not converge",
        lambda f: _calibrate(_good(f), "--max-iterations", "1"),
        1,
        "did not converge \\(maximum number of iterations reached\\); no corrected URDF",
    ),
    Case(
        "output folder exists",
        lambda f: (
            _calibrate(_good(f))
            if (f / "out").mkdir() is None and (f / "out" / "keep").write_text("x")
            else []
        ),
        2,
        "not empty; use --force",
    ),
)


def run(case: Case, folder: Path) -> tuple[int, str]:
    """Run one case in ``folder``; returns (exit code, what was printed, stderr then stdout)."""
    with contextlib.redirect_stdout(io.StringIO()):
        args = case.make(folder)
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = pinocal(args)
    return code, (err.getvalue() + out.getvalue()).strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    logging.disable(logging.WARNING)
    print("| bad input | exit code | message |\n|---|---|---|")
    for case in CASES:
        folder = Path(tempfile.mkdtemp())
        try:
            code, text = run(case, folder)
        finally:
            shutil.rmtree(folder)
        message = text.splitlines()[-1] if text else ""
        print(f"| {case.name} | {code} | `{message.replace(str(folder), '.')}` |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
