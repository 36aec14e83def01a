"""Calling a CasADi Function through its zero-copy buffers.

A plain ``fn(x, p, u)`` call from Python converts every argument to a ``DM`` and every
result back, which costs far more than a small compiled Function itself (about 380 of
the 559 us of a compiled SLIP stride, issue 16). ``Function.buffer()`` returns a buffer
whose arguments and results point at numpy arrays owned here, and a trigger that runs
the Function on them: no conversion at all. :class:`BufferedCall` wraps that behind the
call interface of the Function, for Functions with dense inputs and outputs; a failed
evaluation (an integrator error) is repeated as a plain call, so the error message is
CasADi's own.
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np


class BufferedCall:
    """``fn(*args) -> list of numpy arrays`` (each shaped as the Function's output, in
    column-major order) through CasADi's buffers. One buffer per object, guarded by a
    lock, so a shared object is safe in threads (runs are serialised)."""

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self._buf, self._trigger = fn.buffer()
        self._ins = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._ins):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._outs):
            self._buf.set_res(i, memoryview(a))
        self._lock = threading.Lock()

    @staticmethod
    def usable(fn: ca.Function) -> bool:
        """Whether every input and output of ``fn`` is dense (a buffer needs that)."""
        return all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())) and all(
            fn.sparsity_out(i).is_dense() for i in range(fn.n_out())
        )

    def __call__(self, *args) -> list[np.ndarray]:
        with self._lock:
            for dst, a in zip(self._ins, args, strict=True):
                dst[:] = np.ravel(a, order="F")
            self._trigger()
            if self._buf.ret() != 0:  # failed: repeat as a plain call for CasADi's error
                return [np.array(v, dtype=float) for v in self.fn(*args)]
            return [
                o.reshape(s, order="F").copy()
                for o, s in zip(self._outs, self._shapes, strict=True)
            ]


def buffered(fn: ca.Function):
    """``fn`` behind :class:`BufferedCall` when its inputs and outputs are dense, else
    ``fn`` itself."""
    return BufferedCall(fn) if BufferedCall.usable(fn) else fn
