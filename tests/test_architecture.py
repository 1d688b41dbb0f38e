"""The architecture of docs/architecture.md, checked on the source: ``app -> sim -> planner``
(with ``beamsense``, the facade for Python users, beside app: it reads sim, never the service),
planner free of MuJoCo and of I/O outside ``planner.cache``, and no import cycles between modules.

Imports are read with ``ast`` from every module of the three packages, including imports inside
functions (a late import hides a cycle rather than removing it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("beamsense", "app", "sim", "planner")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {
        _module_name(p): p
        for pkg in PACKAGES
        for p in sorted((ROOT / pkg).rglob("*.py"))
        if "__pycache__" not in p.parts
    }


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Modules of this repo (and third-party top-level names) that ``name`` imports."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base if is_pkg else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            # "from pkg import module" imports the submodule
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def _repo_edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        edges[name] = {m for m in _imports(name, path) if m in MODULES and m != name}
    return edges


def test_layers_point_one_way():
    bad = []
    for name, path in MODULES.items():
        layer = name.split(".")[0]
        for target in _imports(name, path):
            top = target.split(".")[0]
            if layer == "planner" and top in ("sim", "app", "mujoco"):
                bad.append(f"{name} imports {target}")
            if layer in ("sim", "beamsense") and top == "app":
                bad.append(f"{name} imports {target}")
            if layer in ("sim", "app", "planner") and top == "beamsense":
                bad.append(f"{name} imports {target}")
    assert bad == []


def test_planner_does_io_only_in_its_cache():
    io_modules = {"os", "io", "tempfile", "pathlib", "zipfile", "shutil", "pickle"}
    offenders = [
        f"{name} imports {target}"
        for name, path in MODULES.items()
        if name.startswith("planner.") and name != "planner.cache"
        for target in _imports(name, path)
        if target.split(".")[0] in io_modules
    ]
    offenders += [
        f"{name} imports planner.cache"
        for name, path in MODULES.items()
        if name.startswith("planner.") and name != "planner.cache"
        if "planner.cache" in _imports(name, path)
    ]
    assert offenders == []


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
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

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def _without_packages(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """A package's __init__ importing its own submodules (a registry) is not a cycle of jobs:
    drop edges from a module to the package that contains it."""
    return {
        name: {t for t in targets if not name.startswith(t + ".")}
        for name, targets in edges.items()
    }


def test_no_import_cycles():
    assert _cycles(_without_packages(_repo_edges())) == []


@pytest.mark.parametrize(
    "edges, expected",
    [
        ({"a": {"b"}, "b": {"a"}}, [["a", "b"]]),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set()}, []),
    ],
)
def test_the_cycle_finder_finds_cycles(edges, expected):
    assert _cycles(edges) == expected
