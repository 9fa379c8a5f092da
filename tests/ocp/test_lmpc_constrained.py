"""Constrained Laguerre MPC: capacity polytope, equality with K_mpc when nothing binds, the
constraints when something does, the OSQP fallback, and the registry variants."""

import math

import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.interface import Measurement
from ocp.lmpc.constrained import (
    ConstrainedLaguerreMPC,
    ConstrainedLaguerreMPCConfig,
    capacity_polytope,
    make_lmpc_constrained,
    wrench_generators,
    zonotope_facets,
)
from ocp.qp import OsqpSettings, csc_from_sparsity
from sim import TASKS


@pytest.fixture(scope="module")
def plat():
    return Platform(VerenikiParams())


@pytest.fixture(scope="module")
def ctrl_a(plat):
    return make_lmpc_constrained(plat, TASKS["A"].problem())


def meas(eta, eta_dot=(0, 0, 0), eta_ddot=(0, 0, 0)):
    z = np.zeros(3)
    return Measurement(0.0, np.asarray(eta, float), z, np.asarray(eta_dot, float),
                       np.asarray(eta_ddot, float), np.full(3, 10.0), z)


def first_step(ctrl, m):
    ctrl.reset(0.0, m)
    return ctrl.step(0.0, m)


def first_step_with_qp_tol(ctrl, m, use):
    """``first_step`` and QP_TOL: how far past its bound 1 OSQP may leave the largest ``use``
    ("capacity_use" or "rate_use"), from the controller's OSQP settings.

    Unpolished, ADMM stops once every row holds to eps_abs + eps_rel * max(|A x|_inf, |z|_inf)
    (OSQP's primal criterion, unscaled; z is A x projected on [l, u]). ``_qp_values`` writes each
    facet row as (F (c + T s zeta) - 1) / |F T s| <= slack, of unit norm in zeta: in units of the
    polytope the bound is |F T s| (tolerance + the instant's slack), at the row of the largest use.
    """
    seen = {}
    qp_values, solve = ctrl._qp_values, ctrl.qp.solve

    def values_spy(*args):
        seen["values"] = qp_values(*args)
        return seen["values"]

    def solve_spy():
        seen["x"], qi = solve()
        return seen["x"], qi

    ctrl._qp_values, ctrl.qp.solve = values_spy, solve_spy
    try:
        u, info = first_step(ctrl, m)
    finally:
        del ctrl._qp_values, ctrl.qp.solve
    _, A, _, lo, up, data = seen["values"]
    x = seen["x"]
    Ax = csc_from_sparsity(ctrl._A_sp, A) @ x
    osqp = ctrl.config.osqp
    tol = osqp.eps_abs + osqp.eps_rel * max(np.abs(Ax).max(), np.abs(np.clip(Ax, lo, up)).max())
    if use == "rate_use":
        F, T, pred, slack = ctrl.rate_facets, data["T_r"], info["tau_dot_pred"], x[-ctrl.n_r:]
    else:
        F, T, pred = ctrl.facets, data["T_w"], info["tau_pred"]
        slack = x[ctrl.n_coef:ctrl.n_coef + ctrl.n_w]
    row_norm = np.linalg.norm(np.einsum("fi,kin->kfn", F, T) * data["s"], axis=2)  # (k, facet)
    k, f = np.unravel_index(np.argmax(np.abs(pred @ F.T)), row_norm.shape)
    return u, info, row_norm[k, f] * (tol + max(slack[k], 0.0))


# --- the polytope -----------------------------------------------------------------------------
@pytest.mark.parametrize("sides", [4, 8, 12])
def test_polytope_is_inscribed_in_the_jets_capacity(plat, sides):
    G = wrench_generators(plat, sides)
    N, h = zonotope_facets(G)
    J_max = plat.params.J_max
    rng = np.random.default_rng(sides)
    for d in rng.normal(size=(200, 3)) * np.array([1.0, 1.0, 1.0 / 30.0]):
        h_zono = np.abs(d @ G).sum()                           # support of the zonotope
        h_true = J_max * sum(np.linalg.norm(plat.B[:, 2 * i:2 * i + 2].T @ d) for i in range(3))
        assert h_zono <= h_true * (1 + 1e-12)
        assert h_zono >= math.cos(math.pi / sides) * h_true * (1 - 1e-12)
    # H-representation: the polygon-vertex wrenches lie inside, on the boundary
    ang = 2 * math.pi * np.arange(sides) / sides
    for _ in range(200):
        k = rng.integers(0, sides, 3)
        f = np.concatenate([J_max * np.array([math.cos(a), math.sin(a)]) for a in ang[k]])
        use = np.abs(N @ (plat.B @ f)) / h
        assert use.max() <= 1 + 1e-9
    # ... the all-jets-flat-out surge wrench is on it, 1 % more is outside
    tau = np.array([3 * J_max, 0.0, 0.0])
    assert np.abs(N @ tau / h).max() == pytest.approx(1.0, abs=1e-9)
    assert np.abs(N @ (1.01 * tau) / h).max() > 1.0


def test_random_feasible_jets_are_inside_shrunk_polytope(plat):
    N, h = capacity_polytope(plat, 8)
    rng = np.random.default_rng(0)
    r = plat.params.J_max * math.cos(math.pi / 8)
    for _ in range(500):
        J = r * np.sqrt(rng.uniform(0, 1, 3))
        phi = rng.uniform(0, 2 * math.pi, 3)
        tau = np.asarray(plat.jet_wrench(J, phi)).ravel()
        assert np.abs(N @ tau / h).max() <= 1 + 1e-9


# --- the controller ---------------------------------------------------------------------------
@pytest.mark.parametrize("eta,eta_dot", [((-20.0, -20.0, math.radians(-20)), (0, 0, 0)),
                                         ((-2.0, 1.0, 0.05), (0.1, -0.05, 0.001)),
                                         ((3.0, -4.0, -0.1), (0.0, 0.2, 0.0))])
def test_first_move_equals_unconstrained_law_when_nothing_binds(ctrl_a, eta, eta_dot):
    u, info = first_step(ctrl_a, meas(eta, eta_dot))
    assert info["status"] == "ok" and not info["fallback"]
    assert not info["constraints_active"]
    law = -ctrl_a.K @ info["x_aug"]
    np.testing.assert_allclose(info["f_fb_dot"], law, rtol=1e-6, atol=1e-6 * np.abs(law).max())


def test_active_capacity_constraint_holds_on_the_predicted_wrench(ctrl_a):
    m = meas((-200.0, -200.0, -1.0))                         # far away: the LMPC asks too much
    u, info, QP_TOL = first_step_with_qp_tol(ctrl_a, m, "capacity_use")
    assert info["status"] == "ok" and info["constraints_active"]
    use = info["capacity_use"]
    assert 1 - QP_TOL <= use.max() <= 1 + QP_TOL                    # binding, and respected
    # the unconstrained coefficients would break it at the same instants
    eta_unc = ctrl_a.design.coefficients(info["x_aug"])
    tau_unc = info["tau_pred"] + info["tau_pred_gain"] @ (eta_unc - info["eta"])
    assert np.abs(tau_unc @ ctrl_a.facets.T).max() > 1.05
    # the first prediction instant (one control period) is the wrench commanded now
    np.testing.assert_allclose(info["tau_des"], info["tau_pred"][0], rtol=1e-3,
                               atol=1e-3 * ctrl_a.platform.params.J_max)


def test_active_rate_constraint_holds_on_the_predicted_rate(plat):
    # a deliberately slow wrench (capacity per 400 s, 150 N/s in surge) makes the rate bind
    ctrl = make_lmpc_constrained(plat, TASKS["A"].problem(), rate_time_s=400.0)
    u, info, QP_TOL = first_step_with_qp_tol(ctrl, meas((-20.0, -20.0, math.radians(-20))),
                                             "rate_use")
    assert info["status"] == "ok" and info["constraints_active"]
    assert 1 - QP_TOL <= info["rate_use"].max() <= 1 + QP_TOL
    law = -ctrl.K @ info["x_aug"]
    assert np.linalg.norm(info["f_fb_dot"]) < 0.9 * np.linalg.norm(law)


def test_injected_osqp_failure_uses_the_unconstrained_law_and_says_so(plat):
    ctrl = make_lmpc_constrained(plat, TASKS["A"].problem(), osqp=OsqpSettings(
        max_iter=1, eps_abs=1e-12, eps_rel=1e-12, polish=False))
    u, info = first_step(ctrl, meas((-20.0, -20.0, math.radians(-20))))
    assert info["fallback"] is True and info["qp_status"] != "solved"
    assert info["status"] == "fallback" and info["reason"] == info["qp_status"]
    np.testing.assert_allclose(info["f_fb_dot"], -ctrl.K @ info["x_aug"], rtol=1e-9)
    assert np.all(np.isfinite(u))


def test_closed_loop_keeps_commanded_wrench_in_capacity_where_lmpc_does_not():
    from sim import simulate
    from sim.environment import ConstantCurrent

    env = ConstantCurrent(0.5, TASKS["A"].disturbance_direction)
    kw = dict(controller_settings={"aggressiveness": 2.0}, environment=env, t_final=120.0)
    con = simulate("A", "lmpc-constrained", **kw)
    unc = simulate("A", "lmpc", **kw)
    plat = Platform()
    N, h = capacity_polytope(plat, 8)
    use_con = np.abs(con.tau_des @ N.T / h).max(axis=1)
    use_unc = np.abs(unc.tau_des @ N.T / h).max(axis=1)
    assert use_unc.max() > 1.2                      # the unconstrained one asks beyond capacity
    # the constrained one does not (its QP holds the linearised wrench): measured 0.9997 and
    # 4.37 unconstrained; 10 % margin
    assert use_con.max() <= 1.10
    assert set(con.status) == {"ok"}
    assert con.metrics["max_commanded_thrust_N"] < unc.metrics["max_commanded_thrust_N"]


def test_registry_variants(plat):
    from ocp.allocation import QPAllocator
    from ocp.registry import available_controllers, make_controller

    names = available_controllers()
    assert "lmpc+qp" in names and "lmpc-constrained" in names
    qp = make_controller("lmpc+qp", plat, TASKS["B"].problem())
    assert isinstance(qp.allocator, QPAllocator) and qp.name == "lmpc+qp"
    con = make_controller("lmpc-constrained", plat, TASKS["B"].problem(), allocation="qp")
    assert isinstance(con.inner, ConstrainedLaguerreMPC) and isinstance(con.allocator, QPAllocator)
    # same tuning as the unconstrained controller of the task
    lm = make_controller("lmpc", plat, TASKS["B"].problem())
    np.testing.assert_allclose(con.K, lm.K)


@pytest.mark.parametrize("field,value", [("polygon_sides", 7), ("polygon_sides", 2),
                                         ("wrench_instants", (0.0, 1.0)),
                                         ("wrench_instants", (1.0, 1e4)),
                                         ("rate_instants", (-1.0,)),
                                         ("capacity_fraction", 0.0), ("capacity_fraction", 1.5),
                                         ("rate_time_s", -1.0), ("slack_l1", 0.0)])
def test_invalid_settings_raise(field, value):
    with pytest.raises(ValueError, match=field):
        ConstrainedLaguerreMPCConfig(**{field: value})
