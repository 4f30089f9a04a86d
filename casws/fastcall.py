"""Calling a CasADi Function on numpy arrays without the conversion overhead.

A Python call ``F(a, b)`` converts every numpy argument into a ``DM`` and every
result back, which costs ~40 us for a call with vectors of ~100 entries: more
than the compiled LFOPC kernel needs for a few dozen leap-frog steps.
:class:`FastCall` evaluates ``F`` through ``Function.buffer()`` (CasADi >= 3.6)
on numpy arrays it owns, ~1 us per call.  Functions with sparse inputs or
outputs are called the ordinary way.
"""

from __future__ import annotations

import threading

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
    Calls from several threads take turns (the buffer is shared state, held
    by a lock).  The returned arrays are copies.  Each argument must have as
    many entries as the input (a scalar only for a 1-entry input): unlike the
    ordinary call, nothing is broadcast.  The evaluation goes through a
    memory of its own, so ``f.stats()`` does not see it (no use for
    ``nlpsol``).
    """

    __slots__ = ("f", "_args", "_res", "_eval", "_lock")

    def __init__(self, f: ca.Function):
        self.f = f
        self._eval = None
        self._lock = threading.Lock()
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

    def __reduce__(self):           # the buffer and the lock do not pickle: rebuild them
        return (FastCall, (self.f,))

    def __call__(self, *args):
        if self._eval is None:
            out = self.f(*args)
            out = out if isinstance(out, (list, tuple)) else [out]
            return [np.asarray(ca.densify(o) if isinstance(o, ca.DM) else o, float).reshape(-1, order="F")
                    for o in out]
        if len(args) != len(self._args):
            raise TypeError(f"{self.f.name()}: {len(args)} arguments for {len(self._args)} inputs")
        vals = []
        for i, (a, v) in enumerate(zip(self._args, args)):
            v = np.asarray(v, float)
            if v.size != a.size or (v.ndim == 2 and min(v.shape) > 1
                                    and v.shape != (self.f.size1_in(i), self.f.size2_in(i))):
                raise ValueError(f"{self.f.name()}: input {i} has shape {self.f.size_in(i)}, got {v.shape}")
            vals.append(v.reshape(-1, order="F"))
        with self._lock:
            for a, v in zip(self._args, vals):
                a[:] = v
            self._eval[1]()
            return [r.copy() for r in self._res]
