"""model.numeric.NumericFunction reports a failed evaluation as CasADi's call does."""

import casadi as ca
import numpy as np
import pytest

from model.numeric import NumericFunction


def _failing_ipopt() -> ca.Function:
    x, p = ca.MX.sym("x"), ca.MX.sym("p")
    S = ca.nlpsol("s", "ipopt", {"x": x, "p": p, "f": (x - p) ** 2},
                  {"error_on_fail": True, "print_time": False,
                   "ipopt": {"max_iter": 0, "print_level": 0, "sb": "yes"}})
    return ca.Function("F", [p], [S(x0=0, p=p)["x"]])


def test_a_solver_that_fails_inside_raises_as_in_casadi():
    F = _failing_ipopt()
    with pytest.raises(RuntimeError):
        F(1.0)
    with pytest.raises(RuntimeError):
        NumericFunction(F)(1.0)


def test_a_nonzero_return_code_raises_naming_the_function():
    # a generated (external) Function reports a failure by its return code alone
    x = ca.SX.sym("x")
    nf = NumericFunction(ca.Function("g", [x], [2 * x]))
    assert nf(1.5) == pytest.approx(3.0)

    class Failed:
        def ret(self):
            return 1

    nf._buffer, nf._eval = Failed(), lambda: None
    with pytest.raises(RuntimeError, match="g: the evaluation failed"):
        nf(np.array([1.0]))
