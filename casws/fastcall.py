"""Calling a CasADi Function on numpy arrays without the conversion overhead.

A Python call ``F(a, b)`` converts every numpy argument into a ``DM`` and every
result back, which costs ~40 us for a call with vectors of ~100 entries: more
than the compiled LFOPC kernel needs for a few dozen leap-frog steps.
:class:`FastCall` evaluates ``F`` through ``Function.buffer()`` (CasADi >= 3.6)
on numpy arrays it owns, ~1 us per call.  Functions with sparse inputs or
outputs are called the ordinary way.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["FastCall"]


class FastCall:
    """``F(*arrays) -> list of 1-D numpy arrays`` (each output flattened column-major, dense).

    Parameters
    ----------
    f : casadi.Function
        Any Function; dense inputs and outputs use its evaluation buffer.

    Notes
    -----
    One call at a time (the buffer is shared state): use one ``FastCall``
    per thread.  The returned arrays are copies.  The evaluation goes through
    a memory of its own, so ``f.stats()`` does not see it (no use for
    ``nlpsol``).
    """

    __slots__ = ("f", "_args", "_res", "_eval")

    def __init__(self, f: ca.Function):
        self.f = f
        self._eval = None
        dense = (all(f.nnz_in(i) == f.numel_in(i) for i in range(f.n_in()))
                 and all(f.nnz_out(i) == f.numel_out(i) for i in range(f.n_out())))
        if not dense:
            return
        buf, ev = f.buffer()
        self._args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._res = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._args):
            buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            buf.set_res(i, memoryview(r))
        # The evaluator keeps the buffer (and so the memoryviews) alive.
        self._eval = (buf, ev)

    def __reduce__(self):           # the buffer does not pickle: rebuild it
        return (FastCall, (self.f,))

    def __call__(self, *args):
        if self._eval is None:
            out = self.f(*args)
            out = out if isinstance(out, (list, tuple)) else [out]
            return [np.asarray(ca.densify(o) if isinstance(o, ca.DM) else o, float).reshape(-1, order="F")
                    for o in out]
        for a, v in zip(self._args, args):
            a[:] = np.asarray(v, float).reshape(-1, order="F") if np.ndim(v) > 1 else v
        self._eval[1]()
        return [r.copy() for r in self._res]
