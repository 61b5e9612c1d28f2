"""Files: the numbers of the CSV inputs, the poses of the JSON records, and outputs written safely
(atomic files, output folders that are never silently reused)."""

from __future__ import annotations

import contextlib
import contextvars
import csv
import difflib
import functools
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from pinocal.exceptions import InvalidInput

if TYPE_CHECKING:
    import pinocchio as pin

_F = TypeVar("_F", bound=Callable[..., Any])
#: How the option that allows replacing outputs is spelled to whoever called: ``--force`` on the
#: command line, ``force=True`` in the Python API (:func:`speaks_python`).
_FORCE = contextvars.ContextVar("pinocal_force_spelling", default="--force")


def force_option() -> str:
    """``--force``, or ``force=True`` inside a Python API function (:func:`speaks_python`)."""
    return _FORCE.get()


def speaks_python(function: _F) -> _F:
    """Decorate a Python API function: its messages name ``force=True``, not ``--force``."""

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:  # noqa: ANN401
        token = _FORCE.set("force=True")
        try:
            return function(*args, **kwargs)
        finally:
            _FORCE.reset(token)

    return wrapper  # type: ignore[return-value]


def read_text_file(path: str | Path, what: str) -> str:
    """The text of a UTF-8 file (a byte-order mark dropped), e.g. ``what="plan file"``.

    Raises:
        InvalidInput: The file cannot be read, or is not UTF-8 (the message says which).
    """
    try:
        return Path(path).read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read {what} ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"{path}: not a UTF-8 text file (byte {exc.start})") from exc


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 text."""
    return write_bytes_atomic(path, text.encode())


def write_json_atomic(path: str | Path, obj: Any) -> Path:
    """Atomically write JSON (sorted keys are not used: key order is the document's order)."""
    return write_text_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def save_figure_atomic(figure: Any, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure as PNG atomically."""
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
    return write_bytes_atomic(path, buffer.getvalue())


@contextlib.contextmanager
def staged_output_dir(
    path: str | Path, force: bool = False, keep: Sequence[str | Path | None] = ()
) -> Iterator[Path]:
    """Write a whole output folder or nothing.

    Yields a hidden temporary folder beside ``path``; when the block ends normally it becomes
    ``path`` (created, or, with ``force``, replacing the old folder and all it held). On any
    exception, Ctrl-C included, the temporary folder is removed and ``path`` is left as it was.
    The files of ``keep`` (the run's inputs) that lie in the old folder stay, in the new one:
    only what an earlier run wrote goes.
    """
    path = Path(path)
    check_output_dir(path, force)
    make_folders(path.parent, path)
    staging = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent))
    staging.chmod(0o777 & ~_umask())  # mkdtemp makes 0700
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if not path.exists():
        os.replace(staging, path)
        return
    # --force: the old content goes as a whole (no stale file of an earlier run stays beside the
    # new ones); the old folder is moved aside first, so a failure leaves one of the two.
    _carry_inputs(path, staging, keep)
    if Path.cwd().resolve().is_relative_to(path.resolve()):  # the working folder stays put
        for item in path.iterdir():
            shutil.rmtree(item) if item.is_dir() and not item.is_symlink() else item.unlink()
        for item in staging.iterdir():
            os.replace(item, path / item.name)
        staging.rmdir()
        return
    old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
    os.replace(path, old / path.name)
    os.replace(staging, path)
    shutil.rmtree(old, ignore_errors=True)


def _carry_inputs(path: Path, staging: Path, keep: Sequence[str | Path | None]) -> None:
    """Copy the inputs that lie in the old folder ``path`` into ``staging``.

    Raises:
        InvalidInput: An output of the run has an input's name (before anything is moved; the
            staging folder is removed).
    """
    root = path.resolve()
    inside = {Path(p).resolve() for p in keep if p}
    inside = {p for p in inside if p.is_relative_to(root) and p.is_file()}
    for p in inside:
        if (staging / p.relative_to(root)).exists():
            shutil.rmtree(staging, ignore_errors=True)
            raise InvalidInput(f"{p}: an input the run would overwrite; nothing was written")
    for p in inside:  # copies: until the swap, the old folder stays whole
        target = staging / p.relative_to(root)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, target)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def make_folders(folder: str | Path, made_for: str | Path | None = None) -> Path:
    """Make ``folder`` and its missing parents (as ``mkdir -p``), for the file or folder
    ``made_for`` (named in the message; ``folder`` itself if None).

    Raises:
        InvalidInput: A file stands where one of the folders should be (it is named).
    """
    folder = Path(folder)
    _check_ancestors(folder, Path(made_for) if made_for is not None else folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _check_ancestors(folder: Path, made_for: Path) -> None:
    """Raise if a file stands at ``folder`` or one of its parents, where a folder must go."""
    for ancestor in (folder, *folder.parents):
        if ancestor.exists() and not ancestor.is_dir():
            raise InvalidInput(
                f"{ancestor}: exists and is not a folder, so {made_for} cannot be written "
                "there; give another path"
            )


def check_output_dir(path: str | Path, force: bool = False) -> Path:
    """Raise unless ``path`` is absent, an empty folder, or ``force`` is given for a folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InvalidInput(f"{path}: exists and is not a folder")
    _check_ancestors(path.parent, path)
    if path.is_dir() and any(path.iterdir()) and not force:
        raise InvalidInput(
            f"{path}: output folder exists and is not empty; use {force_option()} to overwrite"
        )
    return path


def csv_table(
    text: str, source: str, required: Sequence[str], each: str
) -> tuple[list[str], list[list[str]]]:
    """The header (cells stripped) and the non-blank rows (the header first, as written) of a CSV
    text that must have the columns ``required`` and at least one row after the header.

    Args:
        text: The CSV text.
        source: Where it comes from, for the messages.
        required: Column names that must be in the header.
        each: What one row is, for the message of a file without rows (``one row per pose``).

    Raises:
        InvalidInput: Not CSV, no row after the header, or missing columns (listed with the
            required ones).
    """
    try:
        rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise InvalidInput(f"{source}: not a valid CSV file ({exc})") from exc
    if len(rows) < 2:
        raise InvalidInput(f"{source}: no configurations; expected a header and {each}")
    header = [h.strip() for h in rows[0]]
    check_columns(header, required, source)
    return header, rows


def check_columns(header: Sequence[str], required: Sequence[str], source: str) -> None:
    """Raise unless every ``required`` column is in ``header`` (cells stripped).

    Raises:
        InvalidInput: Naming the missing columns, the closest unknown column for each (a joint
            name mistyped: ``did you mean 'shoulder_pan_jiont' for 'shoulder_pan_joint'?``) and
            the required ones.
    """
    missing = [name for name in required if name not in header]
    if not missing:
        return
    unknown = [h for h in header if h not in required]
    close = {m: difflib.get_close_matches(m, unknown, n=1, cutoff=0.6) for m in missing}
    hints = [f"{c[0]!r} for {m!r}" for m, c in close.items() if c]
    hint = f" (did you mean {', '.join(hints)}?)" if hints else ""
    raise InvalidInput(
        f"{source}: line 1: missing column(s) {', '.join(missing)}{hint}; "
        f"required: {', '.join(required)}"
    )


def parse_number(cell: str, column: str, line: int, source: str) -> float:
    """The finite number in a CSV cell of any pinocal file.

    Raises:
        InvalidInput: Naming the file, line and column: not a number, or not finite.
    """
    cell = cell.strip()
    try:
        value = float(cell)
    except ValueError:
        raise InvalidInput(
            f"{source}: line {line}, column {column!r}: {cell[:30]!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise InvalidInput(f"{source}: line {line}, column {column!r}: {cell!r} is not finite")
    return value


def labelled_pose(T: pin.SE3) -> dict[str, list[float]]:
    """A pose as the JSON records write it: ``{"xyz": [m], "quat_xyzw": [...]}``."""
    import pinocchio as pin  # here: this module is imported before pinocchio is needed

    xyzquat = pin.SE3ToXYZQUAT(T)
    return {"xyz": [float(v) for v in xyzquat[:3]], "quat_xyzw": [float(v) for v in xyzquat[3:]]}


def pose_from_record(value: Any, name: str = "pose") -> pin.SE3:
    """A pose from ``{"xyz": [3], "quat_xyzw": [4]}`` or a 7-vector x, y, z, qx, qy, qz, qw [m]
    (the quaternion normalised).

    Raises:
        InvalidInput: Not one of the two forms, or a value that is not finite.
    """
    import numpy as np
    import pinocchio as pin

    if isinstance(value, dict):
        if not {"xyz", "quat_xyzw"} <= set(value):
            raise InvalidInput(f"{name} must have 'xyz' and 'quat_xyzw'; got {sorted(value)}")
        value = [*value["xyz"], *value["quat_xyzw"]]
    values = np.asarray(value, dtype=float)
    if values.shape != (7,) or not np.all(np.isfinite(values)):
        raise InvalidInput(f"{name} must be 7 numbers x,y,z,qx,qy,qz,qw; got {values}")
    values[3:] /= np.linalg.norm(values[3:])
    return pin.XYZQUATToSE3(values)


def check_outputs(files: Iterable[Path], force: bool) -> None:
    """Refuse (before any work) to replace an existing output file without ``--force``.

    Raises:
        InvalidInput: Naming the first existing file.
    """
    for path in files:
        if path.is_dir():
            raise InvalidInput(f"{path}: is a folder; give a file name")
        if path.exists() and not force:
            raise InvalidInput(f"{path}: exists; use {force_option()} to overwrite")
