"""One grammar across the subcommands: the shared options are spelled, explained and checked alike,
every writer refuses to replace a file without --force, and a wrong flag prints the usage of the
subcommand it was given to (scripts/cli_grammar.py prints the table)."""

import importlib.util
import json
from pathlib import Path

import pytest

from pinocal.cli import arguments, build_parser, main

_SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "cli_grammar.py"
_spec = importlib.util.spec_from_file_location("cli_grammar", _SCRIPT)
assert _spec is not None and _spec.loader is not None
grammar = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(grammar)

SUBCOMMANDS = grammar.commands(build_parser())  # without groups (pinocal ros: test_ros_cli.py)
FLAGS = ("--out", "--force", "--quiet", "--seed", "--robot", "--urdf", "--frame", "--offset",
         "--error-model")  # fmt: skip
#: Pairs of options that come together: the n/a reason of the first covers the second.
_PAIRED = {"--urdf": "--robot", "--offset": "--frame"}
HELP = {
    "--force": arguments.FORCE_HELP,
    "--quiet": arguments.QUIET_HELP,
    "--robot": arguments.ROBOT_HELP,
    "--urdf": arguments.URDF_HELP,
    "--frame": arguments.FRAME_HELP,
    "--offset": arguments.OFFSET_HELP,
}
#: The namespace attribute of each shared option: the same in every subcommand.
DEST = {"--frame": "camera_frame", "--offset": "camera_offset", "--out": None, "--seed": "seed"}


def applies(name: str, flag: str) -> bool:
    """Whether subcommand ``name`` must have ``flag`` (else cli_grammar says why not)."""
    return (name, _PAIRED.get(flag, flag)) not in grammar.NOT_APPLICABLE


def test_every_subcommand_is_in_the_grammar():
    assert {"demo", "view", "simulate", "calibrate", "plan", "detect"} <= set(SUBCOMMANDS)
    assert {"--seed", "--robot", "--error-model"} == {
        flag for name, flag in grammar.NOT_APPLICABLE if name in SUBCOMMANDS and flag != "--frame"
    }  # --out, --force and --quiet are everywhere


@pytest.mark.parametrize("flag", FLAGS)
def test_shared_option_present_where_it_applies_with_one_meaning(flag):
    for name, parser in SUBCOMMANDS.items():
        action = grammar.option(parser, flag)
        if not applies(name, flag):
            assert action is None, f"{name} has {flag} but cli_grammar says it does not apply"
            continue
        assert action is not None, f"{name} has no {flag}"
        if flag in HELP:
            assert action.help == HELP[flag], f"{name} {flag}"
        if flag == "--quiet":
            assert "-q" in action.option_strings
        if flag == "--seed":
            assert action.help.startswith(arguments.SEED_HELP) and action.default == 0
            assert action.type is int
        if DEST.get(flag):
            assert action.dest == DEST[flag], f"{name} {flag}"


def test_error_model_offers_the_same_levels_in_the_same_words():
    for name in [n for n in SUBCOMMANDS if applies(n, "--error-model")]:
        action = grammar.option(SUBCOMMANDS[name], "--error-model")
        levels = [c for c in action.choices if c != "auto"]
        assert levels == ["frames", "offsets", "dh", "generic"], name
        for level in levels:
            assert f"{level} ({arguments.LEVEL_WORDS[level]}" in action.help, (name, level)


def test_the_table_has_no_missing_or_different_option():
    table = grammar.rows()
    assert [row[0] for row in table] == list(SUBCOMMANDS)
    text = grammar.markdown(table)
    assert "MISSING" not in text and "DIFFERENT" not in text and "other error" not in text


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_a_wrong_flag_is_one_line_and_where_the_usage_is(name, capsys):
    # a flag like no other (--no-such-flag is close to check's --no-log: "did you mean" then)
    argv = [name, *grammar.required_argv(SUBCOMMANDS[name]), "--xyzzy-plugh"]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [
        f"pinocal {name}: error: unrecognized arguments: --xyzzy-plugh",
        f"see 'pinocal {name} --help'",
    ]


def test_a_wrong_top_level_flag_names_the_top_level(capsys):
    with pytest.raises(SystemExit):
        main(["--no-such-flag", "demo"])
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "pinocal: error: unrecognized arguments: --no-such-flag",
        "see 'pinocal --help'",
    ]


@pytest.mark.parametrize(
    ("argv", "hint"),
    [
        (["simulate", "--robot", "ur5", "--out", "x.csv", "--noise_mm", "1"], "--noise-mm"),
        (
            ["calibrate", "--robot", "ur5", "--data", "d.csv", "--out", "o", "--nosie-mm=1"],
            "--noise-mm",
        ),
        (["calibrate", "--robot", "ur5", "--data", "d.csv", "--error-model", "genric"], "generic"),
        (["calibrat", "--robot", "ur5"], "calibrate"),
    ],
)
def test_a_mistyped_flag_or_choice_gets_did_you_mean(argv, hint, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    first, second = capsys.readouterr().err.splitlines()
    assert first.endswith(f"(did you mean {hint}?)") and second.startswith("see 'pinocal")


def test_log_lines_name_the_command_not_internal_modules(tmp_path):
    """A warning of the library, as a user reads it from the command (a subprocess: pytest's
    own logging handler would hide the format)."""
    import subprocess
    import sys

    argv = ["simulate", "--robot", "tiago", "--n-poses", "3", "--out", str(tmp_path / "d.csv")]
    run = subprocess.run(
        [sys.executable, "-m", "pinocal.cli", *argv], capture_output=True, text=True, check=True
    )
    (line,) = [w for w in run.stderr.splitlines() if "warning" in w]
    assert line.startswith("pinocal simulate: warning: tiago branches: measured frame ")
    assert "pinocal.model" not in run.stderr


def _simulate(out: Path, *extra: str) -> list[str]:
    return [*f"simulate --robot ur5 --n-poses 6 --repetitions 1 --out {out}".split(), *extra]


def _plan(out: Path, *extra: str) -> list[str]:
    return [*f"plan --robot ur5 --n-poses 8 --candidates 200 --out {out}".split(), *extra]


def _writers(tmp_path: Path) -> dict[str, tuple[list[str], Path]]:
    """Each writer's command line and one of its outputs (made to exist by the test)."""
    data, t = tmp_path / "data.csv", tmp_path
    assert main(_simulate(data, "-q")) == 0
    pixels = f"--observation pixels --images {t}/shots --target t.json --intrinsics c.yaml"
    detect = f"detect --images {t} --joints j.csv --target t.json --out {t}/det.csv"
    return {
        "simulate": (_simulate(t / "s.csv"), t / "s.truth.json"),
        "simulate --images": (_simulate(t / "px.csv", *pixels.split()), t / "shots" / "0.png"),
        "calibrate": (
            f"calibrate --robot ur5 --data {data} --out {t}/cal".split(),
            t / "cal" / "calibration.json",
        ),
        "plan": (_plan(t / "p.csv"), t / "p.html"),
        "detect": (detect.split(), t / "det_report.json"),
        "view": (f"view {t} --static {t}/v.html".split(), t / "v.html"),
        "demo": (f"demo --out {t}/demo".split(), t / "demo" / "results.json"),
        "example": (f"example talos --out {t}/ex".split(), t / "ex" / "talos_example.md"),
    }


def test_every_writer_refuses_to_overwrite_without_force(tmp_path, capsys):
    t = tmp_path
    writers = _writers(tmp_path)
    if "compensate" in SUBCOMMANDS:
        argv = f"compensate --robot ur5 --calibration c.json --in {t}/q.csv --out {t}/c.csv"
        writers["compensate"] = (argv.split(), tmp_path / "c.csv")
    if "check" in SUBCOMMANDS:
        argv = f"check {t} --data {t}/d.csv --out {t}/check.json"
        writers["check"] = (argv.split(), t / "check.json")
    assert {w.split()[0] for w in writers} == set(SUBCOMMANDS)
    for what, (argv, existing) in writers.items():
        existing.parent.mkdir(parents=True, exist_ok=True)
        existing.write_text("mine")
        capsys.readouterr()
        assert main(argv) == 2, what
        err = capsys.readouterr().err
        assert f"pinocal {argv[0]}: error: " in err and "use --force to overwrite" in err, what
        assert existing.read_text() == "mine", what


def test_force_replaces_and_quiet_prints_nothing(tmp_path, capsys):
    plan = tmp_path / "plan.csv"
    assert main(_plan(plan, "--error-model", "offsets", "-q")) == 0
    page = tmp_path / "plan_scene.html"
    view = f"view {tmp_path}/plan.json --out {page} -q".split()
    for argv in (_plan(plan, "--force", "--quiet"), _simulate(tmp_path / "s.csv", "-q"), view):
        capsys.readouterr()
        assert main(argv) == 0, argv
        assert capsys.readouterr() == ("", ""), argv
    assert json.loads((tmp_path / "plan.json").read_text())["n_poses"] == 8
    page.write_text("old")
    assert main(["view", str(tmp_path / "plan.json"), "--static", str(page), "--force"]) == 0
    assert page.read_text() != "old"


@pytest.mark.parametrize(
    ("argv", "dest", "new"),
    [
        ("simulate --robot ur5 --out x.csv --markers 2", "n_markers", "--n-markers"),
        ("plan --robot ur5 --out x.csv --markers 0,0,0;0,0,0.1", "marker_positions",
         "--marker-positions"),
    ],
)  # fmt: skip
def test_markers_old_spelling_still_works_and_is_noted(argv, dest, new):
    old = build_parser().parse_args(argv.split())
    renamed = build_parser().parse_args(argv.replace("--markers", new).split())
    assert str(getattr(old, dest)) == str(getattr(renamed, dest))
    assert old._deprecated == [f"--markers is deprecated; use {new} (same meaning)"]
    assert not hasattr(renamed, "_deprecated")
