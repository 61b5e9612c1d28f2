"""Screenshots of the static Meshcat page: the demo's space arm and a simulated UR5 calibration.

Usage: ``python scripts/screenshots.py [--out docs/screenshots]``. Needs chromium on PATH. Writes
``demo.png`` and ``ur5.png`` (and keeps the pages and output folders in a temporary folder).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script: import this checkout's pinocal package
    sys.path.insert(0, str(ROOT))

#: Flags measured to render WebGL headless (STACK.md); --use-gl=swiftshader gives a blank canvas.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


def chromium() -> str | None:
    """Path of a chromium executable, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(page: Path, png: Path, size: tuple[int, int] = (1024, 768), timeout: float = 60):
    """Render ``page`` in headless chromium and save a PNG of the window."""
    exe = chromium()
    if exe is None:
        raise RuntimeError("chromium not found on PATH (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        command = [
            exe,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--screenshot={png.resolve()}",
            page.resolve().as_uri(),
        ]
        # Output to DEVNULL: capturing chromium's pipes hung once (STACK.md).
        subprocess.run(
            command,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=timeout,
            check=True,
        )
    return png


def ur5_calibration(folder: Path, n: int = 12, seed: int = 0, formulation: str = "plate") -> Path:
    """Simulate and calibrate a UR5 with the CLI (``pinocal simulate`` then ``pinocal calibrate``).

    Writes ``folder`` (calibration.json, report.html, the corrected URDF) and returns
    ``folder/calibration.json``; the measurement files go beside ``folder``.
    """
    from pinocal.cli import main as pinocal

    data = folder.parent / f"{folder.name}.csv"
    common = ["--robot", "ur5", "--quiet"]
    if (
        pinocal(
            [
                "simulate",
                "--robot",
                "ur5",
                "--n-poses",
                str(n),
                "--repetitions",
                "5",
                "--plate",
                "0.5,0,0,0,0,0",
                "--seed",
                str(seed),
                "--force",
                "--out",
                str(data),
            ]
        )
        != 0
    ):
        raise RuntimeError("pinocal simulate failed")
    truth = data.with_name(f"{data.stem}.truth.json")
    if (
        pinocal(
            [
                "calibrate",
                *common,
                "--data",
                str(data),
                "--truth",
                str(truth),
                "--formulation",
                formulation,
                "--force",
                "--out",
                str(folder),
            ]
        )
        != 0
    ):
        raise RuntimeError("pinocal calibrate failed")
    return folder / "calibration.json"


def main(argv: list[str] | None = None) -> int:
    """Write demo.png and ur5.png into --out."""
    from pinocal.cli import main as pinocal
    from pinocal.report import viewer

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/screenshots"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="pinocal-screenshots-"))
    if pinocal(["demo", "--out", str(work / "demo"), "--quiet"]) != 0:
        return 1
    ur5 = work / "ur5"
    ur5_calibration(ur5)
    for name, folder in (("demo", work / "demo"), ("ur5", ur5)):
        page = viewer.export_static(viewer.load_scene(folder), work / f"{name}.html")
        print(f"wrote {screenshot(page, args.out / f'{name}.png')} (page {page})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
