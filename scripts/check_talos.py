"""``pinocal check`` on the real TALOS sessions (issue 29): is one session's calibration still
good on another?

- right arm: calibrated on 1418 (``--repair-flips``), checked on 1439; and calibrated on 1439
  (``--repair-flips``), checked on 1418;
- left arm (1354): calibrated on its even rows (28 postures), checked on its odd rows (28).

Each calibration is ``pinocal calibrate --urdf talos_full_v2.urdf --frame arm_<side>_7_link
--observation tool-in-tracker --seed 0`` (the default model selection, the noise estimated from
the residual), each check ``pinocal check DIR --data FILE --no-log``; the files are converted
as ``pinocal example talos`` does. Prints each check's summary and a table of verdicts.

Usage: python scripts/check_talos.py [--out DIR] (default: a temporary folder)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path

from pinocal.cli import main as pinocal
from pinocal.examples.talos import CHANGE, FLIPS, LEFT, convert, data_folder, urdf_path


def _split(source: Path, even: Path, odd: Path) -> None:
    header, *rows = source.read_text().splitlines()
    even.write_text("\n".join([header, *rows[0::2]]) + "\n")
    odd.write_text("\n".join([header, *rows[1::2]]) + "\n")


def _calibrate(folder: Path, data: Path, side: str, *extra: str) -> int:
    argv = ["calibrate", "--urdf", str(urdf_path()), "--frame", f"arm_{side}_7_link"]
    argv += ["--observation", "tool-in-tracker", "--data", str(data), "--seed", "0"]
    argv += ["--out", str(folder), "--no-report", "--force", "-q", *extra]
    return pinocal(argv)


def _check(folder: Path, data: Path) -> tuple[int, str]:
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = pinocal(["check", str(folder), "--data", str(data), "--no-log"])
    return code, buffer.getvalue()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, help="working folder (default: temporary)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = args.out or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        files = {
            s.name: convert(data_folder() / s.source, work / s.converted)
            for s in (LEFT, FLIPS, CHANGE)
        }
        even, odd = work / "1354_even.csv", work / "1354_odd.csv"
        _split(files[LEFT.name], even, odd)
        runs = [
            (
                "right: fit 1418 (--repair-flips), check 1439",
                work / "cal_1418",
                files[FLIPS.name],
                "right",
                ("--repair-flips",),
                files[CHANGE.name],
            ),
            (
                "right: fit 1439 (--repair-flips), check 1418",
                work / "cal_1439",
                files[CHANGE.name],
                "right",
                ("--repair-flips",),
                files[FLIPS.name],
            ),
            (
                "left: fit 1354 even rows, check odd rows",
                work / "cal_1354_even",
                even,
                "left",
                (),
                odd,
            ),
        ]
        table = []
        for title, folder, data, side, extra, new in runs:
            code = _calibrate(folder, data, side, *extra)
            if code != 0:
                table.append((title, f"calibrate exit {code}", "", ""))
                continue
            exit_code, words = _check(folder, new)
            print(f"## {title}\n{words}")
            verdict = next(line for line in words.splitlines() if line.startswith("verdict"))
            rms = next(line for line in words.splitlines() if line.startswith("RMS"))
            gross = [line.split(":")[0] for line in words.splitlines() if "gross errors" in line]
            table.append((title, verdict, rms, ", ".join(gross) or "none"))
        print("| case | verdict | errors | gross errors |\n|---|---|---|---|")
        for row in table:
            print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
