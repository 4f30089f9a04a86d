"""The package's layout, checked: imports in one direction, modules and functions of a readable size.

These are the layout checks of issue 12 that anyone can run: no import cycle among the modules of
``casws`` (counting the imports inside functions too, which a cycle would only hide), no module over
:data:`MODULE_LINES` lines and no function over :data:`FUNCTION_LINES` lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import casws

ROOT = Path(casws.__file__).resolve().parent
#: The limits of the developers' guide ("aim for modules under about 600 lines and functions under
#: about 80"), with a margin of about 5%.
MODULE_LINES, FUNCTION_LINES = 630, 85


def _modules() -> dict:
    out = {}
    for p in sorted(ROOT.rglob("*.py")):
        parts = ("casws",) + p.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _imports(name: str, path: Path, known) -> set:
    """The casws modules that ``name`` imports anywhere in its file."""
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            cands = [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            cands = [a.name for a in node.names]
        else:
            continue
        out |= {c for c in cands if c in known and c != name}
    return out


def _cycles(edges: dict) -> list:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_cycle():
    """The check itself: a cycle a -> b -> c -> a is found, a chain is not."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_no_import_cycle():
    """Imports run in one direction (models -> problems -> solvers -> tracing -> result -> ...):
    no two casws modules import each other, directly or through others.  A package's
    ``__init__`` importing its own modules is not a cycle unless they import it back."""
    mods = _modules()
    edges = {n: _imports(n, p, mods) for n, p in mods.items()}
    assert len(edges) > 40 and any(edges.values())
    assert _cycles(edges) == []


def test_module_sizes():
    """No module over about 600 lines."""
    big = {n: len(p.read_text().splitlines()) for n, p in _modules().items()}
    assert max(big.values()) > 100
    assert {n: k for n, k in big.items() if k > MODULE_LINES} == {}


def test_function_sizes():
    """No function or method over about 80 lines."""
    long = {}
    for n, p in _modules().items():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                k = node.end_lineno - node.lineno + 1
                if k > FUNCTION_LINES:
                    long[f"{n}.{node.name}"] = k
    assert long == {}
