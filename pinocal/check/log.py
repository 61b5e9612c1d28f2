"""The check log: one JSON line per ``pinocal check`` run, in ``DIR/checks.jsonl``.

Each line: ``date`` (UTC, ISO 8601), ``data`` (the file checked), ``n_poses``, the figures
(``position_rms_mm`` and its ``band_position_rms_mm``, ``nominal_position_rms_mm``, angles in
mrad for pose kinds), ``chi2``, ``dof``, ``p_value``, the thresholds, ``verdict`` and, when
drifted, ``cause`` (the likeliest group and its change). Appending never rewrites earlier lines.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from pinocal.exceptions import InvalidInput

log = logging.getLogger(__name__)
LOG_NAME = "checks.jsonl"


def append_entry(folder: str | Path, entry: dict) -> Path:
    """Append ``entry`` as one line to ``folder/checks.jsonl`` (created if absent).

    Raises:
        InvalidInput: The folder is not writable (the message says so).
    """
    path = Path(folder) / LOG_NAME
    line = json.dumps(entry, sort_keys=True) + "\n"
    try:
        with open(path, "a", encoding="utf-8") as handle:  # one write: whole lines only
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())
    except OSError as exc:
        raise InvalidInput(
            f"{path}: cannot append the check log ({exc.strerror}); use --no-log"
        ) from exc
    return path


def read_log(folder: str | Path) -> list[dict]:
    """Every entry of ``folder/checks.jsonl``, oldest first ([] without a log); a line that
    does not parse (a run killed mid-write) is skipped with a warning."""
    path = Path(folder) / LOG_NAME
    if not path.exists():
        return []
    entries = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except ValueError:
            log.warning("%s line %d is not JSON: skipped", path, number)
            continue
        if isinstance(entry, dict):
            entries.append(entry)
    return entries
