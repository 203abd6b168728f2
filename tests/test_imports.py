"""The package's import graph, read from its source: no cycle, re-exporting packages.

Every ``import`` and ``from ... import`` statement of ``tsctl/**/*.py`` counts, at module
level or inside a function (lazy imports), under ``if TYPE_CHECKING`` too. Only modules
of tsctl are nodes, so the lazy imports of optional extras (meshcat, matplotlib, toppra)
are not edges. ``from package import name`` is an edge to ``package.name`` when that is
a module, else to the package's ``__init__``.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "tsctl"


def modules(root: Path = PACKAGE) -> dict[str, tuple[Path, bool]]:
    """Dotted module name → (file, is a package ``__init__``), for every file under ``root``."""
    out = {}
    for file in sorted(root.rglob("*.py")):
        parts = list(file.relative_to(root.parent).with_suffix("").parts)
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (file, package)
    return out


def _targets(node: ast.Import | ast.ImportFrom, package: str, known: set[str]) -> set[str]:
    """The tsctl modules one import statement imports, in a module of ``package``."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names if alias.name in known}
    if node.level:
        parts = package.split(".")
        base = parts[:len(parts) - node.level + 1]
        source = ".".join(base + ([node.module] if node.module else []))
    else:
        source = node.module or ""
    found = set()
    for alias in node.names:
        submodule = f"{source}.{alias.name}"
        if submodule in known:
            found.add(submodule)
        elif source in known:
            found.add(source)
    return found


def _parents(target: str, importer: str, root: str) -> set[str]:
    """The packages Python initialises to import ``target`` from ``importer``.

    Every parent package of ``target`` runs its ``__init__`` first, but for the root
    package and the packages that hold ``importer`` (already initialised when it runs).
    """
    parts = target.split(".")
    parents = {".".join(parts[:k]) for k in range(2, len(parts))}
    return {p for p in parents if p != root and not (importer == p
                                                     or importer.startswith(p + "."))}


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module → the tsctl modules it imports anywhere in its source.

    An import of ``a.b.c`` is an edge to ``a.b.c`` and to its parent package ``a.b``
    (whose ``__init__`` Python runs first, :func:`_parents`): a lazy import of
    ``tsctl.control.x`` from ``tsctl.planning`` runs ``tsctl/control/__init__`` and
    everything it imports.
    """
    mods = modules(root)
    known = set(mods)
    graph = {}
    for name, (file, is_package) in mods.items():
        package = name if is_package else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(file.read_text(), str(file))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges |= _targets(node, package, known)
        for target in list(edges):
            edges |= _parents(target, name, root.name) & known
        graph[name] = edges - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes (first = last), or ``None``."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        state[node] = 2
        path.pop()
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)):
            return cycle
    return None


def test_the_graph_is_read_from_the_source() -> None:
    graph = import_graph()
    assert "tsctl.scenario.spec" in graph["tsctl.scenario.parse"]
    assert "tsctl.scenario.controllers" in graph["tsctl.scenario.parse"]
    assert "tsctl.viewer.scene" in graph["tsctl.viewer.playback"]  # a lazy import
    assert "tsctl.control" in graph["tsctl.scenario.controllers"]  # a package __init__


def test_an_import_of_a_submodule_runs_its_package() -> None:
    """``from ..control.lookahead import X`` in tsctl.planning is an edge to tsctl.control."""
    assert _parents("tsctl.control.lookahead", "tsctl.planning.viable", "tsctl") \
        == {"tsctl.control"}
    assert _parents("tsctl.planning.torque_model", "tsctl.planning.viable", "tsctl") == set()
    graph = import_graph()
    assert "tsctl.planning" in graph["tsctl.control.lookahead_kernels"]  # viable_kernels
    assert "tsctl.control" not in graph["tsctl.control.lookahead"]  # its own package


def test_find_cycle_finds_one() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_scenario_records_import_nothing_above_them() -> None:
    """The records and key tables import only the TOML checks of their own package."""
    graph = import_graph()
    assert {m for m in graph["tsctl.scenario.spec"] if m.startswith("tsctl.scenario")} \
        == {"tsctl.scenario.toml"}


@pytest.mark.parametrize("package", ["tsctl.scenario", "tsctl.viewer"])
def test_subpackage_init_only_reexports(package: str) -> None:
    """The ``__init__`` holds a docstring, imports and a sorted ``__all__`` of them."""
    file = modules()[package][0]
    tree = ast.parse(file.read_text())
    imported: set[str] = set()
    exported: list[str] = []
    for k, node in enumerate(tree.body):
        if isinstance(node, ast.ImportFrom):
            imported |= {alias.asname or alias.name for alias in node.names}
        elif isinstance(node, ast.Assign) and [t.id for t in node.targets
                                               if isinstance(t, ast.Name)] == ["__all__"]:
            exported = list(ast.literal_eval(node.value))
        else:
            assert k == 0 and isinstance(node, ast.Expr), f"{file}: line {node.lineno}"
    assert exported == sorted(exported)
    assert set(exported) == imported


def test_viewer_imports_without_meshcat() -> None:
    """``import tsctl.viewer`` works where meshcat is absent; it is imported when needed."""
    code = ("import sys; sys.modules['meshcat'] = None; import tsctl.viewer; "
            "assert 'meshcat' not in [m for m in sys.modules if sys.modules[m]]")
    subprocess.run([sys.executable, "-c", code], check=True)
