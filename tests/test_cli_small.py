"""Small CLI behaviours: exit codes, --quiet, and the kernel-compilation message."""

import logging
import time

from pinocal import progress
from pinocal.cli import main


class _Vis:
    def url(self):
        return "http://127.0.0.1:7000/static/"


def test_view_exits_130_on_ctrl_c(monkeypatch, capsys, tmp_path):
    from pinocal.report import viewer

    stopped = []
    monkeypatch.setattr(viewer, "load_scene", lambda *args: object())
    monkeypatch.setattr(viewer, "serve", lambda scene, options: _Vis())
    monkeypatch.setattr(viewer, "stop", stopped.append)

    def interrupt(seconds):
        raise KeyboardInterrupt

    monkeypatch.setattr(time, "sleep", interrupt)
    assert main(["view", str(tmp_path)]) == 130
    assert len(stopped) == 1 and "Ctrl-C" in capsys.readouterr().out


def _data(tmp_path):
    data = tmp_path / "d.csv"
    simulate = ["simulate", "--robot", "ur5", "--n-poses", "20", "--repetitions", "1"]
    assert main([*simulate, "--out", str(data)]) == 0
    lines = data.read_text().splitlines()  # an unknown column: a warning without --quiet
    data.write_text("\n".join([lines[0] + ",note"] + [line + ",x" for line in lines[1:]]) + "\n")
    return data


def test_quiet_prints_nothing_but_errors(tmp_path, capsys, caplog):
    data = _data(tmp_path)
    capsys.readouterr()
    calibrate = ["calibrate", "--robot", "ur5", "--data", str(data)]
    assert main([*calibrate, "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "") and not caplog.records
    assert main([*calibrate, "--out", str(tmp_path / "b")]) == 0
    assert "ignoring unknown column(s) note" in caplog.text
    assert main([*calibrate, "--out", str(tmp_path / "b"), "--quiet"]) == 2  # exists: an error
    assert "error:" in capsys.readouterr().err
    assert logging.getLogger("pinocal").level == logging.NOTSET  # restored after each command


def test_stage_replaces_the_eta_then_restarts_the_clock(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_stderr_is_terminal", lambda: True)  # bars only on a terminal
    with progress.Progress(10, "PSO") as bar:
        bar._bar.start_t -= 100.0  # as if 100 s had gone into compiling
        with progress.stage("compiling kernels (first run only)"):
            assert bar._bar.desc == "PSO: compiling kernels (first run only)"
        assert bar._bar.desc == "PSO"
        assert time.time() - bar._bar.start_t < 5
    assert not progress._ACTIVE


def test_stage_without_a_bar_logs(caplog):
    with caplog.at_level(logging.INFO, logger="pinocal.progress"), progress.stage("compiling"):
        pass
    assert "compiling" in caplog.text
