"""Which engine evaluates the kinematics and the pose errors: compiled (numba) or Pinocchio + numpy.

Both give the same poses, errors and Jacobians (to ~1e-15, tested in ``tests/test_compiled.py``);
they differ in what they cost:

- ``numba``: one compiled call for all N configurations (:mod:`pinocal.model.kinematics_numba`,
  :mod:`pinocal.model.lie_numba`): an LM iteration within ~2x of Pinocchio's own FK + kinematic
  regressor from Python (``scripts/lm_floor.py``). But numba's runtime costs ~0.3-0.5 s to start
  in each process (its import and the first call of any kernel), more than it saves on one fit
  of a few hundred configurations;
- ``pinocchio``: Pinocchio per configuration and stacked numpy per kind: no start-up, and
  ~0.3 ms of numpy call overhead per evaluation.

``auto`` (the default) therefore takes numba from :data:`COMPILED_FROM` configurations (or error
rows) on, where one ``pinocal calibrate`` breaks even (``scripts/scale.py``, UR5: the fit of 2,000
configurations took 0.60 s with Pinocchio + numpy and 1.41 s with numba, start-up included; of
10,000, 2.4-3.2 s either way), and Pinocchio + numpy below. That was one fit; plain ``calibrate``
now also fits the model ladder (~10 fits, their checks and leave-one-out errors), so the compiled
kernels pay off earlier: 9,000 UR5 configurations took 13.0 s of CPU with numba against 19.5 s
with Pinocchio + numpy (numba's cache warm; ``scripts/scale.py --stages``), hence 5,000. The first
process in a fresh cache compiles the kernels (tens of seconds, once per user and version).
Long-lived processes that fit many problems (scripts, notebooks, benchmarks, studies) ask for
``numba`` outright.
"""

from __future__ import annotations

import functools
import importlib
import logging
from types import ModuleType

from pinocal.exceptions import InvalidName

logger = logging.getLogger(__name__)

ENGINES = ("auto", "numba", "pinocchio")
#: From this many configurations (or error rows) on, ``auto`` takes the compiled engine.
COMPILED_FROM = 5_000


def check_engine(engine: str) -> str:
    """Return ``engine`` if it is one of :data:`ENGINES`.

    Raises:
        InvalidName: Unknown engine (the message lists the valid ones).
    """
    if engine not in ENGINES:
        raise InvalidName("engine", engine, ENGINES)
    return engine


def use_compiled(engine: str, n: int) -> bool:
    """Whether ``engine`` evaluates n configurations (or error rows) compiled (if numba is
    importable: the callers fall back on Pinocchio + numpy without it, unless ``numba``)."""
    return engine == "numba" or (engine == "auto" and n >= COMPILED_FROM)


@functools.cache
def compiled_module(name: str) -> ModuleType | None:
    """The kernel module ``name`` (e.g. ``pinocal.model.lie_numba``), or None when numba is not
    importable (logged at debug level; the callers then take the numpy path).

    Its kernels cache their compiled code in the user's cache folder, never in the package
    (:mod:`pinocal.model.numba_cache`, chosen when the first kernel module is imported).
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        logger.debug("numba not importable (%s): %s is not used", exc, name)
        return None
