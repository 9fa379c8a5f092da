"""The real-time QP's angle regularisation (``rti_angle_regularisation``): where it acts in the
QP, that it leaves the SQP's fixed point where it is, and its setting."""

import numpy as np
import pytest

from model import Platform
from ocp.nmpc import NMPCConfig, NMPCProblem
from ocp.nmpc.rti import qp_sizes
from sim import TASKS

PLATFORM = Platform()
N = 8


def problem(mu: float, rti_hessian: str = "") -> NMPCProblem:
    return NMPCProblem(PLATFORM, NMPCConfig(mode="rti", codegen=False, horizon=N,
                                            rti_angle_regularisation=mu,
                                            rti_hessian=rti_hessian))


def angle_entries(ocp) -> list:
    """Indices in ``w`` of the jets' commanded angles, stage by stage."""
    return [ocp.nx + k * (ocp.nx + ocp.nu) + 3 + j for k in range(N) for j in range(3)]


def converged_point(ocp):
    """A converged solution of Task A's first step (fatrop) and the step's inputs."""
    x0 = np.zeros(12)
    eta_ref = np.asarray(TASKS["A"].eta_target, float)
    d = np.array([2e3, -1e3, 5e3])
    sol = ocp.solve("fatrop", x0, eta_ref, d, ocp.initial_guess(x0), max_iter=500)
    assert sol["max_violation"] < 1e-8
    return x0, eta_ref, d, sol


def test_the_regularisation_is_added_on_the_hessian_diagonal_at_the_angles_only():
    plain, reg = problem(0.0), problem(0.7)
    x0, eta_ref, d, sol = converged_point(plain)
    h_nnz = qp_sizes(plain)[0]
    args = (eta_ref, d, sol["J_target"].ravel(), sol["w"], sol["lam_g"], plain.pose_weights)
    q0 = np.asarray(plain.rti_split_functions()["rti_prepare"](*args)).ravel()
    q1 = np.asarray(reg.rti_split_functions()["rti_prepare"](*args)).ravel()
    np.testing.assert_array_equal(q1[h_nnz:], q0[h_nnz:])       # gradient, bounds: the same
    sp = plain.rti_linearisation.sparsity_out("hess_gamma_x_x")
    rows, cols = (np.asarray(v) for v in sp.get_triplet())
    on = np.isin(rows, angle_entries(plain)) & (rows == cols)
    assert on.sum() == 3 * N
    np.testing.assert_allclose(q1[:h_nnz][on] - q0[:h_nnz][on], 0.7, rtol=1e-12)
    np.testing.assert_array_equal(q1[:h_nnz][~on], q0[:h_nnz][~on])
    # with the velocity weights (a runtime input) times 0.25, a quarter of it
    pw = plain.pose_weights.copy()
    pw[6:9] *= 0.25
    q2 = np.asarray(reg.rti_split_functions()["rti_prepare"](*args[:-1], pw)).ravel()
    q3 = np.asarray(plain.rti_split_functions()["rti_prepare"](*args[:-1], pw)).ravel()
    np.testing.assert_allclose(q2[:h_nnz][on] - q3[:h_nnz][on], 0.7 * 0.25, rtol=1e-12)


@pytest.mark.parametrize("rti_hessian", ["jets", "exact"])
@pytest.mark.parametrize("mu", [0.0, 1.0])
def test_a_real_time_step_from_a_converged_solution_stays_there(mu, rti_hessian):
    # a KKT point of the NLP is one of the QP for any Hessian: the regularisation and the
    # dynamics' curvature kept in the jets' variables alone change the steps, no solution
    ocp = problem(mu, rti_hessian)
    x0, eta_ref, d, sol = converged_point(ocp)
    out = ocp.solve("sqp", x0, eta_ref, d, sol["w"], sol["lam_x"], sol["lam_g"])
    np.testing.assert_allclose(out["w"], sol["w"], atol=1e-5)


def test_a_negative_regularisation_is_refused_naming_the_field():
    with pytest.raises(ValueError, match="rti_angle_regularisation"):
        NMPCConfig(mode="rti", rti_angle_regularisation=-0.1)
