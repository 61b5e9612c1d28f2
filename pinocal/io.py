"""Writing outputs safely: atomic files, and output folders that are never silently reused."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from pinocal.exceptions import InvalidInput


def prepare_output_dir(path: str | Path, force: bool = False) -> Path:
    """Create the output folder; refuse a non-empty existing one unless ``force``."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InvalidInput(f"{path}: exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise InvalidInput(
            f"{path}: output folder exists and is not empty; use --force to overwrite"
        )
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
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
