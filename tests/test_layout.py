"""The house: one subpackage per layer, no module-level import cycle, small files, and
the source cites pages of docs/, never files outside the repository."""

from __future__ import annotations

import ast
import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "tripart"
LAYERS = ("core", "partitions", "refinement", "geometry", "io", "analysis", "study", "paper", "cli")


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module(p): p for p in SRC.rglob("*.py")}


def _imports(name: str, path: Path) -> set[str]:
    """Modules of tripart that ``name`` imports when it is imported (module level, outside
    ``if TYPE_CHECKING``); importing ``a.b`` is counted as importing ``a.b`` only."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If):
            if "TYPE_CHECKING" in ast.dump(node.test):
                continue
            body = node.body + node.orelse
        elif isinstance(node, ast.Try):
            body = node.body
        else:
            body = [node]
        for n in body:
            if isinstance(n, ast.ImportFrom):
                base = package.split(".")
                if n.level:
                    base = base[: len(base) - (n.level - 1)]
                    target = ".".join(base + ([n.module] if n.module else []))
                else:
                    target = n.module or ""
                for a in n.names:
                    full = f"{target}.{a.name}"
                    out.add(full if full in MODULES else target)
            elif isinstance(n, ast.Import):
                out.update(a.name for a in n.names)
    return {m for m in out if m in MODULES and m != name}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        found.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph[w]))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return found


def test_no_module_level_import_cycle():
    graph = {name: _imports(name, path) for name, path in MODULES.items()}
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_one_subpackage_per_layer_each_saying_what_it_owns():
    for layer in LAYERS:
        init = SRC / layer / "__init__.py"
        assert init.is_file(), layer
        assert ast.get_docstring(ast.parse(init.read_text())), f"{layer} has no docstring"
    top = [p.name for p in SRC.glob("*.py")]
    assert len(top) <= 10, top


def test_no_source_file_over_500_lines():
    long = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}  # fmt: skip
    assert long == {}


def test_the_source_cites_no_file_outside_the_repository():
    pattern = re.compile(r"\.\./shared|SPEC(\.md|-3D| section| §)")
    cites = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]  # fmt: skip
    assert cites == []
