"""The lfopc package: its options, and the cache key of its compiled kernels.

The method itself (optima, phases, regimes, polish) is tested in tests/test_solvers.py.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from casws import compiled as comp
from casws import sources
from casws.solvers import get_solver
from casws.solvers.lfopc import LfopcOptions, LfopcSolver
from casws.solvers.lfopc.kernel import GENERATORS, Kernel
from casws.solvers.lfopc.library import FINAL, QUICK, KernelLibrary


def test_options_defaults_are_snymans_and_the_solvers():
    o = LfopcOptions()
    assert (o.delta, o.dt0, o.m, o.delta1, o.eps_g, o.eps_x) == (None, 0.5, 3, 1e-3, 1e-5, 1e-13)
    assert (o.max_iter, o.mu0, o.mu1, o.polish_iter) == (50000, 1e2, 1e4, 12)
    assert (o.phase2_unpinned, o.f_scale, o.regime) == ("skip", "auto", "auto")
    assert o.polish and o.warm_dt and o.retry and o.background_compile
    assert get_solver("lfopc").opts == o
    s = LfopcSolver(options=LfopcOptions(mu1=1e5), m=4)
    assert (s.opts.mu1, s.opts.m, s.opts["m"]) == (1e5, 4, 4)


@pytest.mark.parametrize("bad", [{"phase2_unpinned": "drop"}, {"f_scale": -1.0}, {"regime": "gpu"}, {"dt0": 0.0},
                                 {"max_iter": 0}, {"delta": -0.1}, {"mu0": float("inf")}, {"eps_g": -1e-5},
                                 {"polish_iter": 0}])
def test_options_out_of_range_are_refused(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        LfopcOptions(**bad)
    with pytest.raises(ValueError):
        get_solver("lfopc", **bad)


def test_unknown_and_solver_level_options_per_call_are_refused(nlp_suite):
    case = nlp_suite["hs7"]
    with pytest.raises(TypeError, match="unknown LFOPC option"):
        get_solver("lfopc", no_such_option=1)
    s = get_solver("lfopc")
    with pytest.raises(TypeError, match="known: delta"):
        s.solve(case.problem, case.x0, regime="python")        # a solver's regime is not per call
    with pytest.raises(ValueError):
        s.solve(case.problem, case.x0, f_scale=0.0)
    with pytest.raises(KeyError):
        s.opts["no_such_option"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.opts.delta = 1.0
    with pytest.raises(TypeError, match="no per-call options"):
        get_solver("ipopt").solve(case.problem, case.x0, delta=0.1)


def test_per_call_overrides_do_not_touch_the_solvers_options(nlp_suite):
    case = nlp_suite["hs7"]
    s = get_solver("lfopc", delta=0.2)
    r = s.solve(case.problem, case.x0, delta=0.05, eps_g=1e-6)
    assert r.success and r.info["delta"] == 0.05
    assert s.opts.delta == 0.2 and s.opts.eps_g == 1e-5
    assert s.solve(case.problem, case.x0).info["delta"] == 0.2
    assert np.max(np.abs(r.x - case.x_star)) <= case.tol_x


def _changed(monkeypatch, module):
    """Make ``module``'s source read as changed (as if its file had been edited)."""
    path = Path(sources.importlib.util.find_spec(module).origin)
    read = sources._read_source
    monkeypatch.setattr(sources, "_SOURCES", {})
    monkeypatch.setattr(sources, "_read_source", lambda p: read(p) + (b"\n# edited\n" if p == path else b""))


def test_kernel_cache_key_covers_every_module_that_generates_a_kernel(monkeypatch, nlp_suite):
    """Editing any module whose code shapes a compiled kernel gives it another name in the
    cache, so a library made by the old code is never loaded; code that does not (the Python
    polish, the solver) leaves the name alone."""
    mods = sources.source_modules(*GENERATORS, "casws.compiled")
    expected = {"casws.solvers.lfopc.kernel", "casws.solvers.lfopc.phases", "casws.solvers.lfopc.step",
                "casws.compiled", "casws.build_process", "casws.nlp", "casws.fastcall", "casws.sources"}
    assert expected <= set(mods)
    assert not {"casws.solvers.lfopc.polish", "casws.solvers.lfopc.solver"} & set(mods)
    problem = nlp_suite["hs71"].problem
    base = KernelLibrary(Kernel(problem)).name(FINAL)
    assert base.startswith("lfopc_") and base != KernelLibrary(Kernel(problem)).name(QUICK)
    assert base != KernelLibrary(Kernel(nlp_suite["hs35"].problem)).name(FINAL)
    names = {}
    for m in sorted(expected):
        with monkeypatch.context() as mp:
            _changed(mp, m)
            names[m] = KernelLibrary(Kernel(problem)).name(FINAL)
    assert base not in names.values() and len(set(names.values())) == len(names), names
    for m in ("casws.solvers.lfopc.polish", "casws.solvers.lfopc.solver"):
        with monkeypatch.context() as mp:
            _changed(mp, m)
            assert KernelLibrary(Kernel(problem)).name(FINAL) == base
    assert KernelLibrary(Kernel(problem)).name(FINAL) == base       # restored


def test_a_library_made_by_other_code_is_not_loaded(monkeypatch, fresh_queue, nlp_suite):
    """A kernel compiled into the cache is loaded by the next solver; once the step's code has
    changed, it is not: the solver runs in the VM and queues a build of the new code."""
    if comp.unavailable():
        pytest.skip(comp.unavailable())
    monkeypatch.setenv("CASWS_BUILD_DELAY", "600")
    monkeypatch.setattr(comp, "_BUILDS", {})
    case = nlp_suite["hs6"]
    r = get_solver("lfopc", regime="compiled").solve(case.problem, case.x0)
    assert r.success and r.info["regime"] == "compiled"
    assert len(list(fresh_queue.glob("lfopc_*.so"))) == 1
    assert get_solver("lfopc").solve(case.problem, case.x0).info["regime"] == "compiled"
    _changed(monkeypatch, "casws.solvers.lfopc.step")
    s = get_solver("lfopc")
    r2 = s.solve(case.problem, case.x0)
    assert r2.success and r2.info["regime"] == "casadi"
    e = s._entry(case.problem)
    assert e.library.find() == (None, None) and e.library.flags is None
    s.prepare([case.problem])                   # queued (held back: the delay), under the new name
    assert e.library.pending.name == e.library.name(QUICK) and not e.library.pending.lib.exists()
    assert np.max(np.abs(r2.x - r.x)) <= 1e-12


def test_the_subset_search_of_the_polish_is_bounded(monkeypatch):
    """30 constraints met by 6 free variables have C(30, 6) + ... > 7e5 subsets: the search stops
    at MAX_SUBSETS Newton attempts and reports failure (it ran for hours on a prescribed-workspace
    NLP before), and it still returns a valid point found within the cap."""
    from types import SimpleNamespace

    from casws.solvers.lfopc import polish as P
    calls = []

    def failing(ctx, side):
        calls.append(side.copy())
        return np.zeros(6), {}, None

    monkeypatch.setattr(P, "_newton_on", failing)
    mg = 30
    k = SimpleNamespace(is_eq=np.zeros(mg, bool), L=SimpleNamespace(n=6, mg=mg))
    ctx = SimpleNamespace(k=k, nev=0)
    best, tried = P._subset_search(ctx, np.ones(mg, int), set())
    assert best is None and tried == P.MAX_SUBSETS == len(calls)
    assert all(int((s != 0).sum()) == 6 for s in calls)          # largest subsets first

    def valid_late(ctx, side):
        calls.append(side)
        return np.full(6, 0.5), {}, ((len(calls) == 10), None, None)

    calls.clear()
    monkeypatch.setattr(P, "_newton_on", valid_late)
    k.F = lambda x, p: 1.0
    ctx.p = None
    best, tried = P._subset_search(ctx, np.ones(mg, int), set())
    assert tried == P.MAX_SUBSETS and best is not None and np.allclose(best[1], 0.5)
