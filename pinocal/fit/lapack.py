"""Two LAPACK routines as scipy.linalg calls them, without scipy.linalg's import.

Importing ``scipy.linalg`` costs ~0.25 s (its array-API layer walks numpy's namespace, which loads
``numpy.f2py``): a quarter of a small calibration's wall time. A fit needs two of its routines:
``dgeqp3``, QR with column pivoting (the identifiability analysis, the parameter path), and
``dposv``, a Cholesky solve (each Levenberg-Marquardt step). Both are scipy's own f2py wrappers
(``scipy.linalg._flapack``), loaded here alone (~5 ms; it is then in ``sys.modules``, and
``scipy.linalg`` uses it if imported later) and called as ``scipy.linalg.qr`` and
``scipy.linalg.lapack.dposv`` call them, so the results are the same, bit for bit
(``tests/test_lapack.py``). If scipy's layout ever differs, ``scipy.linalg`` is imported instead.
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np


@functools.cache
def flapack() -> ModuleType:
    """scipy's LAPACK wrappers: ``scipy.linalg._flapack`` (loaded alone unless scipy.linalg is
    loaded already), or ``scipy.linalg.lapack`` where that cannot be done."""
    if "scipy.linalg" in sys.modules:
        import scipy.linalg.lapack

        return scipy.linalg.lapack
    try:
        return _flapack_alone()
    except (ImportError, OSError, StopIteration):
        import scipy.linalg.lapack

        return scipy.linalg.lapack


def _flapack_alone() -> ModuleType:
    """``scipy.linalg._flapack`` loaded from its file, neither scipy nor scipy.linalg imported.

    Raises:
        ImportError: scipy is not where its spec says, or its wrappers lack the routines.
        StopIteration: No ``_flapack`` file in scipy's ``linalg`` folder.
    """
    found = importlib.util.find_spec("scipy")  # where it is, without importing it (~15 ms)
    if found is None or not found.submodule_search_locations:
        raise ImportError("scipy is not a package on the path")
    folder = Path(next(iter(found.submodule_search_locations))) / "linalg"
    name = "scipy.linalg._flapack"
    path = str(next(folder.glob("_flapack.*")))
    loader = importlib.machinery.ExtensionFileLoader(name, path)
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    if spec is None:
        raise ImportError(f"{path}: no module spec")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    if not hasattr(module, "dgeqp3") or not hasattr(module, "dposv"):
        raise ImportError(f"{path} has no dgeqp3 or dposv")
    return module


def pivoted_qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R and the permutation of ``scipy.linalg.qr(a, mode="economic", pivoting=True)``
    (``a[:, perm] = Q R``), without Q.

    Raises:
        ValueError: ``a`` is not 2-D, or has infinite or NaN entries (as scipy raises).
    """
    a1 = np.asarray_chkfinite(a)
    if a1.ndim != 2:
        raise ValueError("expected a 2-D array")
    m, n = a1.shape
    if a1.size == 0:
        return np.empty_like(a1, shape=(min(m, n), n)), np.arange(n, dtype=np.int32)
    overwrite = a1 is not a and a1.base is None  # a copy of the caller's data (scipy's rule)
    geqp3 = flapack().dgeqp3
    work = geqp3(a1, lwork=-1, overwrite_a=overwrite)[-2]  # the optimal work size, first
    qr, jpvt, _, _, info = geqp3(a1, lwork=work[0].real.astype(np.int_), overwrite_a=overwrite)
    if info < 0:
        raise ValueError(f"illegal value in {-info}th argument of internal geqp3")
    return np.triu(qr[:n, :] if m >= n else qr), jpvt - 1


def cholesky_solve(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, int]:
    """``dposv(a, b, lower=True)``: x solving a x = b for a symmetric positive definite a (its
    lower triangle read), and LAPACK's info (> 0: a is not positive definite)."""
    _, x, info = flapack().dposv(a, b, lower=True)
    return x, int(info)
