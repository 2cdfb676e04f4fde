"""The import graph of the packages under src/*/, by static analysis with ``ast``.

Every import a module can run counts, also one deferred into a function body: deferring an
import hides a dependency but does not remove it. Imports under ``if TYPE_CHECKING:`` never run
and do not count.
"""
from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"


def find_modules(roots: list[Path]) -> dict[str, Path]:
    """Dotted module name -> file, for every package directory (one with ``__init__.py``) in ``roots``."""
    modules: dict[str, Path] = {}
    for root in roots:
        for init in sorted(root.rglob("__init__.py")):
            pkg_dir = init.parent
            parts = pkg_dir.relative_to(root).parts
            if any(p in ("build", "install") or p.endswith(".egg-info") or p.startswith(".") for p in parts):
                continue
            # only packages reachable from a top-level package in root (every parent has __init__.py)
            if not all((root.joinpath(*parts[:i]) / "__init__.py").is_file() for i in range(1, len(parts) + 1)):
                continue
            modules[".".join(parts)] = init
            for py in sorted(pkg_dir.glob("*.py")):
                if py.name != "__init__.py":
                    modules[".".join(parts + (py.stem,))] = py
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runnable_imports(node: ast.AST):
    """The Import/ImportFrom nodes under ``node`` that can run: all but those in the body of an
    ``if TYPE_CHECKING:`` (its ``else`` runs)."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for stmt in child.orelse:
                yield from _runnable_imports(ast.Module(body=[stmt], type_ignores=[]))
        else:
            yield from _runnable_imports(child)


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports.

    ``from pkg import name`` points at ``pkg.name`` when that is a module, else at ``pkg`` (whose
    ``__init__`` defines the name)."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        package = name if is_pkg else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in _runnable_imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                if node.level:
                    base_parts = package.split(".")
                    base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                    base = ".".join(base_parts + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                           for alias in node.names]
            for target in targets:
                # 'import a.b.c' binds and needs a.b.c: the deepest project module named
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    edges.add(target)
        graph[name] = edges
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (a -> ... -> a) per strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = 0

    def strongconnect(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return [_cycle_in(graph, comp) for comp in components]


def _cycle_in(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest cycle through the component's first module (breadth-first inside the component)."""
    members = set(component)
    start = component[0]
    parents: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & members):
                if w == start:  # back at the start: walk the parents from v
                    path = [v]
                    while path[-1] != start:
                        path.append(parents[path[-1]])
                    return [*reversed(path), start]
                if w not in parents:
                    parents[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle through {start} in {component}")  # a component always has one


def src_graph() -> dict[str, set[str]]:
    """The import graph of every package under src/*/."""
    return import_graph(find_modules(sorted(p for p in SRC.iterdir() if p.is_dir())))
