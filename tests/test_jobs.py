"""The jobs and their one option table: every option declared once, the parsers and the options
dataclasses built from it, the values checked once with the command's messages."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from pinocal.cli import build_parser
from pinocal.cli.table import values
from pinocal.exceptions import InvalidInput
from pinocal.jobs import option_table
from pinocal.jobs.calibrate import CalibrateOptions
from pinocal.jobs.compensate import CompensateOptions
from pinocal.jobs.keywords import options_from_keywords
from pinocal.jobs.simulate import SimulateOptions

OPTIONS = {
    "calibrate": CalibrateOptions,
    "simulate": SimulateOptions,
    "compensate": CompensateOptions,
}


@pytest.mark.parametrize("job", option_table.JOBS)
def test_each_job_takes_each_name_once_and_each_row_is_well_formed(job):
    rows = option_table.options_of(job)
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


@pytest.mark.parametrize("job", option_table.JOBS)
def test_the_options_dataclass_has_the_tables_fields_and_defaults(job):
    cls = OPTIONS[job]
    fields = {f.name: f for f in dataclasses.fields(cls)}
    table = option_table.defaults(job)
    assert list(fields) != [] and set(fields) == set(table)
    for name, f in fields.items():
        if f.default is dataclasses.MISSING:  # the job's input: required
            assert any(r.required for r in option_table.options_of(job) if r.name == name), name
        else:
            assert f.default == table[name], name


def test_the_table_is_plain_data():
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


@pytest.mark.parametrize("job", option_table.JOBS)
def test_the_parser_has_the_tables_options_in_its_order(job):
    parser = build_parser()._subparsers._group_actions[0].choices[job]  # type: ignore[union-attr]
    dests = [a.dest for a in parser._actions if a.dest != "help"]
    assert dests == [row.name for row in option_table.options_of(job)]
    for row in option_table.options_of(job):
        action = parser._option_string_actions[row.flags[0]]
        assert action.option_strings == list(row.flags) and action.dest == row.name
        assert action.help == row.help.replace("%", "%%")


def test_flags_and_keywords_make_the_same_options(tmp_path):
    argv = (
        "calibrate --robot ur5 --data d.csv --out o --offset 0,0,0.1,0,0,0 --validate a.csv b.csv "
        "--cv 5 --noise-mm 0.5 --payload-kg 1 --payload-com 0,0,0.05 --robust cauchy"
    )
    parsed = CalibrateOptions(**values(build_parser().parse_args(argv.split()), "calibrate"))
    keywords = options_from_keywords(
        CalibrateOptions,
        "calibrate",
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
    parsed = CompensateOptions(**values(build_parser().parse_args(argv.split()), "compensate"))
    keywords = options_from_keywords(
        CompensateOptions,
        "compensate",
        {"urdf": "a.urdf", "camera_offset": "0,0,0.1,0,0,0", "calibration": "c.json",
         "input": "q.csv", "out": "o.csv", "geometry": True, "position_only": True,
         "quiet": True},
    )  # fmt: skip
    assert parsed == keywords and keywords.input == Path("q.csv")
    assert keywords.camera_offset == (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    with pytest.raises(InvalidInput, match="give one of robot= .* or urdf="):
        CompensateOptions(Path("c.json"), Path("q.csv"), Path("o.csv"))
    with pytest.raises(InvalidInput, match="camera_offset: six numbers"):
        CompensateOptions(Path("c.json"), Path("q.csv"), Path("o.csv"), "ur5",
                          camera_offset=(0, 0, 1))  # fmt: skip


def test_unknown_keywords_list_the_valid_ones():
    with pytest.raises(InvalidInput, match="unknown option.*n_pose of simulate; valid: .*n_poses"):
        options_from_keywords(SimulateOptions, "simulate", {"out": "x.csv", "n_pose": 3})
