"""The jobs of pinocal, one module each, as Python functions over frozen options dataclasses:
:mod:`pinocal.jobs.simulate` (``pinocal simulate``), :mod:`pinocal.jobs.calibrate`
(``pinocal calibrate``) and :mod:`pinocal.jobs.compensate` (``pinocal compensate``). Their
options are declared once, in :mod:`pinocal.jobs.option_table`; ``pinocal.cli`` parses flags into
those options and prints, nothing here sees argparse.

Light to import: each job module loads numpy and pinocchio when it runs.
"""
