"""Shared pytest fixtures.

Several engineers add fixtures here; keep each block clearly marked.
"""

from __future__ import annotations

from pathlib import Path

import pytest


# ============================================================================
# BEGIN model-layer fixtures (tests/test_model.py, tests/test_problems.py)
# ============================================================================

MODELS = Path(__file__).resolve().parents[1] / "models"

#: A valid model with every section (platform form), the starting point of
#: the malformed-input variants.  Each line is unique so that a variant can
#: replace exactly one piece of text.
GOOD_PLATFORM_MODEL = """\
name: test-good
description: a valid model that malformed-input tests break one piece at a time
base: {C: [-1, 0], D: [1, 0], E: [2, 0]}
platform: {A: [-1, 0], B: [1, 0]}
legs:
  - {name: l1, base: C, platform: A, min: sqrt(2), max: 2}
  - {name: l2, base: D, platform: A, min: sqrt(2), max: 2}
  - {name: l3, base: E, platform: B, min: 1, max: sqrt(3)}
joint_limits:
  - {leg: l1, at: platform, min: -90deg, max: 90deg}
  - {leg: l3, at: base, max: 90deg}
orientation: [-90deg, 90deg]
"""

#: A valid triangle model (thesis M2, working point C).
GOOD_TRIANGLE_MODEL = """\
name: test-triangle
base: {D: [0, 0], E: [15.91, 0], F: [0, 10]}
triangle: {r1: 20.839, r2: 17.045, r3: 16.549, mu: 52.74deg, working_point: C}
legs:
  - {name: l1, base: D, platform: A, min: 2, max: 8}
  - {name: l2, base: E, platform: B, min: 5, max: 25}
  - {name: l3, base: F, platform: C, min: 10, max: 25}
"""


class ModelWriter:
    """Write model variants into a test's ``tmp_path``.

    ``writer.variant(old, new)`` writes the good platform model with the
    exact text ``old`` replaced by ``new`` (``old`` must occur exactly once);
    ``base="triangle"`` starts from the triangle model instead.
    ``writer.text(s)`` / ``writer.bytes(b)`` write raw content.
    Every call returns the path of a fresh file.
    """

    def __init__(self, tmp_path: Path):
        self.dir = tmp_path
        self.count = 0

    def _path(self, name=None) -> Path:
        self.count += 1
        return self.dir / (name or f"model{self.count}.yaml")

    def text(self, content: str, name=None) -> Path:
        path = self._path(name)
        path.write_text(content, encoding="utf-8")
        return path

    def bytes(self, content: bytes, name=None) -> Path:
        path = self._path(name)
        path.write_bytes(content)
        return path

    def variant(self, old: str, new: str, base: str = "platform", name=None) -> Path:
        good = GOOD_PLATFORM_MODEL if base == "platform" else GOOD_TRIANGLE_MODEL
        assert good.count(old) == 1, f"variant text {old!r} must occur exactly once"
        return self.text(good.replace(old, new), name)

    def good(self, base: str = "platform", name=None) -> Path:
        return self.text(GOOD_PLATFORM_MODEL if base == "platform" else GOOD_TRIANGLE_MODEL, name)


@pytest.fixture
def model_writer(tmp_path) -> ModelWriter:
    """A :class:`ModelWriter` writing into this test's tmp_path."""
    return ModelWriter(tmp_path)


@pytest.fixture(scope="session")
def models_dir() -> Path:
    """The repository's models/ directory."""
    return MODELS

# ============================================================================
# END model-layer fixtures
# ============================================================================


# ============================================================================
# BEGIN tracer fixtures (tests/test_tracing.py, tests/test_trace_cli.py)
# ============================================================================

import functools


@functools.lru_cache(maxsize=None)
def _cached_trace(stem, method, solver):
    import casws
    return casws.trace_workspace(str(MODELS / f"{stem}.yaml"), method=method, solver=solver)


@functools.lru_cache(maxsize=None)
def _cached_grid(stem, n):
    from casws.grid import grid_workspace
    from casws.model import load_model
    return grid_workspace(load_model(MODELS / f"{stem}.yaml"), n=n, bbox="tight")


@pytest.fixture(scope="session")
def traced():
    """``traced(stem, method="chord", solver="ipopt") -> Workspace``, each trace run once per session."""
    return lambda stem, method="chord", solver="ipopt": _cached_trace(stem, method, solver)


@pytest.fixture(scope="session")
def grid_reference():
    """``grid_reference(stem, n=300) -> GridResult``: the exact-membership grid reference."""
    return lambda stem, n=300: _cached_grid(stem, n)


# ============================================================================
# BEGIN solver fixtures (tests/test_solvers.py, issue 3)
# ============================================================================

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from casws.nlp import Problem
from casws.solvers import get_solver


@dataclass
class NlpCase:
    """A small NLP with a published optimum."""

    problem: Problem
    x0: np.ndarray
    x_star: np.ndarray
    f_star: float
    tol_x: float          # tolerance on |x - x*| (max norm): the published digits
    tol_f: float
    active: tuple = None  # expected active inequalities (names), if checked


def _suite():
    cases = {}
    x = ca.SX.sym("x", 2)
    # Rosenbrock: unconstrained, optimum (1, 1), f* = 0.
    cases["rosenbrock"] = NlpCase(
        Problem.from_expressions("rosenbrock", x, 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2),
        np.array([-1.2, 1.0]), np.array([1.0, 1.0]), 0.0, 1e-8, 1e-12)
    # Hock-Schittkowski 6: min (1 - x1)^2 s.t. 10 (x2 - x1^2) = 0; x* = (1, 1), f* = 0.
    cases["hs6"] = NlpCase(
        Problem.from_expressions("hs6", x, (1 - x[0]) ** 2, g=[10 * (x[1] - x[0] ** 2)], lbg=[0], ubg=[0]),
        np.array([-1.2, 1.0]), np.array([1.0, 1.0]), 0.0, 1e-8, 1e-12)
    # HS7: min log(1 + x1^2) - x2 s.t. (1 + x1^2)^2 + x2^2 - 4 = 0; x* = (0, sqrt 3), f* = -sqrt 3.
    cases["hs7"] = NlpCase(
        Problem.from_expressions("hs7", x, ca.log(1 + x[0] ** 2) - x[1],
                                 g=[(1 + x[0] ** 2) ** 2 + x[1] ** 2 - 4], lbg=[0], ubg=[0]),
        np.array([2.0, 2.0]), np.array([0.0, np.sqrt(3.0)]), -np.sqrt(3.0), 1e-8, 1e-10)
    # HS21: min 0.01 x1^2 + x2^2 - 100 s.t. 10 x1 - x2 - 10 >= 0, 2 <= x1 <= 50,
    # -50 <= x2 <= 50; x* = (2, 0), f* = -99.96 (the bound x1 >= 2 is active).
    cases["hs21"] = NlpCase(
        Problem.from_expressions("hs21", x, 0.01 * x[0] ** 2 + x[1] ** 2 - 100, g=[10 * x[0] - x[1] - 10],
                                 lbx=[2, -50], ubx=[50, 50]),
        np.array([-1.0, -1.0]), np.array([2.0, 0.0]), -99.96, 1e-8, 1e-10)
    x3 = ca.SX.sym("x", 3)
    # HS35: x* = (4/3, 7/9, 4/9), f* = 1/9; x >= 0, 3 - x1 - x2 - 2 x3 >= 0 active.
    f35 = (9 - 8 * x3[0] - 6 * x3[1] - 4 * x3[2] + 2 * x3[0] ** 2 + 2 * x3[1] ** 2 + x3[2] ** 2
           + 2 * x3[0] * x3[1] + 2 * x3[0] * x3[2])
    cases["hs35"] = NlpCase(
        Problem.from_expressions("hs35", x3, f35, g=[3 - x3[0] - x3[1] - 2 * x3[2]], names=("c",), lbx=[0, 0, 0]),
        np.full(3, 0.5), np.array([4 / 3, 7 / 9, 4 / 9]), 1 / 9, 1e-8, 1e-10, active=("c",))
    x4 = ca.SX.sym("x", 4)
    # HS71: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1 x2 x3 x4 >= 25, sum x^2 = 40, 1 <= x <= 5;
    # published x* = (1, 4.7429994, 3.8211503, 1.3794082), f* = 17.0140173.  The
    # constraints are normalised (divided by 25 and 40), as section 4.2.8 asks of
    # every casws NLP; the optimum is unchanged.
    cases["hs71"] = NlpCase(
        Problem.from_expressions("hs71", x4, x4[0] * x4[3] * (x4[0] + x4[1] + x4[2]) + x4[2],
                                 g=[x4[0] * x4[1] * x4[2] * x4[3] / 25 - 1, ca.sumsqr(x4) / 40 - 1],
                                 lbg=[0, 0], ubg=[np.inf, 0], names=("prod", "sumsq"),
                                 lbx=[1] * 4, ubx=[5] * 4),
        np.array([1.0, 5.0, 5.0, 1.0]), np.array([1.0, 4.7429994, 3.8211503, 1.3794082]), 17.0140173,
        1e-6, 1e-6, active=("prod",))
    # Phase 2, pinned: min -(x + y) s.t. x^2 + y^2 <= 4, y <= 1: both active at
    # (sqrt 3, 1), 2 active inequalities = 2 variables.
    cases["pinned"] = NlpCase(
        Problem.from_expressions("pinned", x, -(x[0] + x[1]), g=[x[0] ** 2 + x[1] ** 2, x[1]],
                                 lbg=[-np.inf, -np.inf], ubg=[4, 1], names=("disk", "cap")),
        np.zeros(2), np.array([np.sqrt(3.0), 1.0]), -(np.sqrt(3.0) + 1), 1e-8, 1e-10, active=("disk", "cap"))
    # Phase 2, not pinned: min (x-2)^2 + (y-2)^2 s.t. x^2 + y^2 <= 1: one active
    # inequality for 2 variables, x* = (1, 1)/sqrt 2.
    cases["unpinned"] = NlpCase(
        Problem.from_expressions("unpinned", x, (x[0] - 2) ** 2 + (x[1] - 2) ** 2, g=[x[0] ** 2 + x[1] ** 2],
                                 lbg=[-np.inf], ubg=[1], names=("disk",)),
        np.zeros(2), np.full(2, 1 / np.sqrt(2.0)), 2 * (2 - 1 / np.sqrt(2.0)) ** 2, 1e-8, 1e-10,
        active=("disk",))
    return cases


@pytest.fixture(scope="session")
def nlp_suite():
    """Small NLPs with known optima, by name (see :class:`NlpCase`)."""
    return _suite()


@pytest.fixture(scope="session")
def lfopc():
    """One LFOPC backend for the session (its compiled kernels are cached)."""
    return get_solver("lfopc")


@pytest.fixture(scope="session")
def ipopt():
    """One IPOPT backend for the session."""
    return get_solver("ipopt")

# ============================================================================
# END solver fixtures
# ============================================================================


# ============================================================================
# BEGIN workspace-class fixtures (tests/test_workspaces.py, issue 6)
# ============================================================================

@functools.lru_cache(maxsize=None)
def _cached_class_trace(stem, workspace, phi, phi_range, method, solver):
    import casws
    return casws.trace_workspace(str(MODELS / f"{stem}.yaml"), method=method, solver=solver,
                                 workspace=workspace, phi=phi, phi_range=phi_range)


@functools.lru_cache(maxsize=None)
def _cached_class_grid(stem, workspace, phi, phi_range, n):
    from casws.grid import grid_workspace
    from casws.model import load_model
    return grid_workspace(load_model(MODELS / f"{stem}.yaml"), n=n, bbox="tight", workspace=workspace,
                          phi=phi, phi_range=phi_range)


@pytest.fixture(scope="session")
def traced_class():
    """``traced_class(stem, workspace, phi=None, phi_range=None, method="chord", solver="lfopc")``:
    a traced workspace class (radians), each run once per session."""
    return lambda stem, workspace, phi=None, phi_range=None, method="chord", solver="lfopc": \
        _cached_class_trace(stem, workspace, phi, None if phi_range is None else tuple(phi_range), method, solver)


@pytest.fixture(scope="session")
def grid_class():
    """``grid_class(stem, workspace, phi=None, phi_range=None, n=200) -> GridResult``: the exact grid of a class."""
    return lambda stem, workspace, phi=None, phi_range=None, n=200: \
        _cached_class_grid(stem, workspace, phi, None if phi_range is None else tuple(phi_range), n)

# ============================================================================
# END workspace-class fixtures
# ============================================================================


# ============================================================================
# BEGIN build-queue fixture (tests/test_compiled.py, tests/test_solvers.py)
# ============================================================================

@pytest.fixture
def fresh_queue(monkeypatch, tmp_path):
    """casws.compiled's build queue (in casws.build_process) as in a new process (no build process,
    no timer, nothing held back), with the cache in ``tmp_path``; restored afterwards."""
    from casws import build_process as bp
    monkeypatch.setenv("CASWS_CACHE", str(tmp_path))
    monkeypatch.setattr(bp, "_SERVER", None)
    monkeypatch.setattr(bp, "_TIMER", None)
    monkeypatch.setattr(bp, "_QUEUED", [])
    monkeypatch.setattr(bp, "_PID", None)
    monkeypatch.setattr(bp, "_FIRST", None)
    yield tmp_path
    if bp._TIMER is not None:              # a test that left a job held back: drop it
        bp._TIMER.cancel()

# ============================================================================
# END build-queue fixture
# ============================================================================


# ============================================================================
# BEGIN schema validation (issue 14): every JSON document a test produces
# ============================================================================

import json as _json


@functools.lru_cache(maxsize=None)
def _validator(schema_id):
    try:
        import jsonschema
    except ImportError:
        pytest.fail("jsonschema is missing: the test suite validates every JSON document it writes; "
                    "pip install -e '.[test]'")
    from casws.schemas import load_schema
    schema = load_schema(schema_id)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def validate_document(doc, schema_id=None, where="document"):
    """Validate a JSON document casws wrote against its schema in casws/schemas (by its ``schema``
    key, or ``schema_id``); an AssertionError lists every violation."""
    from casws.schemas import schema_of
    schema_id = schema_id or schema_of(doc)
    assert schema_id is not None, f"{where}: names no casws schema"
    errors = sorted(_validator(schema_id).iter_errors(doc), key=lambda e: list(e.absolute_path))
    assert not errors, f"{where} does not follow {schema_id}:\n" + "\n".join(
        f"  {'/'.join(map(str, e.absolute_path)) or '(top)'}: {e.message[:300]}" for e in errors[:10])


def validate_json_files(folder):
    """Validate every JSON file under ``folder`` that casws wrote (a ``schema`` key naming a casws
    schema, or ``report.json``); every ``.json`` file there must at least be valid JSON (no truncated
    document). Returns the number of documents validated."""
    from casws.schemas import schema_of
    n = 0
    for path in sorted(Path(folder).rglob("*.json")):
        if not path.is_file():
            continue
        try:
            doc = _json.loads(path.read_text(encoding="utf-8"))
        except ValueError as exc:
            raise AssertionError(f"{path}: not valid JSON ({exc}): a truncated document?") from None
        schema_id = schema_of(doc, path.name)
        if schema_id is not None:
            validate_document(doc, schema_id, where=str(path))
            n += 1
    return n


@pytest.fixture(autouse=True)
def _json_documents_follow_their_schemas(request):
    """After each test with a tmp_path: every JSON document written there follows its schema."""
    check = "tmp_path" in request.fixturenames and request.node.get_closest_marker("hostile_files") is None
    tmp = request.getfixturevalue("tmp_path") if check else None     # torn down after this fixture
    yield
    if tmp is not None:
        validate_json_files(tmp)


@pytest.fixture(scope="session")
def validate():
    """``validate(doc, schema_id=None)``: :func:`validate_document`, for documents not written to a file."""
    return validate_document

# ============================================================================
# END schema validation
# ============================================================================
