"""The grammar of ``pinocal ros capture | compensate | description`` (a group of actions, not a
row of scripts/cli_grammar.py): the shared options come from their one helper."""

import pytest

from pinocal.cli import arguments, build_parser, main

ROS = arguments.subcommands(arguments.subcommands(build_parser())["ros"])


def test_ros_has_its_three_actions():
    assert set(ROS) == {"capture", "compensate", "description"}


def test_capture_uses_the_shared_options():
    parser = ROS["capture"]
    options = parser._option_string_actions
    assert options["--force"].help == arguments.FORCE_HELP
    assert (
        options["--quiet"].help == arguments.QUIET_HELP
        and "-q" in options["--quiet"].option_strings
    )
    assert options["--robot"].help == arguments.ROBOT_HELP
    assert options["--urdf"].help == arguments.URDF_HELP
    assert options["--frame"].help == arguments.FRAME_HELP
    assert options["--offset"].help == arguments.OFFSET_HELP
    assert options["--seed"].default == 0 and options["--seed"].help.startswith(arguments.SEED_HELP)
    assert options["--out"].required


@pytest.mark.parametrize("name", ["compensate", "description"])
def test_the_nodes_write_nothing_and_are_quiet_on_request(name):
    options = ROS[name]._option_string_actions
    assert "--out" not in options and "--force" not in options  # nodes: nothing written
    assert options["--quiet"].help == arguments.QUIET_HELP


def test_a_wrong_flag_names_the_action_and_its_help(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["ros", "description", "x", "--no-such-flag"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("pinocal ros description: error: ") and "--no-such-flag" in err
    assert "see 'pinocal ros description --help'" in err  # the action's help, one line


def test_description_of_a_folder_without_calibration_exits_2(tmp_path, capsys):
    assert main(["ros", "description", str(tmp_path)]) == 2
    assert "calibration.json" in capsys.readouterr().err


def test_a_plan_row_beyond_the_limits_exits_2_before_any_ros(tmp_path, capsys):
    from pinocal.model.robot import load_robot

    names = load_robot("ur5").joint_names
    plan = tmp_path / "plan.csv"
    plan.write_text("pose," + ",".join(names) + "\n0," + ",".join(["9.5"] * len(names)) + "\n")
    argv = ["ros", "capture", "--plan", str(plan), "--out", str(tmp_path / "d.csv"), "--robot"]
    assert main([*argv, "ur5", "--command", "/arm/joint_trajectory"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pinocal ros: error: ") and "outside the URDF limits" in err
    assert not (tmp_path / "d.csv").exists()
