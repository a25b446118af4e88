"""A CasADi function called through preallocated buffers.

Calling a ``casadi.Function`` from Python converts every NumPy argument to a ``DM`` and
every result back; for the small functions a closed loop calls at every step (the plant's
interval, the EKF's prediction, the apparent wind, the warm start's stage) that conversion
can cost more than the evaluation itself (``docs/benchmarks.md``, "Buffered calls").
:class:`BufferedFunction` evaluates the same
function through ``Function.buffer()``: the arguments are copied into arrays the function
reads in place and the results read from arrays it writes, so the numbers are the ones a
plain call gives, bit for bit (the same evaluation runs on the same doubles).

One object holds one evaluation memory: use one per consumer (a filter, an integrator), not
one shared between threads.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["BufferedFunction", "BufferedSolver", "buffered"]


class BufferedFunction:
    """``fn`` evaluated through buffers: call it as ``fn``, get NumPy arrays back.

    Parameters
    ----------
    fn
        A CasADi function whose inputs are dense (its outputs may be sparse: they are
        returned dense, zeros where the sparsity has no entry).
    check
        Raise ``RuntimeError`` when the evaluation returns a failure code (as a plain
        call does). ``False`` for a solver that reports its failures in ``stats()``.

    Notes
    -----
    An argument is given as anything NumPy reads as an array of the input's size (its
    entries in column-major order, CasADi's), or a scalar for an input of any size (every
    entry that value). The results are new arrays of the outputs' shapes (an ``(n, 1)``
    column stays two-dimensional, as ``numpy.asarray`` of a ``DM`` gives).
    """

    def __init__(self, fn: ca.Function, check: bool = True):
        self.fn = fn
        self.check = check
        n_in, n_out = fn.n_in(), fn.n_out()
        for i in range(n_in):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"{fn.name()}: input {fn.name_in(i)!r} is not dense")
        self._buffer, self._trigger = fn.buffer()
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(n_in)]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(n_out)]
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self._buffer.set_res(i, memoryview(r))
        self._shapes = [fn.size_out(i) for i in range(n_out)]
        self._scatter: list[tuple[np.ndarray, np.ndarray] | None] = []
        for i in range(n_out):
            sp = fn.sparsity_out(i)
            if sp.is_dense():
                self._scatter.append(None)
            else:
                rows, cols = sp.get_triplet()
                self._scatter.append((np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)))

    def __call__(self, *args: object) -> tuple[np.ndarray, ...] | np.ndarray:
        """Evaluate; one array for a function of one output, else a tuple in output order."""
        fn = self.fn
        if len(args) != len(self._args):
            raise TypeError(f"{fn.name()} takes {len(self._args)} arguments, "
                            f"got {len(args)}")
        for i, (dst, a) in enumerate(zip(self._args, args, strict=True)):
            v = np.asarray(a, dtype=float)
            if v.size == dst.size:
                dst[:] = v.ravel(order="F")
            elif v.size == 1:
                dst[:] = v.ravel()[0]
            else:
                raise ValueError(f"{fn.name()}: input {fn.name_in(i)!r} has {dst.size} "
                                 f"entries, got an array of {v.size}")
        self._trigger()
        if self.check and self._buffer.ret() != 0:
            raise RuntimeError(f"{fn.name()}: evaluation failed (return code "
                               f"{self._buffer.ret()})")
        out = []
        for r, shape, scatter in zip(self._res, self._shapes, self._scatter, strict=True):
            if scatter is None:
                out.append(r.reshape(shape, order="F").copy())
            else:
                dense = np.zeros(shape)
                dense[scatter[0], scatter[1]] = r
                out.append(dense)
        return out[0] if len(out) == 1 else tuple(out)

    def stats(self) -> dict:
        """The statistics of the last evaluation (``Function.stats`` of this memory)."""
        return dict(self._buffer.stats())


def buffered(fn: ca.Function) -> BufferedFunction | ca.Function:
    """``fn`` as a :class:`BufferedFunction`, or ``fn`` itself where an input is sparse."""
    if all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in())):
        return BufferedFunction(fn)
    return fn


class BufferedSolver:
    """An ``nlpsol`` called through buffers: ``solver(x0=..., p=..., ...)`` gives a dict.

    The keyword arguments and the result's keys are the solver's own (``x0``, ``p``,
    ``lbx``, ..., and ``x``, ``f``, ``g``, ``lam_x``, ...); an argument left out takes the
    solver's default. The result's entries are NumPy arrays. A failed solve does not raise
    (``error_on_fail = False`` solvers report it in ``stats()``).

    ``stats()`` are those of the last call, as ``nlpsol.stats()`` after a plain call, with
    two differences that come from the buffered call itself. CasADi's call wrapper, which a
    buffer bypasses, resets the counters and runs the timers: here the ``n_call_*``
    counters are made per call by differencing the memory's running totals, and the
    timers (``t_wall_*``, ``t_proc_*``, which read 0) are left out. Where the totals before
    a call are unknown (the previous call's ``stats()`` raised: no call had yet set a
    status), the counters of the next call are left out as well; that call set the first
    status, so it did not abort. A ``stats()`` that raises after a plain call raises here
    too.
    """

    def __init__(self, solver: ca.Function):
        self.solver = solver
        self._f = BufferedFunction(solver, check=False)
        self._names_in = tuple(solver.name_in())
        self._names_out = tuple(solver.name_out())
        self._defaults = {name: solver.default_in(i) for i, name in enumerate(self._names_in)}
        self._totals: dict[str, float] | None = {}
        """The memory's ``n_call_*`` totals after the last call (``None``: unknown)."""
        self._stats: dict | Exception = RuntimeError(f"{solver.name()}: not called yet")

    def __call__(self, **kwargs: object) -> dict[str, np.ndarray]:
        """Solve; the solver's outputs by name."""
        unknown = set(kwargs) - set(self._names_in)
        if unknown:
            raise TypeError(f"{self.solver.name()}: unknown arguments {sorted(unknown)}; "
                            f"allowed: {list(self._names_in)}")
        res = self._f(*(kwargs.get(n, self._defaults[n]) for n in self._names_in))
        try:
            raw = self._f.stats()
        except Exception as exc:  # no status set yet (sqpmethod): as the plain call's
            self._stats, self._totals = exc, None
        else:
            totals = {k: v for k, v in raw.items() if k.startswith("n_call_")}
            stats = {k: v for k, v in raw.items()
                     if not k.startswith(("n_call_", "t_wall_", "t_proc_"))}
            if self._totals is not None:
                stats.update({k: v - self._totals.get(k, 0) for k, v in totals.items()})
            self._stats, self._totals = stats, totals
        return dict(zip(self._names_out, res, strict=True))

    def stats(self) -> dict:
        """The statistics of the last call (raises where the plain call's would)."""
        if isinstance(self._stats, Exception):
            raise RuntimeError(str(self._stats)) from self._stats
        return dict(self._stats)
