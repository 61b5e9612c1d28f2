"""The jobs of pinocal, one module each, as Python functions over frozen options dataclasses:
:mod:`pinocal.jobs.simulate` (``pinocal simulate``), :mod:`pinocal.jobs.calibrate`
(``pinocal calibrate``), :mod:`pinocal.jobs.compensate` (``pinocal compensate``),
:mod:`pinocal.jobs.plan` (``pinocal plan``), :mod:`pinocal.jobs.demo` (``pinocal demo``),
:mod:`pinocal.jobs.view` (``pinocal view``), :mod:`pinocal.jobs.detect` (``pinocal detect``) and
:mod:`pinocal.jobs.example` (``pinocal example``). Each option is declared once, as a field of a
job's options dataclass (:mod:`pinocal.jobs.declare`; the shared ones in
:mod:`pinocal.jobs.base_options`); ``pinocal.cli`` parses flags into those options and prints,
nothing here sees argparse.

Light to import: the names below are imported on first use, and each job module loads numpy and
pinocchio when it runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pinocal.lazy import lazy_names

# public name -> the module of this package that defines it
_SOURCES = {
    "CalibrateOptions": "calibrate_options",
    "calibrate_job": "calibrate",
    "SimulateOptions": "simulate_options",
    "simulate_job": "simulate",
    "CompensateOptions": "compensate_options",
    "compensate_job": "compensate",
    "PlanOptions": "plan_options",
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
    from pinocal.jobs.calibrate import calibrate_job
    from pinocal.jobs.calibrate_options import CalibrateOptions
    from pinocal.jobs.compensate import compensate_job
    from pinocal.jobs.compensate_options import CompensateOptions
    from pinocal.jobs.demo import DemoOptions, demo_job
    from pinocal.jobs.detect import DetectOptions, detect_job
    from pinocal.jobs.example import ExampleOptions, example_job
    from pinocal.jobs.plan import plan_job
    from pinocal.jobs.plan_options import PlanOptions
    from pinocal.jobs.simulate import simulate_job
    from pinocal.jobs.simulate_options import SimulateOptions
    from pinocal.jobs.view import ViewOptions, view_job


__getattr__, __dir__ = lazy_names(__name__, _SOURCES, globals(), __all__, "pinocal.jobs.")
