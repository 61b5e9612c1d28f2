"""The jobs of pinocal, one module each, as Python functions over frozen options dataclasses:
:mod:`pinocal.jobs.simulate` (``pinocal simulate``), :mod:`pinocal.jobs.calibrate`
(``pinocal calibrate``), :mod:`pinocal.jobs.compensate` (``pinocal compensate``),
:mod:`pinocal.jobs.plan` (``pinocal plan``), :mod:`pinocal.jobs.demo` (``pinocal demo``),
:mod:`pinocal.jobs.view` (``pinocal view``), :mod:`pinocal.jobs.detect` (``pinocal detect``) and
:mod:`pinocal.jobs.example` (``pinocal example``). The options of simulate, calibrate and
compensate are declared once, in :mod:`pinocal.jobs.option_table`; ``pinocal.cli`` parses flags
into those options and prints, nothing here sees argparse.

Light to import: the names below are imported on first use, and each job module loads numpy and
pinocchio when it runs.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# public name -> the module of this package that defines it
_SOURCES = {
    "CalibrateOptions": "calibrate",
    "calibrate_job": "calibrate",
    "SimulateOptions": "simulate",
    "simulate_job": "simulate",
    "CompensateOptions": "compensate",
    "compensate_job": "compensate",
    "PlanOptions": "plan",
    "plan_job": "plan",
    "DemoOptions": "demo",
    "demo_job": "demo",
    "ViewOptions": "view",
    "view_job": "view",
    "DetectOptions": "detect",
    "detect_job": "detect",
    "ExampleOptions": "example",
    "example_job": "example",
}

__all__ = [
    "CalibrateOptions",
    "CompensateOptions",
    "DemoOptions",
    "DetectOptions",
    "ExampleOptions",
    "PlanOptions",
    "SimulateOptions",
    "ViewOptions",
    "calibrate_job",
    "compensate_job",
    "demo_job",
    "detect_job",
    "example_job",
    "plan_job",
    "simulate_job",
    "view_job",
]

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names come from __getattr__
    from pinocal.jobs.calibrate import CalibrateOptions, calibrate_job
    from pinocal.jobs.compensate import CompensateOptions, compensate_job
    from pinocal.jobs.demo import DemoOptions, demo_job
    from pinocal.jobs.detect import DetectOptions, detect_job
    from pinocal.jobs.example import ExampleOptions, example_job
    from pinocal.jobs.plan import PlanOptions, plan_job
    from pinocal.jobs.simulate import SimulateOptions, simulate_job
    from pinocal.jobs.view import ViewOptions, view_job


def __getattr__(name: str) -> Any:  # noqa: ANN401 - a job or its options
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module 'pinocal.jobs' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"pinocal.jobs.{source}"), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
