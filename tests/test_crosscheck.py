"""``python -m casws.crosscheck``: both backends on every sub-problem of a trace; outputs parsed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from casws import crosscheck as cc

from conftest import MODELS


def test_crosscheck_two_leg_L3_all_agree(tmp_path, capsys):
    rc = cc.main([str(MODELS / "two_leg_L3.yaml"), "--out", str(tmp_path)])
    doc = json.loads((tmp_path / "crosscheck.json").read_text())
    s = doc["summary"]
    assert rc == 0 and s["disagree"] == 0
    assert s["subproblems"] == len(doc["subproblems"]) > 100
    # every boundary point of the two-leg model solved by both backends to the same point
    assert s["max_du_rel"] <= cc.AGREE
    for row in doc["subproblems"]:
        assert row["agree"] and row["lfopc"]["success"] and row["ipopt"]["success"]
        assert set(row["lfopc"]["active"]) == set(row["ipopt"]["active"])
        assert row["lfopc"]["max_violation"] <= 1e-7 and row["ipopt"]["max_violation"] <= 1e-7
    assert s["lfopc"]["area"] == pytest.approx(s["ipopt"]["area"], rel=1e-6)
    md = (tmp_path / "crosscheck.md").read_text()
    assert f"**{s['subproblems']} of {s['subproblems']} agree**" in md
    assert "Disagreements" not in md
    for png in ("crosscheck_boundaries.png", "crosscheck_differences.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"
    assert "sub-problems agree" in capsys.readouterr().out


def test_crosscheck_lists_every_disagreement(tmp_path):
    # two_leg_L1: IPOPT reports local infeasibility on a few chord steps that LFOPC solves,
    # and one ray from the radiating point has two local maxima.
    rc = cc.main([str(MODELS / "two_leg_L1.yaml"), "--out", str(tmp_path)])
    doc = json.loads((tmp_path / "crosscheck.json").read_text())
    bad = [r for r in doc["subproblems"] if not r["agree"]]
    assert rc == (1 if bad else 0)
    assert doc["summary"]["disagree"] == len(bad)
    md = (tmp_path / "crosscheck.md").read_text()
    for r in bad:
        assert f"| {r['index']} | {r['kind']} |" in md
    for r in doc["subproblems"]:
        if r["agree"]:
            assert r["du_rel"] <= cc.AGREE and r["same_active"]


def test_crosscheck_bad_model_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(cc.main([str(bad), "--out", str(tmp_path / "o")]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"casws: error: {bad}: ")


class _Failing:
    """A backend that fails, on the sub-problems whose start is in ``starts``, what ``inner`` solves."""

    def __init__(self, inner, starts):
        self.inner, self.starts, self.name = inner, starts, inner.name

    def solve(self, problem, x0, p=None, **kw):
        import dataclasses
        r = self.inner.solve(problem, x0, p, **kw)
        if np.asarray(x0, float).tobytes() in self.starts:
            return dataclasses.replace(r, success=False, status=f"{self.name}_forced_failure")
        return r


def test_crosscheck_both_failed_is_no_disagreement(tmp_path, monkeypatch, capsys):
    """two_leg_L3 (every sub-problem agrees): both backends made to fail on sub-problem 3 and
    only IPOPT on sub-problem 5.  Sub-problem 3 is "both failed" (row, summary, crosscheck.md,
    the printed line), 5 a disagreement: exit 1; with 5 left alone, exit 0."""
    import casws.solvers as solvers
    from casws.tracing import trace_workspace
    from casws import load_model
    rec = []
    trace_workspace(load_model(str(MODELS / "two_leg_L3.yaml")), method="chord", solver="lfopc", record=rec)
    start = {i: np.asarray(rec[i][2], float).tobytes() for i in (3, 5)}
    real = solvers.get_solver
    for only_both, rc_want in ((False, 1), (True, 0)):
        fail = {"lfopc": {start[3]}, "ipopt": {start[3]} | (set() if only_both else {start[5]})}
        monkeypatch.setattr(solvers, "get_solver", lambda name, **kw: _Failing(real(name, **kw), fail[name]))
        out = tmp_path / str(only_both)
        rc = cc.main([str(MODELS / "two_leg_L3.yaml"), "--out", str(out)])
        doc = json.loads((out / "crosscheck.json").read_text())
        s, rows = doc["summary"], doc["subproblems"]
        assert rc == rc_want
        assert rows[3]["both_failed"] and not rows[3]["agree"]
        assert rows[3]["lfopc"]["status"] == "lfopc_forced_failure"
        assert s["both_failed"] == 1 and s["agree"] == s["subproblems"] - 1 - (0 if only_both else 1)
        assert s["disagree"] == (0 if only_both else 1)
        assert not rows[5]["both_failed"] and rows[5]["agree"] == only_both
        md = (out / "crosscheck.md").read_text()
        both = md.split("## Both failed", 1)[1]
        assert "| 3 | " in both and "| 5 | " not in both
        assert ("## Disagreements" in md) == (not only_both)
        if not only_both:
            assert "| 5 | " in md.split("## Disagreements", 1)[1].split("## Both failed")[0]
        assert f"{s['disagree']} disagree, 1 both failed" in capsys.readouterr().out


def test_least_squares_are_judged_as_the_tracer_uses_them():
    """A corner's least squares: a zero residual (f <= 1e-14) within two chords of the start is a
    solution; both solvers solving it at different points is 'several solutions', neither 'both
    failed', one of them a disagreement; other kinds keep the solvers' own success."""
    from types import SimpleNamespace as R
    from casws.nlp import Problem
    import casadi as ca
    z = ca.SX.sym("z", 2)
    prob = Problem.from_expressions("bifurcation", z, ca.sumsqr(z), index={"u": slice(0, 2)})

    def res(x, f, success=True):
        return R(x=np.array(x, float), f=f, success=success, active=())

    def verdict(a, b, kind="bifurcation"):
        row = cc._verdict({}, prob, kind, a, b, 10.0, np.zeros(2), 1.0)
        return [k for k in ("agree", "both_failed", "several_solutions") if row[k]] or ["disagree"]
    assert verdict(res([0.1, 0], 1e-20), res([0.1, 1e-7], 1e-22)) == ["agree"]
    assert verdict(res([0.1, 0], 1e-20), res([-0.5, 0], 1e-25)) == ["several_solutions"]
    assert verdict(res([0.1, 0], 1e-20), res([0.3, 0], 7.9e-3)) == ["disagree"]
    assert verdict(res([0.1, 0], 1e-3), res([0.3, 0], 7.9e-3)) == ["both_failed"]
    assert verdict(res([3.0, 0], 1e-30), res([0.2, 0], 1e-3)) == ["both_failed"]      # 3 chords away: no corner
    assert verdict(res([0.1, 0], 0.5), res([0.3, 0], 0.1), kind="chord") == ["disagree"]
