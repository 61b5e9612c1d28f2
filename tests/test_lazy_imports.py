"""``pinocal <command>`` imports what that command needs: its own parser in full, the others as a
name and a help line; the observation kinds, the other reports and the Meshcat scene on first use.
Each check runs in a fresh interpreter (``sys.modules`` of this one holds what other tests
loaded)."""

from __future__ import annotations

import subprocess
import sys

import pytest

import pinocal.observations
from pinocal.cli import build_parser
from pinocal.cli.arguments import subcommands
from pinocal.cli.commands import COMMANDS, command_in

CALIBRATE = ["calibrate", "--robot", "ur5", "--data", "d.csv", "--out", "o", "--force", "-q"]
#: Modules of the other subcommands (and of pixels) that calibrate must not load.
OTHERS = (
    "pinocal.cli.demo",
    "pinocal.cli.view",
    "pinocal.cli.plan",
    "pinocal.cli.detect",
    "pinocal.cli.compensate",
    "pinocal.cli.ros",
    "pinocal.cli.example",
    "pinocal.cli.check",
    "pinocal.jobs.demo",
    "pinocal.jobs.view",
    "pinocal.jobs.plan",
    "pinocal.jobs.plan_options",
    "pinocal.jobs.detect",
    "pinocal.jobs.example",
    "pinocal.jobs.compensate",
    "pinocal.jobs.compensate_options",
    "pinocal.jobs.simulate",
    "pinocal.jobs.simulate_options",
    "pinocal.jobs.pixels",
    "pinocal.ros",
    "pinocal.vision",
    "pinocal.observations.pixels",
)


def _loaded(code: str) -> set[str]:
    """pinocal's modules that ``code`` loads in a fresh interpreter."""
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in sys.modules if 'pinocal' in m))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_parsing_calibrate_imports_no_other_command():
    code = (
        "from pinocal.cli import build_parser\n"
        "from pinocal.cli.commands import command_in\n"
        f"argv = {CALIBRATE!r}\n"
        "args = build_parser(full=(command_in(argv),)).parse_args(argv)\n"
        "assert args.command == 'calibrate' and args.options_class.__name__ == 'CalibrateOptions'"
    )
    loaded = _loaded(code)
    assert "pinocal.jobs.calibrate_options" in loaded  # the probe sees what it imports
    assert loaded.isdisjoint(OTHERS), sorted(loaded & set(OTHERS))


def test_the_target_in_camera_kind_loads_no_other_kind_nor_vision():
    code = (
        "from pinocal.observations import KINDS\n"
        "assert 'pixels' in KINDS and list(KINDS)[-1] == 'pixels'\n"
        "KINDS['target-in-camera']"
    )
    loaded = _loaded(code)
    assert "pinocal.observations.target_in_camera" in loaded
    assert loaded.isdisjoint(
        {"pinocal.vision", "pinocal.observations.pixels", "pinocal.observations.tool_in_tracker"}
    )
    assert "pinocal.vision" in _loaded(code + "\nKINDS['pixels']")


def test_calibrate_report_loads_no_scene_nor_other_report():
    code = "import pinocal.report.html.calibration, pinocal.report.record_model"
    loaded = _loaded(code)
    assert loaded.isdisjoint(
        {
            "pinocal.report.viewer.geometry",
            "pinocal.report.viewer.drawing",
            "pinocal.report.html.demo",
            "pinocal.report.html.plan",
        }
    )


def test_every_kind_is_registered_under_its_own_name():
    kinds = pinocal.observations.KINDS
    assert [kinds[name].name for name in kinds] == list(kinds)
    assert pinocal.observations.DEFAULT_KIND == pinocal.observations.TargetInCamera.name
    with pytest.raises(KeyError):
        kinds["no-such-kind"]


@pytest.mark.parametrize(
    "package", ["pinocal.observations", "pinocal.report.html", "pinocal.report.viewer"]
)
def test_every_public_name_of_a_lazy_package_resolves(package):
    code = f"from {package} import *\nimport {package} as p\n[getattr(p, n) for n in p.__all__]"
    subprocess.run([sys.executable, "-c", code], check=True)
    module = __import__(package, fromlist=["__all__"])
    with pytest.raises(AttributeError, match="no_such_name"):
        module.no_such_name  # noqa: B018


def test_the_light_parsers_read_as_the_full_ones():
    """The top level's help is the same whichever command is built in full, and the command built
    in full is the same as in build_parser()."""
    full = build_parser()
    for name in COMMANDS:
        light = build_parser(full=(name,))
        assert light.format_help() == full.format_help()
        assert subcommands(light)[name].format_help() == subcommands(full)[name].format_help()
    assert list(subcommands(full)) == list(COMMANDS)


@pytest.mark.parametrize(
    ("argv", "command"),
    [
        ([], None),
        (["--help"], None),
        (["-v", "calibrate", "--robot", "ur5"], "calibrate"),
        (["--", "plan"], "plan"),
        (["--verb", "nosuch"], "nosuch"),
    ],
)
def test_the_command_is_the_first_bare_word(argv, command):
    assert command_in(argv) == command
