"""The import graph, drawn from the code: no cycle of any kind, the CLI above everything (docs/architecture.md).

Every ``import`` counts: at module level, inside functions and under ``if TYPE_CHECKING:``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import rsfix

SRC = Path(rsfix.__file__).resolve().parent


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in SRC.rglob("*.py")}


def _imported(name: str, node: ast.AST) -> list[str]:
    """The rsfix modules one import statement of module ``name`` loads (a name imported from a package that is
    not one of its modules counts as the package)."""
    if isinstance(node, ast.Import):
        targets = [a.name for a in node.names]
    else:
        if node.level:
            base = name.split(".") if MODULES[name].name == "__init__.py" else name.split(".")[:-1]
            base = base[:len(base) - (node.level - 1)]
            where = ".".join(base + ([node.module] if node.module else []))
        else:
            where = node.module or ""
        targets = [f"{where}.{a.name}" if f"{where}.{a.name}" in MODULES else where for a in node.names]
    out = []
    for t in targets:
        while t and t not in MODULES and "." in t:
            t = t.rsplit(".", 1)[0]
        if t in MODULES and t != name:
            out.append(t)
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the rsfix modules it imports, anywhere in its code."""
    graph = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        graph[name] = {t for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
                       for t in _imported(name, n)}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_cycles_are_found():
    """The checker itself: a made-up graph with one cycle of three and a self-contained tail."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_in_function_and_type_only_imports():
    graph = import_graph()
    assert "rsfix.errors" in graph["rsfix.options"]
    assert "rsfix._cli.main" in graph["rsfix._cli.entry"]  # an import inside main()
    assert "rsfix.still" in graph["rsfix"]  # under TYPE_CHECKING


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_nothing_in_the_library_imports_the_cli():
    cli = ("rsfix._cli", "rsfix.__main__")  # ``python -m rsfix`` is the command line
    bad = sorted(m for m, deps in import_graph().items()
                 if not m.startswith(cli) and any(d.startswith("rsfix._cli") for d in deps))
    assert bad == []


def test_the_library_imports_modules_not_packages():
    """Inside the library a module imports other modules, never a package's ``__init__`` (the CLI may import
    ``rsfix`` itself for its version)."""
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    bad = sorted((m, d) for m, deps in import_graph().items() if m not in packages and not m.startswith("rsfix._cli")
                 for d in deps & packages)
    assert bad == []
