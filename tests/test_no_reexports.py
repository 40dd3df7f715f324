"""No re-export shims: a project name is imported from the module that defines it (or a
package's submodule by name), never through a module that only imports it itself."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("autopilot", "gcs", "sim")
SOURCE_DIRS = ("autopilot", "gcs", "sim", "benchmarks", "tests")


def module_path(module: str, root: Path) -> Path | None:
    base = root / module.replace(".", "/")
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.exists():
            return p
    return None


def defined_names(path: Path) -> set[str]:
    """Top-level names a module binds itself: functions, classes, assignments."""
    out: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            out.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        out.add(n.id)
    return out


def reexport_imports(root: Path = ROOT) -> list[str]:
    """``file:line: from M import N`` where M neither defines N nor has a submodule N."""
    cache: dict[Path, set[str]] = {}
    found = []
    for path in sorted(p for d in SOURCE_DIRS for p in (root / d).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                    and node.module.split(".")[0] in PACKAGES):
                continue
            target = module_path(node.module, root)
            if target is None:
                continue
            names = cache.setdefault(target, defined_names(target))
            for alias in node.names:
                if alias.name in names or module_path(f"{node.module}.{alias.name}", root):
                    continue
                found.append(f"{path.relative_to(root)}:{node.lineno}: from {node.module} "
                             f"import {alias.name}")
    return found


def test_names_are_imported_from_where_they_are_defined():
    assert reexport_imports() == []


def test_the_check_sees_a_reexport(tmp_path):
    pkg = tmp_path / "autopilot"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("X = 1\n")
    (pkg / "b.py").write_text("from autopilot.a import X\n")
    (pkg / "c.py").write_text("from autopilot.b import X\nfrom autopilot.a import X\n")
    assert reexport_imports(tmp_path) == ["autopilot/c.py:1: from autopilot.b import X"]
