"""The source of the code that shapes a generated artifact, as one digest.

A compiled library (:mod:`casws.compiled`) is valid only as long as the
code that generated its functions is unchanged.  :func:`source_digest`
hashes the source of the modules that generate them and of every casws
module they import, directly or not (found by reading their import
statements, relative imports resolved, imports inside functions
included), so that a library's cache key changes with any of them.

Reading the imports parses each module (a few ms each, a noticeable part of a short
run), so they are kept in ``<cache>/sources-imports.json``, keyed by the sha256 of the
module's source and of the list of casws's module files (which decides whether ``from P
import a`` names a module): a changed source or a new module file is parsed again.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
import os
import tempfile
from pathlib import Path

__all__ = ["source_digest", "source_modules"]

_SOURCES: dict = {}            # module name -> (source bytes, casws modules it imports), read once


def _read_source(path: Path) -> bytes:
    return path.read_bytes()


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, AttributeError, ValueError):       # e.g. "casws.nlp.Problem"
        return False


def _casws_imports(name: str, is_pkg: bool, tree: ast.AST) -> list:
    """The casws modules that the module ``name`` imports (anywhere in it, relative imports
    resolved; ``from P import a`` names P.a when that is a module, else P)."""
    pkg = name if is_pkg else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            out += [f"{base}.{a.name}" if _is_module(f"{base}.{a.name}") else base for a in node.names]
    return [m for m in out if m == "casws" or m.startswith("casws.")]


_DISK: dict = {}               # the imports read from the disk file, and those found since


def _disk_file() -> Path:
    from .build_process import cache_dir
    return cache_dir() / "sources-imports.json"


def _layout() -> str:
    """sha256 of the names of casws's module files (memoized with the disk entries)."""
    if "layout" not in _DISK:
        root = Path(__file__).resolve().parent
        names = sorted(str(p.relative_to(root)) for p in root.rglob("*.py"))
        _DISK["layout"] = hashlib.sha256("\0".join(names).encode()).hexdigest()
        try:
            _DISK["entries"] = json.loads(_disk_file().read_text()).get("entries", {})
        except (OSError, ValueError, AttributeError):
            _DISK["entries"] = {}
        _DISK["new"] = False
    return _DISK["layout"]


def _imports(name: str, is_pkg: bool, src: bytes) -> tuple:
    """:func:`_casws_imports` of a module's source, from the disk file when it is there."""
    key = hashlib.sha256(src + b"\0" + _layout().encode() + b"\0" + name.encode()).hexdigest()
    hit = _DISK["entries"].get(key)
    if not isinstance(hit, list):
        hit = _casws_imports(name, is_pkg, ast.parse(src))
        _DISK["entries"][key] = hit
        _DISK["new"] = True
    return tuple(hit)


def _save_disk() -> None:
    """Write the imports found in this process to the disk file (atomically; never fails)."""
    if not _DISK.get("new"):
        return
    try:
        path = _disk_file()
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="sources-", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"entries": _DISK["entries"]}, fh)
        os.replace(tmp, path)
        _DISK["new"] = False
    except OSError:
        pass


def _module_source(name: str) -> tuple:
    """``(source, imported casws modules)`` of the module ``name`` (memoized)."""
    hit = _SOURCES.get(name)
    if hit is None:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            hit = (name.encode(), ())             # pragma: no cover - no source (frozen install)
        else:
            src = _read_source(Path(spec.origin))
            hit = (src, _imports(name, spec.submodule_search_locations is not None, src))
        _SOURCES[name] = hit
    return hit


def source_modules(*modules) -> list:
    """``modules`` and every casws module they import, directly or not (sorted names)."""
    seen, todo = set(), list(modules)
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo += _module_source(m)[1]
    return sorted(seen)


def source_digest(*modules) -> str:
    """sha256 of the source of ``modules`` and of every casws module they import: the code
    that shapes what they generate."""
    h = hashlib.sha256()
    for m in source_modules(*modules):
        h.update(m.encode() + b"\0" + _module_source(m)[0] + b"\0")
    _save_disk()
    return h.hexdigest()


