"""Generate robots/space_arm/space_arm.urdf from robots/space_arm/dh.json.

Usage: python scripts/make_space_arm_urdf.py [--check]
With --check, exit 1 if the committed URDF differs from what the table generates.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pinocal.model.dh import load_dh_table
from pinocal.model.dh_urdf import urdf_from_dh

FOLDER = Path(__file__).resolve().parents[1] / "robots" / "space_arm"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare, do not write")
    args = parser.parse_args(argv)
    text = urdf_from_dh(load_dh_table(FOLDER / "dh.json"))
    target = FOLDER / "space_arm.urdf"
    if args.check:
        same = target.exists() and target.read_text() == text
        print(f"{target}: {'up to date' if same else 'OUT OF DATE'}")
        return 0 if same else 1
    target.write_text(text)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
