"""The import graph of pinocal: which folder imports which, and any circle between folders or files.

Every module under ``pinocal/`` is parsed (``ast``), and every ``import`` / ``from ... import`` of a
``pinocal`` module counts, wherever it is written: at module level, inside a function, or under
``if TYPE_CHECKING:`` (an annotation is a dependency too). A module's folder is its first package
below ``pinocal`` (``pinocal/model/error_models/dh.py`` is in ``model``); a top-level module
(``pinocal/io.py``) is its own node (``io``). Arrows within a folder are not shown.

Between files (:func:`file_arrows`), each module is a node; ``from pinocal.fit import problem``
is an arrow to ``pinocal.fit.problem`` (the package's ``__init__`` runs first, but counting it
too would make every package that re-exports its modules a circle with them). A circle between
files is refused unless it is one of :data:`KNOWN_FILE_CIRCLES`, each named with why it is left.

Usage::

    python scripts/import_graph.py            # the arrows, then the circles (none: "no circle")
    python scripts/import_graph.py --check    # exit status 1 on a circle between folders, or
                                              # between files other than the known ones
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections.abc import Iterator
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "pinocal"


def module_name(path: Path, root: Path = PACKAGE) -> str:
    """Dotted name of the module at ``path`` (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def folder(module: str) -> str:
    """The folder (first package below pinocal) that holds ``module``, e.g. ``model``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def runtime_nodes(tree: ast.AST) -> Iterator[ast.AST]:
    """The nodes of ``tree`` that run: every node but those under ``if TYPE_CHECKING:`` (an
    import there is for the type checker only and is never executed, so it makes no arrow)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, ast.If) and _type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def _type_checking(test: ast.expr) -> bool:
    """Whether ``test`` is ``TYPE_CHECKING`` or ``typing.TYPE_CHECKING``."""
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def import_statements(path: Path, root: Path = PACKAGE) -> Iterator[tuple[str, list[str]]]:
    """Each import that runs in the file at ``path``: (module, names), ``import a.b`` as
    (``a.b``, []) and ``from a.b import c, d`` as (``a.b``, [c, d]), relative ones resolved
    against the importing package."""
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in runtime_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            yield from ((alias.name, []) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against the importing package
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            yield base, [alias.name for alias in node.names]


def imported_modules(path: Path, root: Path = PACKAGE) -> Iterator[str]:
    """The pinocal modules that the file at ``path`` imports, anywhere in it."""
    for base, names in import_statements(path, root):
        yield base
        yield from (f"{base}.{name}" for name in names)  # maybe submodules


def file_imports(path: Path, modules: dict[str, Path], root: Path = PACKAGE) -> Iterator[str]:
    """The pinocal modules that the file at ``path`` imports, each import resolved to one module:
    ``from a.b import c`` is ``a.b.c`` if that is a module, else ``a.b``."""
    for base, names in import_statements(path, root):
        if not names:
            yield base
        for name in names:
            sub = f"{base}.{name}"
            yield sub if sub in modules else base


def file_arrows(root: Path = PACKAGE) -> dict[str, set[str]]:
    """For each module, the other pinocal modules it imports (arrows importer -> imported)."""
    modules = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    arrows: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        arrows[name] = {t for t in file_imports(path, modules, root) if t in modules} - {name}
    return arrows


#: Circles between files left on purpose, each with why (``--check`` reports them, and fails
#: on any other). None now: ``pinocal.cli`` <-> ``pinocal.cli.example`` went when main() gave
#: the example subcommand its in-process calibrate instead of the example importing main().
KNOWN_FILE_CIRCLES: dict[frozenset[str], str] = {}


def unexpected_file_circles(arrows: dict[str, set[str]]) -> list[list[str]]:
    """The circles between files that are not :data:`KNOWN_FILE_CIRCLES`."""
    return [group for group in circles(arrows) if frozenset(group) not in KNOWN_FILE_CIRCLES]


def folder_arrows(root: Path = PACKAGE) -> dict[str, set[str]]:
    """For each folder, the other folders its modules import (arrows importer -> imported)."""
    modules = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    arrows: dict[str, set[str]] = {folder(m): set() for m in modules}
    for name, path in modules.items():
        for target in imported_modules(path, root):
            if target in modules and folder(target) != folder(name):
                arrows[folder(name)].add(folder(target))
    return arrows


def module_arrows(source: str, target: str, root: Path = PACKAGE) -> list[tuple[str, str]]:
    """The module-level edges behind the folder arrow ``source -> target``."""
    modules = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    return sorted(
        (name, imported)
        for name, path in modules.items()
        if folder(name) == source
        for imported in set(imported_modules(path, root))
        if imported in modules and folder(imported) == target
    )


def circles(arrows: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of two or more folders (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(arrows.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                group.append(top)
                if top == node:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for node in sorted(arrows):
        if node not in index:
            visit(node)
    return sorted(found)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check",
        action="store_true",
        help="exit 1 on a circle between folders, or between files other than the known ones",
    )
    args = parser.parse_args(argv)
    arrows = folder_arrows()
    for source in sorted(arrows):
        print(f"{source} -> {', '.join(sorted(arrows[source])) or '(nothing)'}")
    found = circles(arrows)
    if not found:
        print("no circle between folders")
    for group in found:
        print(f"circle: {' <-> '.join(group)}")
        for source in group:
            for target in sorted(arrows[source] & set(group)):
                edges = module_arrows(source, target)
                print(f"  {source} -> {target}: " + "; ".join(f"{a} -> {b}" for a, b in edges))
    files = circles(file_arrows())
    unexpected = unexpected_file_circles(file_arrows())
    if not files:
        print("no circle between files")
    for group in files:
        why = KNOWN_FILE_CIRCLES.get(frozenset(group))
        print(f"circle between files: {' <-> '.join(group)}" + (f" (known: {why})" if why else ""))
    return 1 if args.check and (found or unexpected) else 0


if __name__ == "__main__":
    sys.exit(main())
