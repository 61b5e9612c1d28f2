"""A pytest plugin that prints each test file's and the slowest tests' CPU seconds (the process's
and its children's), which a loaded machine's wall times hide.

Usage: ``PYTHONPATH=tests .venv/bin/python -m pytest -q -p cpu_times [files]`` (issue 27.6's
before/after figures were measured so).
"""

from __future__ import annotations

import resource
import time

import pytest

_ROWS: list[tuple[float, float, str]] = []  # (CPU s, wall s, test id)


def _cpu_s() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):  # noqa: ANN001, ANN201
    cpu, wall = _cpu_s(), time.perf_counter()
    yield
    _ROWS.append((_cpu_s() - cpu, time.perf_counter() - wall, item.nodeid))


def pytest_terminal_summary(terminalreporter):  # noqa: ANN001, ANN201
    files: dict[str, list[float]] = {}
    for cpu, wall, name in _ROWS:
        row = files.setdefault(name.split("::")[0], [0.0, 0.0, 0])
        row[0], row[1], row[2] = row[0] + cpu, row[1] + wall, row[2] + 1
    write = terminalreporter.write_line
    write(f"== CPU per file (total {sum(r[0] for r in _ROWS):.1f} s cpu) ==")
    for name, (cpu, wall, n) in sorted(files.items(), key=lambda kv: -kv[1][0]):
        write(f"{cpu:8.1f} cpu {wall:8.1f} wall {n:4d}  {name}")
    write("== CPU per test (top 40) ==")
    for cpu, wall, name in sorted(_ROWS, reverse=True)[:40]:
        write(f"{cpu:8.2f} cpu {wall:8.2f} wall  {name}")
