"""Fast numeric evaluation of a CasADi Function from NumPy, for the closed loop's hot path.

Calling a ``casadi.Function`` with NumPy arrays converts every argument to a ``DM`` and every
result back, about 50 us per call for the plant's small Functions, ten times the evaluation
itself. :class:`NumericFunction` evaluates the same Function through its ``FunctionBuffer``
(inputs and outputs in preallocated arrays that CasADi reads and writes in place): the very same
evaluation, so the results are bit-identical, in about 4 us.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

#: Function classes that evaluate an expression graph only (no solver, no external code).
_PLAIN = ("SXFunction", "MXFunction")


class NumericFunction:
    """A dense CasADi Function evaluated numerically on NumPy arrays (see the module docstring).

    Parameters
    ----------
    function : casadi.Function
        A Function with dense inputs and outputs.

    Notes
    -----
    One object holds one set of buffers: it is not for concurrent calls from several threads
    (each run builds its own, as the simulator's plant and controllers do). It pickles as its
    Function; the buffers are made again on first use.

    Raises
    ------
    ValueError
        When an input or output of ``function`` is sparse.
    """

    def __init__(self, function: ca.Function):
        for kind, n, sparsity in (("input", function.n_in(), function.sparsity_in),
                                  ("output", function.n_out(), function.sparsity_out)):
            for i in range(n):
                if not sparsity(i).is_dense():
                    raise ValueError(f"function={function.name()!r}: {kind} {i} is sparse; "
                                     "NumericFunction evaluates dense Functions only")
        self.function = function
        self._eval = None

    def _setup(self) -> None:
        f = self.function
        # column-major (CasADi's layout): a Fortran-ordered array whose transpose is C-contiguous
        self._in = [self._array(f.size_in(i)) for i in range(f.n_in())]
        self._out = [self._array(f.size_out(i)) for i in range(f.n_out())]
        buf, self._eval = f.buffer()
        for i, a in enumerate(self._in):
            buf.set_arg(i, a.T)
        for i, a in enumerate(self._out):
            buf.set_res(i, a.T)
        self._buffer = buf                      # keeps the buffer alive as long as _eval
        self._single = len(self._out) == 1
        # plain expression graphs cannot fail; a solver or generated code inside can
        self._checked = f.class_name() not in _PLAIN or any(
            g.class_name() not in _PLAIN for g in f.find_functions())

    @staticmethod
    def _array(shape: tuple[int, int]) -> np.ndarray:
        rows, cols = shape
        return np.zeros(rows) if cols == 1 else np.zeros((rows, cols), order="F")

    def __call__(self, *args) -> np.ndarray | tuple[np.ndarray, ...]:
        """Evaluate at ``args`` (arrays shaped as the inputs; a column as a 1-D array).

        Returns new arrays: a column output as a 1-D array, a matrix as 2-D; one array for a
        Function with one output, else a tuple.
        """
        if self._eval is None:
            self._setup()
        if len(args) != len(self._in):
            raise ValueError(f"{self.function.name()} takes {len(self._in)} inputs, "
                             f"got {len(args)}")
        for a, v in zip(self._in, args, strict=True):
            try:
                a[...] = v                  # a 1-D array, a list, a scalar, a matrix
            except ValueError:
                a[...] = np.reshape(v, a.shape)     # a column given as (n, 1) or (1, n)
        self._eval()
        if self._checked and self._buffer.ret():   # a solver inside failed (CasADi's call raises)
            raise RuntimeError(f"{self.function.name()}: the evaluation failed (return code "
                               f"{self._buffer.ret()})")
        if self._single:
            return self._out[0].copy()
        return tuple([a.copy() for a in self._out])

    def __getstate__(self) -> dict:
        return {"function": self.function}

    def __setstate__(self, state: dict) -> None:
        self.function = state["function"]
        self._eval = None
