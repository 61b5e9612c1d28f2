"""Names a package gives from its modules, imported on first use (a module ``__getattr__``).

A package that lists its public names in ``__all__`` and where each comes from in a table keeps
``import`` of it cheap: ``__getattr__, __dir__ = lazy_names(__name__, SOURCES, globals(),
__all__)`` imports a name's module the first time the name is read, then keeps the name in the
package (later reads skip ``__getattr__``). Type checkers read the names from an ``if
TYPE_CHECKING:`` block of plain imports beside it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, MutableMapping, Sequence
from typing import Any


def lazy_names(
    package: str,
    sources: Mapping[str, str],
    namespace: MutableMapping[str, Any],
    public: Sequence[str],
    prefix: str = "",
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of ``package``.

    Args:
        package: The package's name, for the error message.
        sources: Public name -> the module it is defined in (``prefix`` + this).
        namespace: The package's ``globals()``, where a name read once is kept.
        public: The package's ``__all__`` (what ``dir()`` lists beside its globals).
        prefix: Put before each source (e.g. ``"pinocal.jobs."``); empty for full names.
    """

    def __getattr__(name: str) -> Any:  # noqa: ANN401 - any public object
        source = sources.get(name)
        if source is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(prefix + source), name)
        namespace[name] = value  # later look-ups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(public))

    return __getattr__, __dir__
