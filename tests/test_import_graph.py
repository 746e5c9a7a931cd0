"""No module of the pericem package imports itself through others (issue 29).

Builds the import graph of ``python/pericem`` from the source with ``ast``: every
``import`` and ``from ... import`` statement, at the top of a module or inside a
function, class or ``if`` (``TYPE_CHECKING`` blocks included), with relative imports
resolved against the importing module. ``from pkg import name`` counts as an edge to
``pkg.name`` when that is a module, else to ``pkg``. An edge to a package stands for its
``__init__`` only; importing ``pkg.mod`` also runs ``pkg/__init__``, which is left out
(a package that imports its own modules would otherwise loop with each of them).
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG_DIR = Path(__file__).resolve().parent.parent / "python" / "pericem"


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every .py file under the package."""
    mods = {}
    for path in sorted(PKG_DIR.rglob("*.py")):
        parts = list(path.relative_to(PKG_DIR.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = path
    return mods


def _is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def _resolve(module: str | None, level: int, importer: str, mods: dict[str, Path]) -> str:
    """The absolute name a (possibly relative) ``from`` import refers to."""
    if level == 0:
        return module or ""
    base = importer.split(".")
    if not _is_package(importer, mods):
        base = base[:-1]  # a module's relative imports start at its package
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _targets(name: str, mods: dict[str, Path]) -> list[str]:
    """The package modules ``name`` stands for: itself, else its nearest enclosing module."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return [name] if name else []


def import_graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for importer, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node.module, node.level, importer, mods)
                for alias in node.names:
                    sub = f"{base}.{alias.name}" if base else alias.name
                    names.append(sub if sub in mods else base)
            for target_name in names:
                for target in _targets(target_name, mods):
                    if target != importer:
                        graph[importer].add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as [a, b, ..., a], or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1 on the current path, 2 finished
    for root in sorted(graph):
        if root in state:
            continue
        path = [root]
        state[root] = 1
        stack = [iter(sorted(graph[root]))]
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph[nxt])))
    return None


def test_graph_sees_the_package() -> None:
    graph = import_graph()
    assert "pericem.cli" in graph and "pericem.studies.analysis" in graph
    assert sum(len(v) for v in graph.values()) > 50  # the parser found the imports


def test_find_cycle_reports_a_loop() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])
