"""Bounded memory (issue 25): the prescribed-workspace NLP, the exchange rounds, the solvers'
caches and a whole trace.

The measurements run in fresh interpreters (``VmHWM`` and ``/proc/self/statm`` of a process that
did nothing else), so that what the test session has allocated does not count.
Before the fix the round-0 NLP of ``scripts/bench_memory.py``'s synthesis (72 points, 76
variables, 432 rows) took 1049 MB to solve with LFOPC (its polish's dense linear algebra as SX:
n^2 m products), and every exchange round kept its NLP's kernel (LFOPC, 5.5 MB a round here) or
its nlpsol (IPOPT, 2.8 MB a round): the 16.5 GB of the issue.  After it: 90 MB, and no growth.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from casws.nlp import Problem
from casws.solvers import get_solver

ROOT = Path(__file__).resolve().parents[1]

#: The prescribed-workspace NLP of the issue (merlet_M3_centroid, six leg limits -50%..+50%, the
#: disc of centre (14.2, -3.2) and radius 5), ``rounds`` times built afresh and solved by one
#: solver, as the exchange method does; prints the RSS after each round and the peak.
_ROUNDS = """
import gc, json, resource, sys
import numpy as np
from casws.optimize import contain as C
from casws.optimize.region import region_from_dict
from casws.optimize.spec import build_spec
from casws.solvers import get_solver

def rss():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20

def peak():
    # VmHWM, not ru_maxrss: Linux keeps ru_maxrss across exec, and a child forked from a large
    # pytest process starts with the parent's resident set as its "maximum"
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:")) / 1024

solver, nb, ni, rounds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
spec = build_spec("models/merlet_M3_centroid.yaml",
                  [f"{l}.{s}=-50%:+50%" for l in ("l1", "l2", "l3") for s in ("min", "max")], "stroke", [])
region = region_from_dict({"disc": {"center": [14.2, -3.2], "radius": 5}})
pts = np.vstack([region.boundary(nb), region.interior(ni)])
f0 = float(spec.function(spec.objective.expr, "objective")(spec.design.theta))
z0 = np.concatenate([(spec.design.theta - spec.lo) / (spec.hi - spec.lo),
                     C._start_phis(spec.design.model, pts, "maximal", None)])
backend, after = get_solver(solver), []
for _ in range(rounds):
    prob = C._problem(spec, pts, "free", None, None, f0)
    res = backend.solve(prob, z0)
    del prob
    gc.collect()
    after.append(rss())
print(json.dumps({"status": res.status, "objective": float(res.f), "rss": after,
                  "peak": peak()}))
"""


def _rounds(solver, nb, ni, rounds):
    p = subprocess.run([sys.executable, "-c", _ROUNDS, solver, str(nb), str(ni), str(rounds)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_large_nlp_solve_memory_bounded():
    """The round-0 NLP of the issue's synthesis solved by LFOPC: peak below 300 MB (1049 MB before
    the polish's linear algebra was MX past SX_DENSE_LIMIT), and converged."""
    r = _rounds("lfopc", 48, 24, 1)
    assert r["status"] == "converged"
    assert r["peak"] < 300.0, r


@pytest.mark.parametrize("solver, per_round_mb", [("lfopc", 2.5), ("ipopt", 1.0)])
def test_exchange_rounds_do_not_grow(solver, per_round_mb):
    """Six rounds of a fresh NLP (32 points) through one solver: the median growth of the RSS per
    round after the second is below ``per_round_mb`` (kept kernels grew it by 5.5 MB a round,
    kept nlpsols by 2.8 MB; now about 0.5 and 0.05)."""
    r = _rounds(solver, 24, 8, 6)
    assert r["status"] in ("converged", "Solve_Succeeded"), r
    growth = np.diff(r["rss"][1:])
    assert float(np.median(growth)) < per_round_mb, r["rss"]


def _tiny(scale):
    import casadi as ca
    x = ca.SX.sym("x", 2)
    return Problem(kind="tiny", nlp={"x": x, "p": ca.SX(0, 1), "f": ca.sumsqr(x - scale), "g": x[0] + x[1]},
                   lbg=np.array([-np.inf]), ubg=np.array([1.0]), names=("sum",))


@pytest.mark.parametrize("name, attr", [("lfopc", "_kernels"), ("ipopt", "_cache")])
def test_solver_forgets_dead_problems(name, attr):
    """A solver keeps what it built for a problem only while the problem lives: after 5 problems
    solved and dropped one after the other it holds 1 entry, not 5 (it held all of them)."""
    s = get_solver(name)
    for k in range(5):
        prob = _tiny(1.0 + k)
        res = s.solve(prob, np.zeros(2))
        assert res.success and abs(res.x.sum() - 1.0) < 1e-7      # the constraint binds at x = (0.5, 0.5)
        del prob
        gc.collect()
    assert len(getattr(s, attr)) == 1


def test_default_trace_peak_memory():
    """``python -m casws.trace`` (haug_standard, its figure): the largest resident set of the run's
    processes below 200 MB (measured 120-150 MB; ``scripts/bench_memory.py`` sums the tree)."""
    code = ("import resource, subprocess, sys, tempfile\n"
            "d = tempfile.mkdtemp()\n"
            "subprocess.run([sys.executable, '-m', 'casws.trace', '--quiet', '--out', d + '/w.json', "
            "'--plot', d + '/w.png'], check=True)\n"
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert float(p.stdout.strip().splitlines()[-1]) < 200.0
