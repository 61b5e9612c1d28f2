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

import numpy as np
import pinocchio as pin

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
            command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=timeout,
            check=True,
        )
    return png


def ur5_calibration(
    folder: Path, n: int = 12, seed: int = 0, formulation: str = "plate"
) -> Path:
    """Simulate and calibrate a UR5 with the library API; write ``folder/calibration.json``.

    The record has the keys of ``pinocal calibrate``'s calibration.json that the viewer and the
    report read (robot, error_model, parameters, identified, dropped, calibration_qs, plate_pose,
    true_parameters, fit, singular_values, rank_tol).
    """
    from pinocal import GenericErrorModel, Plate, Problem, analyse, calibrate, load_robot
    from pinocal.io import write_json_atomic
    from pinocal.simulation import (
        NoiseModel,
        sample_calibration_configurations,
        simulate_measurements,
    )

    rng = np.random.default_rng(seed)
    robot = load_robot("ur5")
    model = GenericErrorModel(robot)
    sigma = np.where(np.array(model.units) == "m", 1e-3, np.deg2rad(0.2))
    p_true = rng.normal(0.0, sigma)
    plate = Plate(pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.0])))
    qs = sample_calibration_configurations(robot, plate, n, rng)
    measurements = simulate_measurements(model.apply(p_true), plate, qs, rng, NoiseModel(), 5)
    full = Problem(model, measurements, formulation)
    ident = analyse(full)
    problem = full.with_free(ident.free)
    result = calibrate(problem, "lm")
    oMc = problem.plate_pose(result.x) or plate.oMc
    record = {
        "robot": {"name": "ur5", "urdf": str(robot.urdf), "camera_frame": robot.camera_frame,
                  "camera_offset": None},
        "error_model": "generic",
        "formulation": formulation,
        "method": "lm",
        "success": result.success,
        "message": result.message,
        "parameters": result.as_dict(),
        "identified": list(ident.identified),
        "dropped": {name: ident.reasons[name] for name in ident.dropped},
        "rank_tol": ident.tol,
        "singular_values": [float(s) for s in ident.singular_values],
        "calibration_qs": qs.tolist(),
        "plate_pose": [float(v) for v in pin.SE3ToXYZQUAT(oMc)],
        "true_parameters": model.as_dict(p_true),
        "fit": {"cost_history": [float(c) for c in result.cost_history], "cost": result.cost},
    }
    folder.mkdir(parents=True, exist_ok=True)
    return write_json_atomic(folder / "calibration.json", record)


def main(argv: list[str] | None = None) -> int:
    """Write demo.png and ur5.png into --out."""
    from pinocal import viewer
    from pinocal.cli import main as pinocal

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
