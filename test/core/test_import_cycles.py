"""No import cycle between the project's modules, counting imports at any depth of a file.

An import inside a function runs only when the function is called, so a cycle held open
that way hides from the import-time check of ``test_layering.py``; this test reads every
``import`` statement of every module of ``repatt_ros`` and ``sim_world`` (top level,
functions, ``TYPE_CHECKING`` blocks alike) from the source, builds the graph module ->
module, and fails naming each strongly connected set of modules with one cycle through it.

``from package import name`` counts as an import of ``package.name`` where that is a
module, else of ``package``.  Importing a module also runs its packages' ``__init__``;
those implied edges are not counted (a package that imports its own submodules is not a
cycle Python cannot load).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("repatt_ros", "sim_world")


def modules_of(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under the project's packages in ``root``."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str | None:
    """Return the absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if not node.level:
        return node.module
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(root: Path) -> dict[str, set[str]]:
    """Map each module to the project modules its import statements name, at any depth of the file."""
    mods = modules_of(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, mod, is_package)
                if base:
                    targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]
            for t in targets:
                while t and t not in mods:          # ``import a.b.c`` of a name inside a module
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    graph[mod].add(t)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (``[a, b, ..., a]``) per strongly connected set of two or more modules (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def connect(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(_one_cycle(graph, sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def _one_cycle(graph, comp: list[str]) -> list[str]:
    """Return a shortest path from ``comp[0]`` back to itself inside the component (breadth first)."""
    inside, start = set(comp), comp[0]
    prev, frontier = {start: None}, [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & inside):
                if w == start:              # the path start -> ... -> v, then back to start
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return path[::-1] + [start]
                if w not in prev:
                    prev[w] = v
                    nxt.append(w)
        frontier = nxt
    return comp


def test_no_import_cycle_in_the_project():
    found = cycles(import_graph(ROOT))
    assert not found, "import cycles:\n" + "\n".join(" -> ".join(c) for c in found)


def test_the_graph_sees_the_imports_it_must():
    """Positive controls: top-level, nested and ``from package import module`` edges are found."""
    graph = import_graph(ROOT)
    assert "repatt_ros.core.gradient_filter" in graph["repatt_ros.core.policy"]
    assert "sim_world.engine.kernels" in graph["sim_world.engine.simulation"]
    assert len(graph) > 100


def test_a_cycle_through_a_function_level_import_is_found(tmp_path):
    pkg = tmp_path / "repatt_ros"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from repatt_ros.sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..c import g\n    return g\n")
    (pkg / "c.py").write_text("import os\n\n\ndef g():\n    import repatt_ros.a\n")
    (tmp_path / "sim_world").mkdir()
    (tmp_path / "sim_world" / "__init__.py").write_text("")
    found = cycles(import_graph(tmp_path))
    assert found == [["repatt_ros.a", "repatt_ros.sub.b", "repatt_ros.c", "repatt_ros.a"]]
