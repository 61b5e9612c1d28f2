"""Argument types of the command line shared by the subcommands (no numpy until one is parsed)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


def numbers(count: int | None, labels: str = "") -> Callable[[str], np.ndarray]:
    """An argparse type: ``count`` comma-separated finite numbers (any count if None).

    Args:
        count: How many numbers, or None for any.
        labels: What they are, for the messages (e.g. ``"x,y,z,roll,pitch,yaw"``).
    """
    named = f" {labels}" if labels else ""

    def parse(text: str) -> np.ndarray:
        import numpy as np

        try:
            values = np.array([float(v) for v in text.split(",")])
        except ValueError:
            what = f"{count} numbers{named}" if labels else "comma-separated numbers"
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (count is not None and values.shape != (count,)) or not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(
                f"expected {count} finite numbers{named}, got {text!r}"
            )
        return values

    return parse


#: ``x,y,z,roll,pitch,yaw`` [m, rad].
vector6 = numbers(6, "x,y,z,roll,pitch,yaw")
