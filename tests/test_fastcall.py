"""casws.fastcall: the buffer call gives what the ordinary call gives."""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np

from casws.fastcall import FastCall


def _fn():
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    M = ca.vertcat(ca.horzcat(x[0], x[1]), ca.horzcat(p[0], x[2] * p[1]))      # 2 x 2 output
    return ca.Function("t", [x, p], [ca.sin(x[0]) * p[1] + x[2] ** 2, ca.densify(M)], ["x", "p"], ["f", "M"])


def test_buffer_call_matches_the_ordinary_call_and_copies_its_results():
    f = _fn()
    fc = FastCall(f)
    assert fc._eval is not None                          # dense: through the buffer
    x, p = np.array([0.3, -1.1, 2.0]), np.array([0.5, -4.0])
    a, M = fc(x, p)
    a0, M0 = f(x, p)
    assert abs(a[0] - float(a0)) <= 1e-15
    assert np.array_equal(M, np.asarray(M0).reshape(-1, order="F"))       # column-major, like ca.vec
    b, _ = fc(2 * x, p)                                  # a second call does not overwrite the first result
    assert abs(a[0] - float(a0)) <= 1e-15 and abs(b[0] - float(f(2 * x, p)[0])) <= 1e-15


def test_sparse_functions_and_empty_inputs_take_the_ordinary_call():
    x, e = ca.SX.sym("x", 2), ca.SX.sym("e", 0)
    sp = ca.Function("sp", [x], [ca.diag(x)])           # sparse 2 x 2 output
    fc = FastCall(sp)
    assert fc._eval is None
    assert np.array_equal(fc(np.array([1.0, 2.0]))[0], [1.0, 0.0, 0.0, 2.0])
    fe = FastCall(ca.Function("fe", [x, e], [x[0] * x[1]]))
    assert fe(np.array([3.0, 4.0]), np.zeros(0))[0][0] == 12.0


def test_pickles_by_rebuilding_its_buffer():
    fc = pickle.loads(pickle.dumps(FastCall(_fn())))
    assert abs(fc(np.ones(3), np.ones(2))[0][0] - (np.sin(1.0) + 1.0)) <= 1e-15
