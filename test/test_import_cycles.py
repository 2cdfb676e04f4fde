"""No import cycles between the modules of src/*/: a cycle makes the import order matter and
hides a layering mistake (two modules that each need the other belong together, or a third
module owns what they share).

Static analysis with ``ast``. Every import a module can run counts, also one deferred into a
function body: deferring an import hides a cycle but does not remove it (the function still
needs the other module, and the order of first use decides what breaks). Imports under
``if TYPE_CHECKING:`` never run and do not count.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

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


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_src_has_no_import_cycles():
    modules = find_modules(sorted(p for p in SRC.iterdir() if p.is_dir()))
    assert "poi_chain.genesis" in modules and "arena_sim.tiles" in modules, "the walk found the packages"
    cycles = find_cycles(import_graph(modules))
    assert not cycles, "import cycles in src/:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_a_cycle_through_a_relative_import_is_found_and_named(tmp_path):
    _write(tmp_path / "pkg", {
        "pkg/__init__.py": "",
        "pkg/a.py": "from .b import thing\n",
        "pkg/b.py": "import pkg.c\nthing = 1\n",
        "pkg/c.py": "from pkg import a\n",
        "pkg/d.py": "from . import a\n",  # imports into the cycle, not part of it
    })
    cycles = find_cycles(import_graph(find_modules([tmp_path / "pkg"])))
    assert cycles == [["pkg.a", "pkg.b", "pkg.c", "pkg.a"]]


def test_a_cycle_through_a_package_init_is_found(tmp_path):
    _write(tmp_path / "src", {
        "top/__init__.py": "from .sub import helper\n",
        "top/sub/__init__.py": "from .impl import helper\n",
        "top/sub/impl.py": "from top import CONSTANT\n",
    })
    cycles = find_cycles(import_graph(find_modules([tmp_path / "src"])))
    assert cycles == [["top", "top.sub", "top.sub.impl", "top"]]


@pytest.mark.parametrize("guarded", [
    "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import thing\n",
    "import typing\nif typing.TYPE_CHECKING:\n    from .b import thing\n",
])
def test_imports_under_type_checking_do_not_count(tmp_path, guarded):
    _write(tmp_path / "src", {"pkg/__init__.py": "", "pkg/a.py": guarded, "pkg/b.py": "from .a import f\n"})
    graph = import_graph(find_modules([tmp_path / "src"]))
    assert graph["pkg.b"] == {"pkg.a"} and graph["pkg.a"] == set()
    assert find_cycles(graph) == []


def test_an_import_deferred_into_a_function_still_makes_a_cycle(tmp_path):
    _write(tmp_path / "src", {
        "pkg/__init__.py": "",
        "pkg/a.py": "class A:\n    def f(self):\n        from .b import thing\n        return thing\n",
        "pkg/b.py": "from .a import A\nthing = 1\n",
    })
    assert find_cycles(import_graph(find_modules([tmp_path / "src"]))) == [["pkg.a", "pkg.b", "pkg.a"]]


def test_imports_in_try_and_else_of_type_checking_count(tmp_path):
    _write(tmp_path / "src", {
        "pkg/__init__.py": "",
        "pkg/a.py": "try:\n    from .b import x\nexcept ImportError:\n    pass\n",
        "pkg/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    pass\nelse:\n    from . import a\n",
    })
    assert find_cycles(import_graph(find_modules([tmp_path / "src"]))) == [["pkg.a", "pkg.b", "pkg.a"]]
