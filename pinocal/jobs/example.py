"""pinocal on real data shipped with it: the job behind ``pinocal example``.

:func:`example_job` converts the example's data and runs its calibrations into ``out`` (all of it,
or nothing on an error: :func:`pinocal.examples.talos.run_example`); unlike the other jobs it
writes as it goes, each calibration being a ``pinocal calibrate`` run of its own. Those runs are
made by the ``calibrate`` callable it is given (:data:`pinocal.examples.talos.Calibrate`: an
argument list in, the exit status and all it printed out), so that the example's report quotes
the command's own words; the command line gives one that runs its ``main`` in process.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from pinocal.exceptions import InvalidName
from pinocal.io import speaks_python
from pinocal.jobs import option_table as text
from pinocal.jobs.base_options import OutputOptions
from pinocal.jobs.declare import option
from pinocal.jobs.keywords import normalise

if TYPE_CHECKING:
    from pinocal.examples.talos import Calibrate

#: The examples, with what each shows (``pinocal example NAME``).
EXAMPLES = {
    "talos": "TALOS humanoid, torso + arm, Qualisys motion capture (CNRS / Toward SAS, "
    "Apache-2.0): the left arm cross-validated beside the publisher's figures, the right arm's "
    "flipped rows and mid-run change",
}
_NAMES = "; ".join(f"{name}: {what}" for name, what in EXAMPLES.items())


@dataclass(frozen=True, kw_only=True)
class ExampleOptions(OutputOptions):
    """The options of ``pinocal example``, each declared once as a field
    (:mod:`pinocal.jobs.declare`) by the name of its argument (``name`` is the positional one, one
    of :data:`EXAMPLES`; ``force`` replaces what ``out`` holds)."""

    job: ClassVar[str] = "example"
    name: str = option("name", metavar="NAME", help=f"the example ({_NAMES})")
    out: Path = option(
        "--out", help="output folder (the converted data, each calibration, the report)"
    )
    seed: int = option(
        "--seed", default=0, help=f"{text.SEED_HELP}; seeds the cross-validation folds"
    )
    help_order: ClassVar[tuple[str, ...]] = ("name", "out", "force", "quiet", "seed")

    def __post_init__(self) -> None:
        if self.name not in EXAMPLES:
            raise InvalidName("example", self.name, EXAMPLES)
        normalise(self)


@dataclass(frozen=True)
class ExampleRun:
    """What :func:`example_job` wrote and found.

    Attributes:
        out: The output folder (``talos_example.md``, ``data/``, one folder per calibration).
        example: The runs and the report (:class:`pinocal.examples.talos.Example`).
    """

    out: Path
    example: Any

    @property
    def report(self) -> str:
        """The example's Markdown report (``talos_example.md``)."""
        return str(self.example.report)

    @property
    def exit_code(self) -> int:
        """``pinocal example``'s exit status: 0, or 1 when a calibration the example expects to
        succeed (the left arm's, the repaired right arm's) did not."""
        expected = (self.example.left, self.example.repaired)
        return 0 if all(run.exit_code == 0 for run in expected) else 1


@speaks_python
def example_job(args: ExampleOptions, calibrate: Calibrate) -> ExampleRun:
    """``pinocal example NAME``: run it into ``args.out`` with ``calibrate`` running each
    ``pinocal calibrate``.

    Raises:
        InvalidInput: ``out`` exists and is not empty, without ``force``.
        FileNotFoundError: example-robot-data's TALOS model is not installed.
    """
    from pinocal.examples import talos

    example = talos.run_example(args.out, calibrate, args.seed, args.force)
    return ExampleRun(args.out, example)
