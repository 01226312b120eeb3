"""The package's structure as docs/index.md states it: no import cycle between modules (imports inside functions
counted), and no private name imported from another module. The layers themselves are import-linter's contract
(pyproject.toml, `make lint`)."""

from __future__ import annotations

import ast
from pathlib import Path

import furutalab

ROOT = Path(furutalab.__file__).parent


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:]) if "." in name else Path()
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


def _imports(path: Path) -> list[tuple[str, str, int]]:
    """``(module, name or "", line)`` for every furutalab import in the file, wherever it stands."""
    me = _module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
            if base.split(".")[0] == "furutalab":
                out += [(base, a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names if a.name.split(".")[0] == "furutalab"]
    return out


def _graph() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        me = _module_name(path)
        for base, name, _ in _imports(path):
            target = f"{base}.{name}" if name and _is_module(f"{base}.{name}") else base
            if target != me:
                edges.setdefault(me, set()).add(target)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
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
                found.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles():
    assert _cycles(_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_private_names_across_modules():
    crossing = []
    for path in ROOT.rglob("*.py"):
        me = _module_name(path)
        for base, name, line in _imports(path):
            if name.startswith("_") and not name.startswith("__") and base != me and not _is_module(f"{base}.{name}"):
                crossing.append(f"{path.relative_to(ROOT)}:{line} imports {base}.{name}")
    assert crossing == []


def test_every_package_has_an_init():
    for d in ROOT.rglob("*"):
        if d.is_dir() and any(d.glob("*.py")) and d.name != "__pycache__":
            assert (d / "__init__.py").is_file(), d
