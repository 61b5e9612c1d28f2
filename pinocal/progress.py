"""Progress bars for long work (tqdm), silent unless asked for."""

from __future__ import annotations

from typing import Any


class Progress:
    """A thin wrapper over a tqdm bar; ``enabled=False`` makes every call a no-op."""

    def __init__(self, total: int, desc: str, enabled: bool = True):
        self._bar: Any = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, desc=desc, leave=False, dynamic_ncols=True)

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

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
