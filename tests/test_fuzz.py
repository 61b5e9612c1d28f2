"""Fuzz tests of the measurement-file reader (hypothesis).

Whatever the file holds, :func:`~pinocal.observations.datafile.read_measurements` and
:func:`~pinocal.observations.datafile.parse_measurements` either return
:class:`~pinocal.observations.measurements.Measurements` or raise
:class:`~pinocal.exceptions.PinocalError`:
never another exception, never a crash.

Inputs: random bytes (raw, after a UTF-8 BOM, and a valid file with random byte edits), and a valid
space-arm file (4 configurations x 2 repetitions) under 1 to 4 random edits each: characters
deleted, inserted or replaced, lines dropped, duplicated or swapped, the header repeated, columns
swapped, cells replaced by NaN, inf, huge, empty or non-numeric text, quaternion components
changed, joints moved out of their limits.

Example counts are deterministic (``derandomize=True``) and fixed by ``max_examples`` in each
test's settings (see MAX_EXAMPLES); every test counts its examples in :data:`EXAMPLES`, and
:func:`test_example_counts` (last in the file) checks and records them. Run with
``pytest --hypothesis-show-statistics`` to see hypothesis's own count.

The three fuzz campaigns (5000 examples, ~14 s CPU) and the count check are in the ``slow``
tier (``pytest -m slow``, which .ci/run runs after the default run); the two example-based
tests stay in the default run.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pinocal.exceptions import PinocalError
from pinocal.model.robot import load_robot
from pinocal.observations.datafile import (
    POSE_COLUMNS,
    format_measurements,
    parse_measurements,
    read_measurements,
)
from pinocal.observations.measurements import Measurements

ROBOT = load_robot("space_arm")
MAX_EXAMPLES = {"random_bytes": 1000, "corrupted_bytes": 1000, "corrupted_text": 3000}
EXAMPLES: Counter[str] = Counter()  # examples run, per test
OUTCOMES: Counter[str] = Counter()  # "parsed" or "rejected", over all tests


def _settings(name: str) -> settings:
    return settings(
        max_examples=MAX_EXAMPLES[name],
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )


def _valid_text() -> str:
    rng = np.random.default_rng(0)
    model = ROBOT.model
    qs = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit, (4, model.nq))
    raw = [
        [pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3)) for _ in range(2)] for _ in qs
    ]
    return format_measurements(qs, raw, ROBOT.joint_names)


VALID = _valid_text()
HEADER = VALID.splitlines()[0].split(",")
TOKENS = (
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e309", "-1e309", "1e308", "-1e308",
    "1e300", "1e-320", "", " ", "abc", '"', '""', "0x10", "1_0", "١٢", "+", "-", ".", "e5",
    "9" * 400, "1" * 25, "-0", "0.5", "2", "3.5", "-7", "1e6", "4503599627370497", "1,2",
)  # fmt: skip
CHARS = st.one_of(st.sampled_from(list(',"\n\r\x00\t ;.-+e0123456789\ufeff')), st.characters())


def outcome(read: Callable[[], Measurements]) -> str:
    """Call the reader: a Measurements or a PinocalError are fine, anything else fails."""
    try:
        data = read()
    except PinocalError:
        OUTCOMES["rejected"] += 1
        return "rejected"
    assert isinstance(data, Measurements)
    assert data.qs.shape == (len(data), ROBOT.model.nq) and data.tMc.shape == (len(data), 4, 4)
    OUTCOMES["parsed"] += 1
    return "parsed"


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory() as name:
        yield Path(name)


def _read_bytes(folder: Path, content: bytes) -> str:
    path = folder / "measurements.csv"
    path.write_bytes(content)
    return outcome(lambda: read_measurements(path, ROBOT))


@pytest.mark.slow  # 1000-3000 examples: a study (pytest -m slow)
@_settings("random_bytes")
@given(content=st.binary(max_size=3000), bom=st.booleans())
def test_random_bytes(folder, content, bom):
    """1000 files of random bytes (some after a UTF-8 BOM): parsed or PinocalError."""
    EXAMPLES["random_bytes"] += 1
    _read_bytes(folder, (b"\xef\xbb\xbf" if bom else b"") + content)


@pytest.mark.slow  # 1000-3000 examples: a study (pytest -m slow)
@_settings("corrupted_bytes")
@given(
    edits=st.lists(
        st.tuples(st.integers(0, len(VALID) - 1), st.binary(min_size=0, max_size=4)),
        min_size=1,
        max_size=4,
    )
)
def test_corrupted_bytes(folder, edits):
    """1000 valid files with random byte edits (invalid UTF-8 too): parsed or PinocalError."""
    EXAMPLES["corrupted_bytes"] += 1
    content = bytearray(VALID.encode())
    for position, replacement in edits:
        content[position : position + 1] = replacement
    _read_bytes(folder, bytes(content))


# --- corruptions of the valid text ---------------------------------------------------------------


def _lines(text: str) -> list[str]:
    return text.split("\n")


def _cells(line: str) -> list[str]:
    return line.split(",")


def delete_char(text: str, i: int, j: int, token: str, char: str) -> str:
    i %= max(len(text), 1)
    return text[:i] + text[i + 1 :]


def insert_char(text: str, i: int, j: int, token: str, char: str) -> str:
    i %= len(text) + 1
    return text[:i] + char + text[i:]


def replace_char(text: str, i: int, j: int, token: str, char: str) -> str:
    i %= max(len(text), 1)
    return text[:i] + char + text[i + 1 :]


def drop_line(text: str, i: int, j: int, token: str, char: str) -> str:
    lines = _lines(text)
    del lines[i % len(lines)]
    return "\n".join(lines)


def duplicate_line(text: str, i: int, j: int, token: str, char: str) -> str:
    lines = _lines(text)
    lines.insert(j % (len(lines) + 1), lines[i % len(lines)])
    return "\n".join(lines)


def swap_lines(text: str, i: int, j: int, token: str, char: str) -> str:
    lines = _lines(text)
    i, j = i % len(lines), j % len(lines)
    lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def repeat_header(text: str, i: int, j: int, token: str, char: str) -> str:
    lines = _lines(text)
    lines.insert(i % (len(lines) + 1), ",".join(HEADER))
    return "\n".join(lines)


def swap_columns(text: str, i: int, j: int, token: str, char: str) -> str:
    """Swap two columns in every line (header included only if i is even)."""
    rows = [_cells(line) for line in _lines(text)]
    width = len(HEADER)
    a, b = i % width, j % width
    for n, row in enumerate(rows):
        if (n > 0 or i % 2 == 0) and max(a, b) < len(row):
            row[a], row[b] = row[b], row[a]
    return "\n".join(",".join(row) for row in rows)


def replace_cell(text: str, i: int, j: int, token: str, char: str) -> str:
    rows = [_cells(line) for line in _lines(text)]
    row = rows[i % len(rows)]
    row[j % len(row)] = token
    return "\n".join(",".join(r) for r in rows)


def _set_column(text: str, row: int, column: str, value: str) -> str:
    rows = [_cells(line) for line in _lines(text)]
    data = [r for r in rows[1:] if len(r) == len(HEADER)]
    if column in HEADER and data:
        data[row % len(data)][HEADER.index(column)] = value
    return "\n".join(",".join(r) for r in rows)


def change_quaternion(text: str, i: int, j: int, token: str, char: str) -> str:
    column = ("qx", "qy", "qz", "qw")[j % 4]
    value = (-1) ** i * (j % 1000) / 997.0 + (i % 7) * 1e-3
    return _set_column(text, i, column, repr(value))


def joint_out_of_limits(text: str, i: int, j: int, token: str, char: str) -> str:
    name = ROBOT.joint_names[j % len(ROBOT.joint_names)]
    upper = ROBOT.model.upperPositionLimit[j % len(ROBOT.joint_names)]
    value = (-1) ** i * (upper + 10.0 ** ((i % 20) - 12))
    return _set_column(text, i, name, repr(value))


def huge_pose(text: str, i: int, j: int, token: str, char: str) -> str:
    column = POSE_COLUMNS[j % len(POSE_COLUMNS)]
    return _set_column(text, i, column, ("1e308", "-1e308", "1e300", "1e-300", token)[i % 5])


EDITS = (
    delete_char, insert_char, replace_char, drop_line, duplicate_line, swap_lines, repeat_header,
    swap_columns, replace_cell, change_quaternion, joint_out_of_limits, huge_pose,
)  # fmt: skip
EDIT = st.tuples(
    st.sampled_from(EDITS),
    st.integers(0, 10_000),
    st.integers(0, 10_000),
    st.sampled_from(TOKENS) | st.text(max_size=8),
    CHARS,
)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # norm of 1e308s
@pytest.mark.slow  # 1000-3000 examples: a study (pytest -m slow)
@_settings("corrupted_text")
@given(edits=st.lists(EDIT, min_size=1, max_size=4))
def test_corrupted_text(edits):
    """3000 valid texts under 1-4 random edits: parsed or PinocalError, never anything else."""
    EXAMPLES["corrupted_text"] += 1
    text = VALID
    for edit, i, j, token, char in edits:
        text = edit(text, i, j, token, char)
    outcome(lambda: parse_measurements(text, ROBOT, "fuzz.csv"))


def test_valid_file_parses():
    """The file the corruptions start from is valid (4 configurations x 2 repetitions)."""
    data = parse_measurements(VALID, ROBOT)
    assert len(data) == 4 and list(data.repetitions) == [2, 2, 2, 2]


HUGE_REPEAT = (
    "pose,joint1,joint2,joint3,joint4,joint5,joint6,x,y,z,qx,qy,qz,qw\n"
    "0,0,0,0,0,0,0,1e308,0,0,0.42624312729318814,0.04435353442251963,-0.35077133880090877,"
    "0.8326518049553315\n"
    "0,0,0,0,0,0,0,0,0,0,-0.48222471497467645,-0.09990869183697292,-0.07605076480865815,"
    "0.8670028020341313\n"
    "1,0.1,0,0,0,0,0,0,0,0,0,0,0,1\n"
)


def test_parsed_measurements_are_finite():
    """A file that parses gives finite configurations and poses (found by the fuzz tests)."""
    try:
        data = parse_measurements(HUGE_REPEAT, ROBOT, "huge.csv")
    except PinocalError:
        return
    assert np.isfinite(data.qs).all() and np.isfinite(data.tMc).all()


@pytest.mark.slow  # with the fuzz tests it counts (they run in the slow tier)
def test_example_counts(check_example_counts):
    """Each fuzz test that ran in this session ran exactly its max_examples examples."""
    print(f"outcomes: {dict(OUTCOMES)}")
    check_example_counts(EXAMPLES, MAX_EXAMPLES, "fuzz")
