"""``--out`` where a file stands in the way of a folder: one message naming the file, exit 2, and
nothing written (it said ``[Errno 17] File exists: 'afile'``); missing folders are made."""

from __future__ import annotations

import pytest

from pinocal.cli import main


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--robot", "ur5", "--n-poses", "10", "--out", "{blocker}/x.csv"],
        ["calibrate", "--robot", "ur5", "--data", "{data}", "--out", "{blocker}/sub/cal"],
        ["plan", "--robot", "ur5", "--out", "{blocker}/plan.csv"],
    ],
    ids=lambda argv: argv[0],
)
def test_a_file_in_the_way_of_out_is_named(tmp_path, capsys, argv):
    blocker = tmp_path / "afile"
    blocker.write_text("not a folder\n")
    data = tmp_path / "d.csv"
    if argv[0] == "calibrate":
        simulate = ["simulate", "--robot", "ur5", "--n-poses", "12", "--out", str(data), "-q"]
        assert main(simulate) == 0
    capsys.readouterr()
    given = [a.format(blocker=blocker, data=data) for a in argv]
    assert main([*given, "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{blocker}: exists and is not a folder" in err and "Errno" not in err
    assert blocker.read_text() == "not a folder\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["afile"] + (["d.csv", "d.truth.json"] if argv[0] == "calibrate" else [])
    )


def test_missing_folders_of_out_are_made(tmp_path):
    out = tmp_path / "a" / "b" / "x.csv"
    assert main(["simulate", "--robot", "ur5", "--n-poses", "10", "--out", str(out), "-q"]) == 0
    assert out.is_file()
