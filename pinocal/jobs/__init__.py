"""The jobs of pinocal, one module each, as Python functions over frozen options dataclasses:
:mod:`pinocal.jobs.simulate` (``pinocal simulate``), :mod:`pinocal.jobs.calibrate`
(``pinocal calibrate``) and :mod:`pinocal.jobs.compensate` (``pinocal compensate``). Each option
is declared once, as a field of a job's options dataclass (:mod:`pinocal.jobs.declare`; the
shared ones in :mod:`pinocal.jobs.base_options`); ``pinocal.cli`` parses flags into those options
and prints, nothing here sees argparse.

Light to import: each job module loads numpy and pinocchio when it runs.
"""
