"""Screenshots of the static Meshcat pages, from the README's own workflows.

Usage: ``python scripts/screenshots.py [--out docs/screenshots] [--only NAME ...]``. Needs
chromium on PATH. Writes ``demo.png`` (the demo's space arm), ``ur5.png`` and ``ur5_all.png`` (the
README's UR5 workflow: 40 poses x 10, 20 held out, calibrated with --truth; one configuration,
then every configuration), ``panda.png`` (the same on the Panda), ``ur5_points.png`` (the same
with three markers seen by a tracker) and ``ur5_plan.png`` (``pinocal plan``, 20 configurations).
The pages and output folders stay in a temporary folder.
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


def readme_calibration(work: Path, robot: str, observation: str = "target-in-camera") -> Path:
    """The README's own workflow, through the CLI: simulate 40 poses x 10 (20 held out), then
    calibrate with --validate and --truth. Returns the output folder (calibration.json, ...)."""
    from pinocal.cli import main as pinocal

    name = robot if observation == "target-in-camera" else f"{robot}-{observation}"
    data, folder = work / f"{name}.csv", work / f"{name}-cal"
    kind = ["--observation", observation]
    kind += ["--n-markers", "3"] if observation == "point-in-tracker" else []
    simulate = ["simulate", "--robot", robot, *kind, "--n-poses", "40", "--repetitions", "10"]
    simulate += ["--holdout", "20", "--seed", "1", "--force", "--out", str(data)]
    if pinocal(simulate) != 0:
        raise RuntimeError(f"pinocal simulate failed ({robot}, {observation})")
    calibrate = ["calibrate", "--robot", robot, *kind[:2], "--data", str(data), "--quiet"]
    calibrate += ["--validate", str(work / f"{name}.holdout.csv")]
    calibrate += ["--truth", str(work / f"{name}.truth.json"), "--force", "--out", str(folder)]
    if pinocal(calibrate) != 0:
        raise RuntimeError(f"pinocal calibrate failed ({robot}, {observation})")
    return folder


def ur5_calibration(folder: Path, n: int = 40, error_model: str | None = None) -> Path:
    """A UR5 calibration with its truth written straight into ``folder`` (n poses x 10): the
    README's workflow, without the held-out file, at a size of one's choice (the report test
    uses n = 10), with calibrate's default error model or ``error_model``."""
    from pinocal.cli import main as pinocal

    folder.mkdir(parents=True, exist_ok=True)
    data = folder / "data.csv"
    simulate = ["simulate", "--robot", "ur5", "--n-poses", str(n), "--repetitions", "10"]
    simulate += ["--seed", "1", "--force", "--out", str(data)]
    if pinocal(simulate) != 0:
        raise RuntimeError("pinocal simulate failed (ur5)")
    calibrate = ["calibrate", "--robot", "ur5", "--data", str(data), "--quiet", "--force"]
    calibrate += ["--truth", str(folder / "data.truth.json"), "--out", str(folder)]
    calibrate += ["--error-model", error_model] if error_model else []
    if pinocal(calibrate) != 0:
        raise RuntimeError("pinocal calibrate failed (ur5)")
    return folder


def ur5_plan(work: Path) -> Path:
    """``pinocal plan`` of 20 UR5 configurations; returns plan.json."""
    from pinocal.cli import main as pinocal

    out = work / "plan" / "plan.csv"
    if pinocal(["plan", "--robot", "ur5", "--n-poses", "20", "--seed", "0", "--out", str(out)]):
        raise RuntimeError("pinocal plan failed")
    return out.with_suffix(".json")


#: The screenshots, in the order they are written (``*_all``: with all_configurations shown).
SHOTS = ("demo", "ur5", "ur5_all", "panda", "ur5_points", "ur5_plan")


def main(argv: list[str] | None = None) -> int:
    """Write the screenshots of :data:`SHOTS` into --out."""
    from pinocal.cli import main as pinocal
    from pinocal.report import viewer

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/screenshots"))
    parser.add_argument("--only", nargs="*", choices=SHOTS, help="a subset of the screenshots")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    wanted = set(args.only or SHOTS)
    work = Path(tempfile.mkdtemp(prefix="pinocal-screenshots-"))
    sources: dict[str, Path] = {}
    if "demo" in wanted:
        if pinocal(["demo", "--out", str(work / "demo"), "--quiet"]) != 0:
            return 1
        sources["demo"] = work / "demo"
    if wanted & {"ur5", "ur5_all"}:
        sources["ur5"] = sources["ur5_all"] = readme_calibration(work, "ur5")
    if "panda" in wanted:
        sources["panda"] = readme_calibration(work, "panda")
    if "ur5_points" in wanted:
        sources["ur5_points"] = readme_calibration(work, "ur5", "point-in-tracker")
    if "ur5_plan" in wanted:
        sources["ur5_plan"] = ur5_plan(work)
    options = viewer.ViewOptions(shown="highest")  # an arm raised above the base, not folded
    for name in SHOTS:
        if name not in wanted:
            continue
        show = ("all_configurations",) if name.endswith("_all") else ()
        scene = viewer.load_scene(sources[name])
        page = viewer.export_static(scene, work / f"{name}.html", options, show)
        print(f"wrote {screenshot(page, args.out / f'{name}.png')} (page {page})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
