"""Progress bars are drawn only on a terminal: redirected stderr gets no carriage-return lines."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import pytest

from pinocal import progress
from pinocal.cli import main


def test_no_bar_unless_stderr_is_a_terminal(monkeypatch, capsys, caplog):
    monkeypatch.setattr(progress, "_stderr_is_terminal", lambda: False)
    with progress.Progress(10, "LM") as bar:
        assert bar._bar is None and not progress._ACTIVE
        bar.update(3, cost=1.0)  # a no-op
        with caplog.at_level(logging.INFO, logger="pinocal.progress"), progress.stage("compiling"):
            pass
    assert "compiling" in caplog.text  # said in the log instead
    assert "\r" not in capsys.readouterr().err


def test_a_bar_on_a_terminal_unless_quiet(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_stderr_is_terminal", lambda: True)
    with progress.Progress(10, "PSO") as bar:
        assert bar._bar is not None and progress._ACTIVE == [bar]
        bar.update(3, cost=1.0)
    assert not progress._ACTIVE and "\r" in capsys.readouterr().err
    with progress.Progress(10, "PSO", enabled=False) as bar:
        assert bar._bar is None


@pytest.mark.slow
def test_redirected_stderr_of_calibrate_has_no_progress_lines(tmp_path):
    data = tmp_path / "d.csv"
    simulate = ["simulate", "--robot", "ur5", "--n-poses", "20", "--repetitions", "2"]
    assert main([*simulate, "--out", str(data)]) == 0
    log = tmp_path / "stderr.log"
    pinocal = Path(sys.executable).parent / "pinocal"  # the installed command
    for method in ("lm", "pso+lm"):  # pso+lm: PSO's bar, then LM's (pso alone: --robust off)
        calibrate = ["calibrate", "--robot", "ur5", "--data", str(data), "--method", method]
        calibrate += ["--max-iterations", "5", "--no-report", "--out", str(tmp_path / method)]
        command = [str(pinocal), *calibrate]
        with log.open("w") as stderr:  # a file, as in `pinocal calibrate ... 2> log`
            done = subprocess.run(command, stderr=stderr, stdout=subprocess.DEVNULL, timeout=300)
        text = log.read_text()
        assert done.returncode == 0, text
        assert "\r" not in text, text[:500]
