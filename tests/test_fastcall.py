"""casws.fastcall: the buffer call gives what the ordinary call gives."""

from __future__ import annotations

import pickle
import threading

import casadi as ca
import numpy as np
import pytest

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


def test_sparse_functions_take_the_ordinary_call_and_empty_inputs_the_buffer():
    x, e = ca.SX.sym("x", 2), ca.SX.sym("e", 0)
    sp = ca.Function("sp", [x], [ca.diag(x)])           # sparse 2 x 2 output
    fc = FastCall(sp)
    assert fc._eval is None
    assert np.array_equal(fc(np.array([1.0, 2.0]))[0], [1.0, 0.0, 0.0, 2.0])
    fe = FastCall(ca.Function("fe", [x, e], [x[0] * x[1]]))
    assert fe._eval is not None
    assert fe(np.array([3.0, 4.0]), np.zeros(0))[0][0] == 12.0


def test_wrong_arguments_are_refused_not_broadcast_or_kept():
    fc = FastCall(_fn())
    with pytest.raises(TypeError):
        fc(np.ones(3))                                   # p missing: not the previous call's p
    with pytest.raises(ValueError):
        fc(np.ones(1), np.ones(2))                       # no broadcasting of a length-1 x
    M = ca.SX.sym("M", 2, 3)
    fm = FastCall(ca.Function("fm", [M], [ca.sum1(ca.sum2(M * ca.DM([[1, 2, 3], [4, 5, 6]])))]))
    with pytest.raises(ValueError):
        fm(np.ones((3, 2)))                              # a transposed matrix
    assert fm(np.ones((2, 3)))[0][0] == 21.0


def test_threads_take_turns_on_the_buffer():
    fc, f = FastCall(_fn()), _fn()
    bad = []

    def work(seed):
        rng = np.random.default_rng(seed)
        for _ in range(300):
            x, p = rng.normal(size=3), rng.normal(size=2)
            if abs(fc(x, p)[0][0] - float(f(x, p)[0])) > 1e-13:
                bad.append(seed)
    ts = [threading.Thread(target=work, args=(s,)) for s in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert bad == []


def test_pickles_by_rebuilding_its_buffer():
    fc = pickle.loads(pickle.dumps(FastCall(_fn())))
    assert abs(fc(np.ones(3), np.ones(2))[0][0] - (np.sin(1.0) + 1.0)) <= 1e-15
