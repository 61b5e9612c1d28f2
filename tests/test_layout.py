"""The folder layout: model/ is pure kinematics, no circle between model/, observations/, fit/.

The import graph comes from ``scripts/import_graph.py``, which parses every module (imports inside
functions and under ``TYPE_CHECKING`` count too).
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import ClassVar

import numpy as np
import pytest

from pinocal.exceptions import InvalidInput, InvalidName
from pinocal.fit.problem import make_kind
from pinocal.observations import KINDS
from pinocal.observations.measurements import Measurements
from pinocal.observations.tool_in_tracker import ToolInTracker

ROOT = Path(__file__).resolve().parent.parent
CORE = {"model", "observations", "fit"}


def _import_graph() -> ModuleType:
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "scripts/import_graph.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["import_graph"] = module  # dataclasses and annotations look their module up
    spec.loader.exec_module(module)
    return module


graph = _import_graph()


def test_model_imports_neither_fit_nor_observations():
    arrows = graph.folder_arrows()
    assert not arrows["model"] & {"fit", "observations"}, graph.module_arrows("model", "fit")


def test_no_circle_through_model_observations_fit():
    """No circle of folders holds any of the three (a circle through another folder counts)."""
    found = [group for group in graph.circles(graph.folder_arrows()) if set(group) & CORE]
    assert found == []


def test_no_circle_between_any_folders():
    """No circle of folders at all (cli, examples, workflows, report, plan included)."""
    assert graph.circles(graph.folder_arrows()) == []


def test_graph_sees_imports_inside_functions(tmp_path):
    """The check can fail: a lazy import from model/ into fit/ is an arrow, and a circle."""
    package = tmp_path / "pinocal"
    for folder in ("model", "fit"):
        (package / folder).mkdir(parents=True)
        (package / folder / "__init__.py").write_text("")
    (package / "__init__.py").write_text("")
    (package / "model" / "a.py").write_text("def f():\n    from pinocal.fit import b\n")
    (package / "fit" / "b.py").write_text("from pinocal.model.a import f\n")
    arrows = graph.folder_arrows(package)
    assert arrows["model"] == {"fit"} and arrows["fit"] == {"model"}
    assert graph.circles(arrows) == [["fit", "model"]]


def test_problem_names_no_kind():
    """fit/problem.py imports no kind module and names no kind class: kinds build themselves."""
    tree = ast.parse((ROOT / "pinocal/fit/problem.py").read_text(encoding="utf-8"))
    imported = {
        node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
    }
    kind_modules = {kind.__module__ for kind in KINDS.values()}
    assert not imported & kind_modules
    names = {node.id for node in ast.walk(tree) if isinstance(node, ast.Name)}
    assert not names & {kind.__name__ for kind in KINDS.values()}


@dataclass(frozen=True)
class _NewKind(ToolInTracker):
    """A new kind: a class (here, a renamed tracker kind) and its entry in KINDS, nothing else."""

    name: ClassVar[str] = "new-kind"


def _poses(n: int) -> Measurements:
    rng = np.random.default_rng(3)
    qs = rng.uniform(-1, 1, (n, 6))
    tMc = np.tile(np.eye(4), (n, 1, 1))
    tMc[:, :3, 3] = rng.normal(0, 0.1, (n, 3))
    return Measurements(qs, tMc, np.ones(n))


def test_a_registered_kind_is_built_by_make_kind(monkeypatch):
    measurements = _poses(4)
    with pytest.raises(InvalidName, match="new-kind"):
        make_kind("new-kind", measurements, "plate")
    monkeypatch.setitem(KINDS, _NewKind.name, _NewKind)
    kind = make_kind("new-kind", measurements, "plate", engine="pinocchio")
    assert type(kind) is _NewKind and kind.engine == "pinocchio"
    assert kind.measurements is measurements
    with pytest.raises(InvalidInput, match="new-kind is fitted with its fixed frame estimated"):
        make_kind("new-kind", measurements, "adjacent")
    with pytest.raises(InvalidName, match="formulation"):
        make_kind("new-kind", measurements, "sideways")


def test_no_argparse_below_cli():
    """Only cli/ parses flags: the jobs and the library take typed options (pinocal.jobs)."""
    found = []
    for path in sorted((ROOT / "pinocal").rglob("*.py")):
        if path.relative_to(ROOT / "pinocal").parts[0] == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                modules = [node.module or ""]
            else:
                continue
            if any(module.split(".")[0] == "argparse" for module in modules):
                found.append(str(path.relative_to(ROOT)))
    assert found == []


#: Each subcommand whose job is a library module (``pinocal/jobs/<job>.py``, a function over a
#: frozen options dataclass) and the CLI module that parses its flags (``pinocal/cli/<cli>.py``).
JOB_MODULES = {
    "calibrate": "calibrate",
    "simulate": "calibrate",
    "compensate": "compensate",
    "plan": "plan",
    "demo": "demo",
    "view": "view",
    "detect": "detect",
    "example": "example",
}


@pytest.mark.parametrize(("job", "cli"), sorted(JOB_MODULES.items()))
def test_each_job_is_a_library_module_its_cli_module_calls(job, cli):
    """The job lives in ``pinocal/jobs/<job>.py`` (no argparse there: the test above) and the
    CLI module of its subcommand imports it: flags parsed into options, the job run, printed."""
    arrows = graph.file_arrows()
    assert (ROOT / "pinocal" / "jobs" / f"{job}.py").is_file()
    assert f"pinocal.jobs.{job}" in arrows[f"pinocal.cli.{cli}"]
    assert not any(m.startswith("pinocal.cli") for m in arrows[f"pinocal.jobs.{job}"])


def test_no_circle_between_files():
    """No module imports one that imports it back (directly or round a longer circle), and no
    circle is left as known: ``fit/problem.py`` <-> ``fit/batch_cost.py``, ``cli/api.py`` <->
    ``cli/calibrate.py`` and ``cli/__init__.py`` <-> ``cli/example.py`` are gone."""
    arrows = graph.file_arrows()
    assert graph.unexpected_file_circles(arrows) == []
    found = {frozenset(group) for group in graph.circles(arrows)}
    assert found == set() and graph.KNOWN_FILE_CIRCLES == {}


def test_fit_imports_nothing_from_simulation():
    """No arrow from fit up to simulation (issue 27 point 3)."""
    arrows = graph.folder_arrows()["fit"]
    assert "simulation" not in arrows, graph.module_arrows("fit", "simulation")


def test_file_graph_sees_a_circle_between_two_files_of_one_folder(tmp_path):
    """The file check can fail: two modules of one folder importing each other (one lazily) are
    a circle, which the folder graph cannot see; ``from package import module`` is an arrow to
    the module, not to the package's ``__init__``."""
    package = tmp_path / "pinocal"
    (package / "fit").mkdir(parents=True)
    for path in (package / "__init__.py", package / "fit" / "__init__.py"):
        path.write_text("")
    (package / "fit" / "a.py").write_text("from pinocal.fit import b\n")
    (package / "fit" / "b.py").write_text("def f():\n    from pinocal.fit.a import g\n")
    (package / "fit" / "c.py").write_text("from pinocal.fit import a\n")
    arrows = graph.file_arrows(package)
    assert arrows["pinocal.fit.c"] == {"pinocal.fit.a"}
    assert graph.circles(graph.folder_arrows(package)) == []
    assert graph.unexpected_file_circles(arrows) == [["pinocal.fit.a", "pinocal.fit.b"]]
