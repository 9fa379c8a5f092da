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


class _Failed:
    def ret(self):
        return 1


def _solver(max_iter: int) -> ca.Function:
    x, p = ca.MX.sym("x"), ca.MX.sym("p")
    S = ca.nlpsol("s", "ipopt", {"x": x, "p": p, "f": (x - p) ** 2},
                  {"print_time": False, "ipopt": {"max_iter": max_iter, "print_level": 0,
                                                  "sb": "yes"}})
    return ca.Function("with_solver", [p], [S(x0=0, p=p)["x"]])


def test_a_nonzero_return_code_raises_naming_the_function():
    # a generated (external) Function, or one with a solver inside, reports a failure by its
    # return code alone
    nf = NumericFunction(_solver(50))
    assert nf(1.5) == pytest.approx(1.5)
    nf._buffer, nf._eval = _Failed(), lambda: None
    with pytest.raises(RuntimeError, match="with_solver: the evaluation failed"):
        nf(np.array([1.0]))


def test_a_plain_expression_is_not_checked():
    x = ca.SX.sym("x")
    nf = NumericFunction(ca.Function("g", [x], [2 * x]))
    assert nf(1.5) == pytest.approx(3.0)
    alive = nf._buffer              # _eval needs its buffer
    nf._buffer = _Failed()          # an expression graph cannot fail: its code is not read
    assert nf(1.5) == pytest.approx(3.0)
    assert alive is not None
