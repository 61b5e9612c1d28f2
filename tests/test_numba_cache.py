"""numba caches pinocal's kernels in a per-user folder (or NUMBA_CACHE_DIR), never in the package.

Each test runs a compiled kernel in a fresh process on a copy of the package (so that the package
folder starts without cache files, whatever other runs left in the checkout) with HOME and
XDG_CACHE_HOME in a temporary folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import pinocal

pytest.importorskip("numba")

PACKAGE = Path(pinocal.__file__).parent

#: Compiles and runs one small kernel (point_errors) through the engine's lazy import.
KERNEL = """
import numpy as np
import pinocal
from pinocal.model import engine

print(pinocal.__file__)
kernels = engine.compiled_module("pinocal.model.points_numba")
T, W = np.tile(np.eye(4), (2, 1, 1)), np.eye(4)[None]
e = np.empty((2, 3))
kernels.point_errors(T, W, np.array([0, 1]), np.array([0, 0]), np.zeros((1, 3)), np.ones((2, 3)), e)
assert np.array_equal(e, -np.ones((2, 3))), e
print("cache", kernels.point_errors.stats.cache_path)
"""


def _cache_files(folder: Path) -> list[Path]:
    return sorted(p for suffix in ("*.nbi", "*.nbc") for p in folder.rglob(suffix))


@pytest.fixture
def package_copy(tmp_path: Path) -> Path:
    """A copy of the pinocal package without its __pycache__ folders; returns its parent."""
    root = tmp_path / "site"
    shutil.copytree(PACKAGE, root / "pinocal", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _run(root: Path, tmp_path: Path, **env: str) -> subprocess.CompletedProcess[str]:
    environ = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    environ.pop("XDG_CACHE_HOME", None)
    environ.update(HOME=str(tmp_path / "home"), PYTHONPATH=str(root), **env)
    done = subprocess.run(
        [sys.executable, "-c", KERNEL],
        env=environ,
        cwd=tmp_path,  # not the checkout, whose pinocal/ would come first on sys.path
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(str(root / "pinocal")), done.stdout  # the copy was imported
    return done


def test_kernels_cache_in_the_users_cache_folder(package_copy, tmp_path):
    (tmp_path / "home").mkdir()
    _run(package_copy, tmp_path)
    assert not _cache_files(package_copy)
    assert _cache_files(tmp_path / "home" / ".cache" / "pinocal" / "numba")

    xdg = tmp_path / "xdg"
    _run(package_copy, tmp_path, XDG_CACHE_HOME=str(xdg))
    assert not _cache_files(package_copy)
    assert _cache_files(xdg / "pinocal" / "numba")


def test_numba_cache_dir_is_honoured(package_copy, tmp_path):
    (tmp_path / "home").mkdir()
    chosen = tmp_path / "chosen"
    _run(package_copy, tmp_path, NUMBA_CACHE_DIR=str(chosen))
    assert not _cache_files(package_copy)
    assert _cache_files(chosen)
    assert not (tmp_path / "home" / ".cache").exists()


def test_an_unwritable_cache_folder_compiles_without_a_cache(package_copy, tmp_path):
    (tmp_path / "home").mkdir()
    blocker = tmp_path / "a-file"  # a folder cannot be made inside a file, even by root
    blocker.write_text("")
    done = _run(package_copy, tmp_path, XDG_CACHE_HOME=str(blocker))
    assert "cannot write the compiled kernels' cache" in done.stderr
    assert "NUMBA_CACHE_DIR" in done.stderr
    assert not _cache_files(package_copy) and not _cache_files(tmp_path)


def test_importing_pinocal_chooses_no_folder(tmp_path):
    (tmp_path / "home").mkdir()
    code = "import sys, pinocal; assert 'numba' not in sys.modules, 'numba imported'"
    environ = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    environ.pop("XDG_CACHE_HOME", None)
    environ["HOME"] = str(tmp_path / "home")
    subprocess.run([sys.executable, "-c", code], env=environ, cwd=tmp_path, check=True, timeout=120)
    assert not any((tmp_path / "home").iterdir())
