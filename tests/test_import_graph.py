"""The shape of the code: no import cycles among the packages, no private name imported
from another module, no source file over 400 lines (the developer guide's rules)."""

from __future__ import annotations

import ast
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("autopilot", "gcs", "sim")
SOURCE_DIRS = ("autopilot", "gcs", "sim", "benchmarks", "tests")
MAX_LINES = 400


def source_files() -> list[Path]:
    """Every Python source file of the project's code, benchmarks and tests."""
    return sorted(p for d in SOURCE_DIRS for p in (ROOT / d).rglob("*.py"))


def strongly_connected(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` with more than one node, or with
    a node that imports itself (Tarjan's algorithm, iterative), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work: list[tuple[str, list[str]]] = [(root, sorted(graph[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, successors = work[-1]
            if successors:
                nxt = successors.pop()
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, sorted(graph.get(nxt, ()))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1 or node in graph.get(node, ()):
                    components.append(sorted(component))
    return sorted(components)


def shortest_cycle(graph: Mapping[str, Iterable[str]], component: list[str]) -> list[str]:
    """One shortest cycle through the component's first module, as a path that ends
    where it starts (breadth-first inside the component)."""
    start, inside = component[0], set(component)
    came_from: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for nxt in sorted(graph.get(node, ())):
            if nxt == start:
                path = [node]
                while path[-1] != start:
                    path.append(came_from[path[-1]])
                return [start, *reversed(path[:-1]), start] if node != start else [start, start]
            if nxt in inside and nxt not in came_from:
                came_from[nxt] = node
                queue.append(nxt)
    raise AssertionError(f"no cycle through {start}")  # a component always has one


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (any import, TYPE_CHECKING and
    function-local ones included), as grimp finds them."""
    graph = grimp.build_graph(*PACKAGES, cache_dir=None)
    return {m: set(graph.find_modules_directly_imported_by(m)) for m in graph.modules}


def test_the_cycle_finder_reports_a_cycle_and_its_path():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"}}
    assert strongly_connected(graph) == [["a", "b", "c"], ["e"]]
    assert shortest_cycle(graph, ["a", "b", "c"]) == ["a", "b", "c", "a"]
    assert shortest_cycle(graph, ["e"]) == ["e", "e"]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_among_the_packages():
    graph = import_graph()
    cycles = strongly_connected(graph)
    report = "\n".join(f"  {', '.join(c)}\n    e.g. {' -> '.join(shortest_cycle(graph, c))}"
                       for c in cycles)
    assert not cycles, f"modules that import each other (directly or round a loop):\n{report}"


def private_imports(path: Path, root: Path = ROOT) -> list[str]:
    """``file:line: from module import _name`` (file relative to ``root``) for each
    private name ``path`` imports from another module (a single leading underscore;
    dunders are not private)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.module == "__future__":
            continue
        source = "." * node.level + (node.module or "")
        for alias in node.names:
            if alias.name.startswith("_") and not alias.name.startswith("__"):
                found.append(f"{path.relative_to(root)}:{node.lineno}: "
                             f"from {source} import {alias.name}")
    return found


def test_the_private_import_finder_sees_names_not_dunders_or_aliases(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("from __future__ import annotations\nfrom a import __version__\n"
                      "from a import public as _alias\nfrom .b import x, _hidden\n"
                      "def f():\n    from c import _inner\n")
    assert private_imports(module, tmp_path) == ["m.py:4: from .b import _hidden",
                                       "m.py:6: from c import _inner"]


def test_no_private_name_is_imported_from_another_module():
    found = [line for path in source_files() for line in private_imports(path)]
    report = "\n".join(f"  {line}" for line in found)
    assert not found, f"private names imported across modules (make them public or move " \
                      f"them):\n{report}"


def test_no_source_file_is_over_400_lines():
    long = []
    for path in source_files():
        lines = len(path.read_text(encoding="utf-8").splitlines())
        if lines > MAX_LINES:
            long.append(f"  {path.relative_to(ROOT)}: {lines} lines")
    assert not long, f"source files over {MAX_LINES} lines:\n" + "\n".join(long)
