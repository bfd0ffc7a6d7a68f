"""The package's layers and its import graph, read from the source (no module is imported).

``python -m pvtol_sym.core.layers`` prints the graph of subpackages (``--dot`` for Graphviz, ``--modules`` for
every module); ``tests/test_architecture.py`` fails on a cycle or an upward import. Imports inside functions
count like any other: a cycle closed at run time is still a cycle.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["LAYERS", "Edge", "import_edges", "layer_of", "main", "modules", "problems"]

#: Subpackages, lowest first; a module may import its own subpackage and any subpackage of a lower rank.
#: Subpackages of equal rank are independent of each other (``dynamics`` never sees ``symbolic``, so the
#: numeric models stay an independent cross-check of the symbolic derivation).
LAYERS: dict[str, int] = {
    "core": 0,
    "symbolic": 1,
    "dynamics": 1,
    "sim": 2,
    "regions": 3,
    "codegen": 3,
    "verify": 4,
    "studies": 4,
    "outputs": 5,
    "cli": 6,
    "": 7,  # the top level: the public API (pvtol_sym/__init__.py) and __main__
}

PACKAGE = "pvtol_sym"
ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Edge:
    """``source`` imports ``target`` (dotted module names) at ``line`` of the source file."""

    source: str
    target: str
    line: int


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the package."""
    out: dict[str, Path] = {}
    for f in sorted(root.rglob("*.py")):
        rel = f.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The longest known module that ``name`` (a dotted import target) refers to."""
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def import_edges(root: Path = ROOT) -> list[Edge]:
    """Every import of a package module by a package module, at module or function level."""
    known = modules(root)
    edges: list[Edge] = []
    for mod, path in known.items():
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    anchor = anchor[: len(anchor) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                # ``from pkg import mod`` imports the submodule when there is one.
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
            for t in targets:
                if not t.startswith(PACKAGE):
                    continue
                r = _resolve(t, known)
                if r is not None and r != mod:
                    edges.append(Edge(mod, r, getattr(node, "lineno", 0)))
    return edges


def layer_of(module: str) -> str:
    """The subpackage a module belongs to (``""`` for the top level)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else ""


def _cycles(edges: Sequence[Edge]) -> Iterator[list[str]]:
    graph: dict[str, set[str]] = {}
    for e in edges:
        graph.setdefault(e.source, set()).add(e.target)
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> Iterator[list[str]]:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                yield [*stack[stack.index(m):], m]
            elif m not in state:
                yield from visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            yield from visit(n)


def problems(root: Path = ROOT) -> list[str]:
    """Cycles, upward imports and imports between independent layers; empty when the layout is sound."""
    edges = import_edges(root)
    out = []
    for e in edges:
        a, b = layer_of(e.source), layer_of(e.target)
        if a not in LAYERS or b not in LAYERS:
            out.append(f"{e.source}:{e.line} imports {e.target}: {a or b!r} is not a layer in LAYERS")
        elif a != b and LAYERS[b] >= LAYERS[a]:
            kind = "an independent layer" if LAYERS[b] == LAYERS[a] else "a higher layer"
            out.append(f"{e.source}:{e.line} imports {e.target} ({b or 'top level'}, {kind})")
    out.extend("import cycle: " + " -> ".join(c) for c in _cycles(edges))
    return out


def _dot(edges: Sequence[Edge], by_module: bool) -> str:
    key = (lambda m: m) if by_module else (lambda m: layer_of(m) or "pvtol_sym")
    pairs = sorted({(key(e.source), key(e.target)) for e in edges if key(e.source) != key(e.target)})
    lines = ["digraph pvtol_sym {", "  rankdir=BT;"]
    lines += [f'  "{a}" -> "{b}";' for a, b in pairs]
    return "\n".join([*lines, "}"])


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    edges = import_edges()
    by_module = "--modules" in args
    if "--dot" in args:
        print(_dot(edges, by_module))
    else:
        key = (lambda m: m) if by_module else (lambda m: layer_of(m) or "(top level)")
        graph: dict[str, set[str]] = {key(m): set() for m in modules()}
        for e in edges:
            if key(e.source) != key(e.target):
                graph[key(e.source)].add(key(e.target))
        order = sorted(graph, key=lambda n: (LAYERS.get(n if not by_module else layer_of(n), 7), n))
        for n in order:
            print(f"{n} -> {', '.join(sorted(graph[n])) or '(nothing of the package)'}")
    found = problems()
    for p in found:
        print(p, file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
