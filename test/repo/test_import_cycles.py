"""No import cycles between the modules of src/*/: a cycle makes the import order matter and
hides a layering mistake (two modules that each need the other belong together, or a third
module owns what they share). The graph (:mod:`import_graph`) counts imports deferred into
functions and leaves out those under ``if TYPE_CHECKING:``.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from import_graph import find_cycles, find_modules, import_graph, src_graph


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_src_has_no_import_cycles():
    graph = src_graph()
    assert {"poi_chain.genesis", "arena_sim.tiles", "epuck_agent.epuck_node"} <= set(graph), "the packages were found"
    cycles = find_cycles(graph)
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


#: experiment_manager's import direction: cli -> sweep -> run -> spec; the live feed, Foxglove and
#: the dashboard read the sweep, never the reverse (a sweep gets them as observers from its caller)
LOWER_LAYERS_MUST_NOT_IMPORT = {
    "experiment_manager.sweep": ("experiment_manager.live", "experiment_manager.dashboard", "experiment_manager.cli"),
    "experiment_manager.run": ("experiment_manager.sweep", "experiment_manager.live", "experiment_manager.dashboard",
                               "experiment_manager.cli"),
    "experiment_manager.spec": ("experiment_manager.run", "experiment_manager.sweep", "experiment_manager.live",
                                "experiment_manager.dashboard", "experiment_manager.cli"),
}


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_experiment_manager_layers_import_downwards_only():
    graph = src_graph()
    assert any(_within(m, "experiment_manager.sweep") for m in graph), "the sweep package was found"
    wrong = sorted((module, target) for module, targets in graph.items() for target in targets
                   for layer, banned in LOWER_LAYERS_MUST_NOT_IMPORT.items()
                   if _within(module, layer) and any(_within(target, b) for b in banned))
    assert not wrong, "imports against the layering:\n" + "\n".join(f"{m} -> {t}" for m, t in wrong)
