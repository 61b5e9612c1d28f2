"""The jobs and their options: every option declared once, as a field of its job's options
dataclass; the parsers, the keyword conversion and the grammar table built from those fields; the
values checked once with the command's messages."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path
from typing import ClassVar

import pytest

from pinocal.cli import build_parser
from pinocal.cli.arguments import subcommands
from pinocal.cli.table import CLASS, add_options, values
from pinocal.exceptions import InvalidInput
from pinocal.jobs import option_table
from pinocal.jobs.base_options import OutputOptions, RobotOptions
from pinocal.jobs.calibrate import CalibrateOptions
from pinocal.jobs.compensate import CompensateOptions
from pinocal.jobs.declare import defaults, option, options_of
from pinocal.jobs.keywords import normalise, options_from_keywords
from pinocal.jobs.simulate import SimulateOptions

OPTIONS = {
    "calibrate": CalibrateOptions,
    "simulate": SimulateOptions,
    "compensate": CompensateOptions,
}
_SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "cli_grammar.py"


def _grammar():  # noqa: ANN202 - the script as a module
    spec = importlib.util.spec_from_file_location("cli_grammar", _SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _parser(job: str):  # noqa: ANN202
    return subcommands(build_parser())[job]


@pytest.mark.parametrize("job", OPTIONS)
def test_each_job_takes_each_name_once_and_each_option_is_well_formed(job):
    rows = options_of(OPTIONS[job])
    names = [row.name for row in rows]
    assert len(names) == len(set(names)), names
    flags = [flag for row in rows for flag in row.flags]
    assert len(flags) == len(set(flags)), flags
    for row in rows:
        assert row.kind in option_table.KINDS, row
        assert row.group is None or row.group in option_table.GROUPS, row
        assert set(row.deprecated) <= set(row.flags[1:]), row
        assert row.choices is None or row.default is None or row.default in row.choices, row
        assert row.help and not row.help.endswith("."), row


@pytest.mark.parametrize("job", OPTIONS)
def test_one_declaration_per_option_the_parser_and_the_grammar_read_the_fields(job):
    """A new option is one field: the parser's options, its --help and the grammar table's cells
    are those of the options dataclass's fields, nothing else declares them."""
    cls = OPTIONS[job]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    parser = _parser(job)
    assert parser.get_default(CLASS) is cls
    dests = [a.dest for a in parser._actions if a.dest != "help"]
    assert dests == [row.name for row in options_of(cls)] and set(dests) == set(fields)
    for row in options_of(cls):
        action = parser._option_string_actions[row.flags[0]]
        assert action.option_strings == list(row.flags) and action.dest == row.name
        assert action.help == row.help.replace("%", "%%")
        assert action.required == row.required
        assert row.required or action.default == fields[row.name].default, row.name
        if fields[row.name].default is dataclasses.MISSING:  # the job's input: required
            assert row.required, row.name
    grammar = _grammar()
    declared = grammar.declarations(parser)
    assert set(declared) == {flag for row in options_of(cls) for flag in row.flags}
    assert all(declared[row.flags[0]] is row for row in options_of(cls))
    assert [r[-1] for r in grammar.rows() if r[0] == job] == ["fields"]


def test_a_new_option_is_one_field_in_the_parser_keywords_and_defaults():
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Demo(RobotOptions, OutputOptions):
        job: ClassVar[str] = "demo-job"
        speed_mm_s: float = option("--speed-mm-s", default=2.5, help="speed [mm/s]", unit="mm/s")
        images: tuple[Path, ...] | None = option("--images", default=None, help="image files")
        help_order: ClassVar[tuple[str, ...]] = ("speed_mm_s",)

        def __post_init__(self) -> None:
            normalise(self)

    import argparse

    parser = argparse.ArgumentParser()
    add_options(parser, Demo)
    args = parser.parse_args(["--robot", "ur5", "--speed-mm-s", "3", "--images", "a", "b"])
    made = Demo(**values(args, Demo))
    assert made.speed_mm_s == 3.0 and made.images == (Path("a"), Path("b"))
    assert made == options_from_keywords(Demo, {"robot": "ur5", "speed_mm_s": "3",
                                                "images": ["a", "b"]})  # fmt: skip
    kinds = {row.name: row.kind for row in options_of(Demo)}
    assert kinds["speed_mm_s"] == "float" and kinds["images"] == "paths"
    assert kinds["quiet"] == "flag" and kinds["camera_offset"] == "vector6"
    assert options_of(Demo)[0].name == "speed_mm_s" and defaults(Demo)["speed_mm_s"] == 2.5
    with pytest.raises(InvalidInput, match="unknown option.*speed of demo-job; valid: .*speed_mm"):
        options_from_keywords(Demo, {"speed": 3})


def test_the_kind_is_read_from_the_annotation_text_or_type():
    from pinocal.jobs.declare import _kind

    for text, kind in [("bool", "flag"), ("int | None", "int"), ("None | Path", "path"),
                       ("tuple[Path, ...] | None", "paths"), ("str", "str")]:  # fmt: skip
        assert _kind(text) == kind, text
    assert _kind(Path | None) == "path" and _kind(tuple[Path, ...]) == "paths"
    assert _kind(float) == "float" and _kind(bool | None) == "flag"
    for ambiguous in ("tuple[float, ...]", "int | str", tuple[float, ...], int | str):
        assert _kind(ambiguous) is None, ambiguous


def test_an_undeclared_field_an_ambiguous_kind_or_a_bad_order_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Plain:
        x: int = 0

    @dataclasses.dataclass(frozen=True)
    class Ambiguous:
        pose: tuple[float, ...] | None = option("--pose", default=None, help="a pose")

    @dataclasses.dataclass(frozen=True)
    class Misordered:
        x: int = option("--x", default=0, help="x")
        help_order: ClassVar[tuple[str, ...]] = ("y",)

    with pytest.raises(TypeError, match="field x: not declared"):
        options_of(Plain)
    with pytest.raises(TypeError, match="field pose: give kind="):
        options_of(Ambiguous)
    with pytest.raises(TypeError, match=r"help_order must name fields.*not fields: \['y'\]"):
        options_of(Misordered)


def test_the_record_and_help_texts_are_plain_data():
    import ast

    tree = ast.parse(Path(option_table.__file__).read_text(encoding="utf-8"))
    imported = {
        alias.name.split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    }
    imported |= {(node.module or "").split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom)}  # fmt: skip
    assert imported <= {"__future__", "dataclasses", "typing"}, imported


def test_flags_and_keywords_make_the_same_options(tmp_path):
    argv = (
        "calibrate --robot ur5 --data d.csv --out o --offset 0,0,0.1,0,0,0 --validate a.csv b.csv "
        "--cv 5 --noise-mm 0.5 --payload-kg 1 --payload-com 0,0,0.05 --robust cauchy"
    )
    parsed = CalibrateOptions(**values(build_parser().parse_args(argv.split()), CalibrateOptions))
    keywords = options_from_keywords(
        CalibrateOptions,
        {"data": "d.csv", "robot": "ur5", "out": "o", "camera_offset": [0, 0, 0.1, 0, 0, 0],
         "validate": ["a.csv", "b.csv"], "cv": "5", "noise_mm": 0.5, "payload_kg": 1,
         "payload_com": "0,0,0.05", "robust": "cauchy"},
    )  # fmt: skip
    assert parsed == keywords
    assert keywords.validate == (Path("a.csv"), Path("b.csv")) and keywords.cv == 5
    assert keywords.camera_offset == (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        keywords.cv = 3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"noise_mm": -1}, "--noise-mm and --noise-deg must be >= 0"),
        ({"tolerance_deg": 0}, "--tolerance-mm and --tolerance-deg must be > 0"),
        ({"prior_mm": 1, "prior": "p.json"}, "give --prior FILE or --prior-mm/--prior-deg"),
        ({"prior_deg": -1}, "--prior-mm and --prior-deg must be > 0"),
        ({"payload_com": (0, 0, 1)}, r"--payload-com needs --payload-kg"),
        ({"payload_com": (0, 1)}, "payload_com: three numbers x, y, z expected"),
        ({"target_offset": (0, 0, 1)}, "target_offset: six numbers"),
        ({"method": "pso"}, "--method pso minimises the plain least-squares cost"),
        ({"urdf": "arm.urdf"}, "give one of robot= .* or urdf="),
        ({"compliance": "sometimes"}, "compliance='sometimes' is not valid; choose from auto"),
    ],
)
def test_calibrate_options_are_checked_once_with_the_commands_messages(options, message):
    with pytest.raises(InvalidInput, match=message):
        CalibrateOptions(data=Path("d.csv"), robot="ur5", **options)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"repetitions": 0}, "--repetitions must be at least 1, got 0"),
        ({"noise_deg": -0.1}, "--noise-mm and --noise-deg must be >= 0"),
        ({"n_poses": "many"}, "n_poses='many': not a number"),
        ({"plate": "1,0,0"}, "plate: six numbers"),
    ],
)
def test_simulate_options_are_checked_once_with_the_commands_messages(options, message):
    with pytest.raises(InvalidInput, match=message):
        SimulateOptions(out=Path("d.csv"), robot="ur5", **options)


def test_compensate_flags_and_keywords_make_the_same_checked_options():
    argv = "compensate --urdf a.urdf --offset 0,0,0.1,0,0,0 --calibration c.json --in q.csv "
    argv += "--out o.csv --geometry --position-only -q"
    parsed = CompensateOptions(**values(build_parser().parse_args(argv.split()), CompensateOptions))
    keywords = options_from_keywords(
        CompensateOptions,
        {"urdf": "a.urdf", "camera_offset": "0,0,0.1,0,0,0", "calibration": "c.json",
         "input": "q.csv", "out": "o.csv", "geometry": True, "position_only": True,
         "quiet": True},
    )  # fmt: skip
    assert parsed == keywords and keywords.input == Path("q.csv")
    assert keywords.camera_offset == (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    with pytest.raises(InvalidInput, match="give one of robot= .* or urdf="):
        CompensateOptions(calibration=Path("c.json"), input=Path("q.csv"), out=Path("o.csv"))
    with pytest.raises(InvalidInput, match="camera_offset: six numbers"):
        CompensateOptions(calibration=Path("c.json"), input=Path("q.csv"), out=Path("o.csv"),
                          robot="ur5", camera_offset=(0, 0, 1))  # fmt: skip


def test_unknown_keywords_list_the_valid_ones():
    with pytest.raises(InvalidInput, match="unknown option.*n_pose of simulate; valid: .*n_poses"):
        options_from_keywords(SimulateOptions, {"out": "x.csv", "n_pose": 3})
