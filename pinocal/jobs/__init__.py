"""The jobs of pinocal, one module each, as Python functions over frozen options dataclasses:
:mod:`pinocal.jobs.simulate` (``pinocal simulate``) and :mod:`pinocal.jobs.calibrate`
(``pinocal calibrate``). Their options are declared once, in :mod:`pinocal.jobs.option_table`;
``pinocal.cli`` parses flags into those options and prints, nothing here sees argparse.

Light to import: each job module loads numpy and pinocchio when it runs.
"""
