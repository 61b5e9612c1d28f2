"""Progress bars for long work (tqdm), silent unless asked for and drawn only where they can be.

A bar redraws itself with carriage returns: on a terminal that is one line updating in place, in
a redirected stderr (``2> log``, CI output) it is a line of junk per update. So bars are shown
only when stderr is a terminal, or in a Jupyter kernel (where ``tqdm.auto`` draws a widget).
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

log = logging.getLogger(__name__)

#: Bars being shown, innermost last: :func:`stage` writes on them.
_ACTIVE: list[Progress] = []


def _stderr_is_terminal() -> bool:
    """Whether ``sys.stderr`` (where tqdm draws) is a terminal."""
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):  # a stream without isatty, or closed
        return False


def _in_notebook() -> bool:
    """Whether ``tqdm.auto`` draws widgets here (a Jupyter kernel with ipywidgets), not text."""
    if "IPython" not in sys.modules:  # spares the import of tqdm in a plain process
        return False
    from tqdm import autonotebook, std

    return autonotebook.tqdm is not std.tqdm


class Progress:
    """A thin wrapper over a tqdm bar; every call is a no-op when there is no bar.

    Args:
        total: Number of steps.
        desc: The bar's label.
        enabled: Whether a bar is wanted (False for ``--quiet``); even then, it is drawn only on
            a terminal or in a notebook.
    """

    def __init__(self, total: int, desc: str, enabled: bool = True):
        self._bar: Any = None
        self._desc = desc
        if enabled and (_stderr_is_terminal() or _in_notebook()):
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, desc=desc, leave=False, dynamic_ncols=True)
            _ACTIVE.append(self)

    def update(self, n: int = 1, **postfix: float) -> None:
        """Advance by n steps and show the given figures."""
        if self._bar is not None:
            self._bar.update(n)
            if postfix:
                self._bar.set_postfix({k: f"{v:.3g}" for k, v in postfix.items()}, refresh=False)

    def close(self) -> None:
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
            if self in _ACTIVE:
                _ACTIVE.remove(self)

    def _show(self, message: str) -> None:
        self._bar.set_description_str(f"{self._desc}: {message}")

    def _restart_clock(self) -> None:
        """Forget the time spent so far, so that the rate and ETA measure the work alone."""
        bar = self._bar
        bar.set_description_str(self._desc, refresh=False)
        bar.start_t = bar.last_print_t = bar._time()
        bar.last_print_n = bar.n
        bar.refresh()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextmanager
def stage(message: str) -> Iterator[None]:
    """Say what a one-off wait is (e.g. ``compiling kernels (first run only)``).

    On the bars being shown, the message replaces the misleading rate while the block runs, and
    their clocks restart after it; with no bar, the message is logged (INFO).
    """
    bars = [progress for progress in _ACTIVE if progress._bar is not None]
    if not bars:
        log.info("%s", message)
    for progress in bars:
        progress._show(message)
    try:
        yield
    finally:
        for progress in bars:
            progress._restart_clock()
