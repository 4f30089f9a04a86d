"""Reading input files under limits, and writing output files atomically.

Every file casws reads goes through :func:`read_text` (and :func:`load_yaml`
or :func:`load_json` on top of it), so that a hostile file costs at most a
bounded parse: a size limit checked before anything is read (a model file:
:data:`MODEL_BYTES`; a JSON document: :data:`JSON_BYTES`), no reads of
FIFOs, devices or directories, a limit on the nesting depth
(:data:`MAX_DEPTH`) and, for YAML, on the number of values
(:data:`MAX_YAML_NODES`) checked while the file is scanned (so the scan stops
there, before anything is built).  Each violation is a
:class:`casws.ModelError` with the key path ``(file)``, which the command
lines print as ``casws: error: <file>: (file): <what is wrong>``.

Every JSON, CSV, PNG, SVG, PDF or DXF file casws writes goes through
:func:`atomic_path` (a temporary file in the same folder, then
``os.replace``), so that no reader ever sees a truncated file, and a run
killed while writing leaves the previous file or none.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
import tempfile
from pathlib import Path

import yaml

from .errors import ModelError

__all__ = ["MODEL_BYTES", "JSON_BYTES", "MAX_DEPTH", "MAX_YAML_NODES", "read_text", "load_yaml", "load_json",
           "atomic_path", "write_text", "save_figure", "json_text", "write_json"]

#: Largest model (YAML) file read, in bytes; the models in models/ are under 2 kB.
MODEL_BYTES = 1_000_000
#: Largest JSON document read (a result, a previous report), in bytes.
JSON_BYTES = 32_000_000
#: Deepest nesting of lists and mappings in a file read (a model needs 4).
MAX_DEPTH = 32
#: Most values (scalars, lists, mappings, aliases) in a YAML file read (a model has a few hundred).
MAX_YAML_NODES = 10_000

# libyaml's parser when PyYAML has it (about 15 times faster than the pure-Python one), else PyYAML's own.
_BASE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _fail(src, what):
    return ModelError(src, "(file)", what)


def read_text(path, limit: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes.

    Raises
    ------
    ModelError
        ``<path>: (file): ...`` for a missing or unreadable file, a directory, a FIFO or device,
        a file larger than ``limit`` (checked before reading) or text that is not UTF-8.
    """
    src = str(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
        fd = os.open(src, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise _fail(src, f"cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise _fail(src, "cannot read: Is a directory")
        if not stat.S_ISREG(st.st_mode):
            raise _fail(src, "cannot read: not a regular file (a FIFO, a device or a socket)")
        if st.st_size > limit:
            raise _fail(src, f"too large: {st.st_size:,} bytes (the limit is {limit:,} bytes)")
        chunks, total = [], 0
        while total <= limit:               # the file may grow while it is read: never past the limit
            try:
                chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            except OSError as exc:
                raise _fail(src, f"cannot read: {exc.strerror or exc}") from None
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise _fail(src, f"too large: more than {limit:,} bytes (the limit)")
    finally:
        os.close(fd)
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _fail(src, f"cannot read: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") from None


# ---------------------------------------------------------------------- YAML
class _UniqueKeyLoader(_BASE_LOADER):
    """Safe loader that rejects duplicate mapping keys (PyYAML silently keeps the last)."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            dup = key in seen
        except TypeError:  # a list or mapping as a key
            raise yaml.constructor.ConstructorError(
                None, None, f"mapping keys must be scalars, got {key!r}", key_node.start_mark) from None
        if dup:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen[key] = True
    return yaml.constructor.SafeConstructor.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _check_events(text, src, max_depth, max_nodes):
    """Scan the YAML events, refusing deeper nesting or more values than allowed; the scan
    stops at the first excess, so its time is bounded whatever the file holds.  (PyYAML's
    composer recurses once per level: 5,000 brackets are a RecursionError.)"""
    depth = nodes = 0
    starts = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
    try:
        for ev in yaml.parse(text, Loader=_BASE_LOADER):
            if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
                continue
            if isinstance(ev, starts):
                depth += 1
                if depth > max_depth:
                    raise _fail(src, f"nested too deeply: more than {max_depth} levels of lists and mappings"
                                     f"{_at(ev.start_mark)}")
            if isinstance(ev, starts + (yaml.ScalarEvent, yaml.AliasEvent)):
                nodes += 1
                if nodes > max_nodes:
                    raise _fail(src, f"too many values: more than {max_nodes:,} (the limit){_at(ev.start_mark)}")
    except yaml.YAMLError as exc:
        if "nesting depth" in str(exc):         # libyaml's own limit (1,000), met while it scans ahead
            raise _fail(src, f"nested too deeply: more than {max_depth} levels of lists and mappings") from None
        raise


def _at(mark) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def _key_problem(node, path="", seen_nodes=None):
    """Find the first duplicate or non-scalar mapping key in a composed YAML tree.

    Returns ``(key path, message)`` or None, so that a duplicate such as two
    ``C`` joints in ``base`` is reported as ``base.C``, not as the whole file.
    A node reached again through an alias is not walked again (that keeps
    recursive aliases finite and alias bombs linear; the loader rejects
    recursion itself).  The depth is bounded by :func:`_check_events`.
    """
    if seen_nodes is None:
        seen_nodes = set()
    if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)):
        if id(node) in seen_nodes:
            return None
        seen_nodes.add(id(node))
    if isinstance(node, yaml.MappingNode):
        seen = set()
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                return (path or "(top level)"), "mapping keys must be scalars"
            key = key_node.value
            sub = f"{path}.{key}" if path else str(key)
            if key in seen:
                mark = key_node.start_mark
                return sub, f"duplicate key {key!r} (line {mark.line + 1}, column {mark.column + 1})"
            seen.add(key)
            found = _key_problem(value_node, sub, seen_nodes)
            if found:
                return found
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            found = _key_problem(item, f"{path}[{i}]", seen_nodes)
            if found:
                return found
    return None


def load_yaml(path, limit: int = MODEL_BYTES, max_depth: int = MAX_DEPTH, max_nodes: int = MAX_YAML_NODES):
    """The data of a YAML file (safe loading: plain data, no tags), read under limits.

    Raises
    ------
    ModelError
        ``(file)`` for the limits of :func:`read_text`, nesting deeper than ``max_depth``,
        more than ``max_nodes`` values or text that is not YAML; the key path of a duplicate key.
    """
    src = str(path)
    text = read_text(path, limit)
    try:
        _check_events(text, src, max_depth, max_nodes)
        found = _key_problem(yaml.compose(text, Loader=_BASE_LOADER))
        if found:
            raise ModelError(src, *found)
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        what = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise _fail(src, f"not valid YAML: {what}{_at(mark)}") from None


# ---------------------------------------------------------------------- JSON
def _depth_ok(doc, max_depth) -> bool:
    """True when lists and objects nest at most ``max_depth`` deep (iterative: no recursion)."""
    stack = [(doc, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, (dict, list)):
            if d > max_depth:
                return False
            stack.extend((v, d + 1) for v in (node.values() if isinstance(node, dict) else node))
    return True


def load_json(path, limit: int = JSON_BYTES, max_depth: int = MAX_DEPTH):
    """The data of a JSON file, read under limits (size, nesting depth).

    Raises
    ------
    ModelError
        ``(file)`` for the limits of :func:`read_text`, nesting deeper than ``max_depth`` or
        text that is not JSON.
    """
    src = str(path)
    text = read_text(path, limit)
    try:
        doc = json.loads(text)
    except RecursionError:      # the C scanner stops at the interpreter's recursion limit
        raise _fail(src, f"nested too deeply: more than {max_depth} levels of lists and objects") from None
    except json.JSONDecodeError as exc:
        raise _fail(src, f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}") from None
    if not _depth_ok(doc, max_depth):
        raise _fail(src, f"nested too deeply: more than {max_depth} levels of lists and objects")
    return doc


# ------------------------------------------------------------------- writing
@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path in ``path``'s folder (with the same suffix), moved onto ``path``
    when the block ends without an exception, removed otherwise."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.",
                               suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)     # mkstemp's 0600 -> what open() would have made
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _plain(doc):
    """``doc`` as plain JSON data: numpy numbers and arrays as Python ones, tuples as lists, and
    every float that is not finite (NaN, infinity) as None, since JSON has no such numbers."""
    if isinstance(doc, float):
        return doc if math.isfinite(doc) else None
    if doc is None or isinstance(doc, (str, int)):
        return doc
    if isinstance(doc, dict):
        return {k: _plain(v) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [_plain(v) for v in doc]
    if callable(getattr(doc, "tolist", None)):       # numpy scalars and arrays
        return _plain(doc.tolist())
    raise TypeError(f"not JSON serializable: {type(doc).__name__}")


def write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure(fig, path, **kwargs) -> None:
    """``fig.savefig(path, **kwargs)`` (a matplotlib Figure), atomically; the format is ``path``'s suffix."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=Path(path).suffix.lstrip(".").lower() or None, **kwargs)


def json_text(doc) -> str:
    """The text casws writes for a JSON document: indented, numbers that are not finite as null."""
    return json.dumps(_plain(doc), indent=1, allow_nan=False) + "\n"


def write_json(path, doc) -> None:
    """Write the JSON document ``doc`` to ``path`` atomically (:func:`json_text`)."""
    write_text(path, json_text(doc))
