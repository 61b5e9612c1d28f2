"""The paper's two cases on the embedded space arm: the job behind ``pinocal demo``.

:func:`demo_job` simulates and identifies both cases (:func:`pinocal.workflows.demo.run_demo`);
nothing is written until :meth:`Demo.write` (results.json, table.txt, the plots, scene.html and
report.html, into one folder at once).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from pinocal.io import speaks_python
from pinocal.jobs import option_table as text
from pinocal.jobs.base_options import OutputOptions
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise


@dataclass(frozen=True, kw_only=True)
class DemoOptions(OutputOptions):
    """The options of ``pinocal demo``, each declared once as a field (:mod:`pinocal.jobs.declare`)
    by the name of its flag; ``force`` replaces what ``out`` holds, ``quiet`` also hides the
    progress bars."""

    job: ClassVar[str] = "demo"
    out: Path = option(
        "--out", default=Path("pinocal-demo"), help="output folder (default pinocal-demo)"
    )
    seed: int = option(
        "--seed",
        default=0,
        help=f"{text.SEED_HELP}; seeds the simulated errors, noise and configurations",
    )
    help_order: ClassVar[tuple[str, ...]] = ("out", "seed")  # then force, quiet

    def __post_init__(self) -> None:
        normalise(self)


@dataclass(frozen=True)
class Demo:
    """Both cases, identified.

    Attributes:
        results: results.json's content: per case, the identified and unidentifiable
            parameters and the reference errors [mm, mrad] of each solver.
        runs: Everything computed per case, for the plots
            (:class:`pinocal.workflows.demo.CaseRun`).
        table: The table of reference errors, as the paper's Table 5 (table.txt).
    """

    results: dict
    runs: tuple[Any, ...]
    table: str

    @property
    def lines(self) -> list[str]:
        """Per case, what was identified and what is not identifiable (the command's summary)."""
        return [
            f"{case['name']}: identified {len(case['identified'])} parameters; "
            f"unidentifiable: {', '.join(case['unidentifiable'])}"
            for case in self.results["cases"]
        ]

    @speaks_python
    def write(self, out: str | Path, force: bool = False) -> Path:
        """Write results.json, table.txt, the plots, scene.html and report.html into the folder
        ``out``, all at once; a non-empty folder is replaced only with ``force``."""
        from pinocal.io import staged_output_dir, write_json_atomic, write_text_atomic
        from pinocal.report import html as report
        from pinocal.report import plots, viewer

        runs = list(self.runs)
        with staged_output_dir(Path(out), force) as staging:
            write_json_atomic(staging / "results.json", self.results)
            write_text_atomic(staging / "table.txt", self.table + "\n")
            plots.convergence(runs, staging / "convergence.png")
            plots.per_configuration(runs, "calibration", staging / "calibration_errors.png")
            plots.per_configuration(runs, "reference", staging / "reference_errors.png")
            aligned = staging / "reference_errors_aligned.png"
            plots.per_configuration(runs, "reference", aligned, "aligned")
            viewer.export_static(viewer.scene_from_demo(self.results), staging / "scene.html")
            report.write_demo_report(staging, self.results, runs, scene="scene.html")
        return Path(out)


@speaks_python
def demo_job(args: DemoOptions) -> Demo:
    """``pinocal demo``: both cases of the paper (``args``: its options); write nothing."""
    from pinocal.io import check_output_dir
    from pinocal.workflows import demo

    check_output_dir(args.out, args.force)  # fail before the work, not after
    results, runs = demo.run_demo(seed=args.seed, show_progress=not args.quiet)
    return Demo(results, tuple(runs), demo.format_table(results))
