"""ocp.nmpc.stagewise: the NLP and its derivatives built interval by interval.

Checked against CasADi's derivatives of the whole NLP graph (what sqpmethod builds itself) on the
NMPC's OCP, with and without the thrust-rate path constraints, and against central finite
differences (crocoddyl's habit: every derivative checked numerically).
"""

import casadi as ca
import numpy as np
import pytest

from model import Platform
from ocp.nmpc import multiple_shooting as ms
from ocp.nmpc import stagewise
from ocp.nmpc.config import NMPCConfig
from ocp.nmpc.layout import JET_VARIABLES
from ocp.nmpc.problem import NMPCProblem


@pytest.fixture(scope="module")
def platform():
    return Platform()


def _point(ocp, seed):
    """A plausible point of the OCP: the cold guess plus noise, random parameters and
    multipliers (scaled units are O(0.1..30))."""
    rng = np.random.default_rng(seed)
    x0 = np.array([3.0, -2.0, 0.3, 0.5, -0.2, 0.01, 5e3, 8e3, 1e3, 0.4, -1.0, 2.0])
    w = ocp.initial_guess(x0) * (1 + 0.1 * rng.standard_normal(ocp.nw))
    w += 0.05 * rng.standard_normal(ocp.nw)
    par = ocp.parameters(x0, [1.0, 2.0, 0.1], [2e3, -1e3, 5e4])[0]
    return w, par, rng.standard_normal(ocp.ng)


def _whole_graph(ocp):
    """CasADi's own derivatives of the NLP as one graph (sqpmethod's, without options)."""
    S = ca.nlpsol("whole", "sqpmethod", ocp.nlp, {"print_time": False})
    return S.get_function("nlp_jac_fg"), S.get_function("nlp_hess_l")


@pytest.mark.parametrize("thrust_rate", [np.inf, 5e3])
def test_stagewise_derivatives_equal_the_whole_graph_ones(platform, thrust_rate):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=6, thrust_rate_max=thrust_rate,
                                           codegen=False))
    jac_fg, hess_l = stagewise.derivatives(ocp, ocp.stage_functions, "t")
    ref_jac, ref_hess = _whole_graph(ocp)
    for seed in range(3):
        w, par, lam = _point(ocp, seed)
        mine, ref = jac_fg(w, par), ref_jac(w, par)
        for name, a, b in zip(("f", "grad_f", "g", "jac_g"), mine, ref, strict=True):
            a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9 * max(1.0, np.abs(b).max()),
                                       err_msg=name)
        for lam_f in (1.0, 0.0):
            a = np.array(ca.densify(hess_l(w, par, lam_f, lam)))
            b = np.array(ca.densify(ref_hess(w, par, lam_f, lam)))
            assert np.abs(b).max() > 0
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-11 * np.abs(b).max())
            np.testing.assert_array_equal(a, a.T)
    # the Jacobian's sparsity keeps the stage structure hpipm detects (the identity on z_{k+1})
    A = jac_fg.sparsity_out(3)
    assert A.nnz() <= ref_jac.sparsity_out(3).nnz()
    gap = np.array(ca.DM(A, 1.0))[0:ocp.nx, ocp.nx + ocp.nu:2 * ocp.nx + ocp.nu]
    np.testing.assert_array_equal(gap, np.eye(ocp.nx))


@pytest.mark.parametrize("thrust_rate", [np.inf, 5e3])
def test_the_one_call_linearisation_is_the_two_derivative_functions_bit_for_bit(platform,
                                                                                thrust_rate):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=6, thrust_rate_max=thrust_rate,
                                           codegen=False))
    jac_fg, hess_l = stagewise.derivatives(ocp, ocp.stage_functions, "t")
    lin = stagewise.linearisation(ocp, ocp.stage_functions, "t")
    assert ocp.exact_linearisation.name() == "nmpc_nlp_lin"        # the NMPC's is this one
    assert ocp.rti_linearisation.name() == "nmpc_jets_nlp_lin"     # and its curvature-held one
    for i, name in enumerate(("f", "grad_f_x", "g", "jac_g_x")):
        assert lin.sparsity_out(name) == jac_fg.sparsity_out(i)
    assert lin.sparsity_out("hess_gamma_x_x") == hess_l.sparsity_out(0)
    for seed in range(2):
        w, par, lam = _point(ocp, seed)
        out = lin(x=w, p=par, lam_f=1.0, lam_g=lam)
        ref = jac_fg(x=w, p=par)
        ref["hess_gamma_x_x"] = hess_l(x=w, p=par, lam_f=1.0, lam_g=lam)["hess_gamma_x_x"]
        for name, value in ref.items():
            np.testing.assert_array_equal(np.array(out[name].nonzeros()),
                                          np.array(value.nonzeros()), err_msg=name)


def test_a_linearisation_with_the_curvature_of_some_variables_keeps_their_block(platform):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=4, codegen=False))
    st, n = ocp.stage_functions, ocp.nx + ocp.nu
    kept = tuple(range(6, n))                                      # the jets' thrusts and angles
    lin = {c: stagewise.linearisation(ocp, st, f"c{len(c) if c else 0}", curvature=c)
           for c in (None, tuple(range(n)), kept)}
    cost_only = stagewise.hess_lag_approximation(
        "sqpmethod", ocp.nlp, ca.hessian(ocp.nlp["f"], ocp.nlp["x"])[0])
    for seed in range(2):
        w, par, lam = _point(ocp, seed)
        out = {c: lin[c](x=w, p=par, lam_f=1.0, lam_g=lam) for c in lin}
        H = {c: np.array(ca.densify(o["hess_gamma_x_x"])) for c, o in out.items()}
        ref = out[None]
        for c in lin:                               # only the Hessian differs
            for name in ("f", "grad_f_x", "g", "jac_g_x"):
                np.testing.assert_array_equal(np.array(ca.densify(out[c][name])),
                                              np.array(ca.densify(ref[name])))
        scale = np.abs(H[None]).max()
        np.testing.assert_allclose(H[tuple(range(n))], H[None], rtol=0, atol=1e-12 * scale)
        # stage by stage: the kept variables' block is the exact one, the rest the cost's
        Hc = np.array(ca.densify(cost_only(w, par, 1.0, lam)))
        mask = np.zeros(ocp.nw, bool)
        for k in range(ocp.N):
            mask[k * n + np.array(kept)] = True
        block = np.outer(mask, mask)
        np.testing.assert_allclose(H[kept][block], H[None][block], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(H[kept][~block], Hc[~block], rtol=0, atol=1e-12 * scale)
        assert np.abs(H[None][~block] - Hc[~block]).max() > 1e-6 * scale   # the check can fail
    for bad in ((), (n,), (-1, 3), "jets"):
        with pytest.raises(ValueError, match="curvature=.*stage variables by index"):
            stagewise.linearisation(ocp, st, "bad", curvature=bad)


@pytest.mark.parametrize("rti_hessian, curvature", [("", JET_VARIABLES), ("jets", JET_VARIABLES),
                                                    ("exact", None)])
def test_the_real_time_step_keeps_the_jets_curvature_unless_told(platform, rti_hessian,
                                                                  curvature):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=4, codegen=False, rti_hessian=rti_hessian))
    w, par, lam = _point(ocp, 1)
    ref = stagewise.linearisation(ocp, ocp.stage_functions, "t", curvature=curvature)
    got = ocp.rti_linearisation(x=w, p=par, lam_f=1.0, lam_g=lam)["hess_gamma_x_x"]
    want = ref(x=w, p=par, lam_f=1.0, lam_g=lam)["hess_gamma_x_x"]
    assert got.sparsity() == want.sparsity()
    np.testing.assert_array_equal(np.array(got.nonzeros()), np.array(want.nonzeros()))
    other = stagewise.linearisation(ocp, ocp.stage_functions, "o",
                                    curvature=None if curvature else JET_VARIABLES)
    assert other.sparsity_out("hess_gamma_x_x").nnz() != got.nnz()    # the check can fail


def test_a_gauss_newton_real_time_step_keeps_the_sqpmethods_hessian(platform):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=4, hessian="gauss-newton", codegen=False))
    w, par, lam = _point(ocp, 0)
    H = ocp.rti_linearisation(x=w, p=par, lam_f=1.0, lam_g=lam)["hess_gamma_x_x"]
    ref = ocp.nlpsol("sqp").get_function("nlp_hess_l")(x=w, p=par, lam_f=1.0, lam_g=lam)
    np.testing.assert_array_equal(np.array(ca.densify(H)),
                                  np.array(ca.densify(ref["hess_gamma_x_x"])))
    exact = stagewise.linearisation(ocp, ocp.stage_functions, "t")(
        x=w, p=par, lam_f=1.0, lam_g=lam)["hess_gamma_x_x"]
    assert np.max(np.abs(np.array(ca.densify(exact - H)))) > 1e-6   # not the exact one


def test_stagewise_nlp_is_the_ocps_nlp_written_out(platform):
    # the NLP written out by hand, interval by interval: the same values, bit for bit
    ocp = NMPCProblem(platform, NMPCConfig(horizon=5, codegen=False))
    w, par = ocp.nlp["x"], ocp.nlp["p"]
    ref, d, Js = par[12:15], par[15:18], par[18:21]
    q_eta, q_term, q_nu, q_term_nu = (par[21 + 3 * i:24 + 3 * i] for i in range(4))
    w_travel, smoothing = par[33], par[34]
    assert ocp.np == 35
    Z, V = ocp.split(w)
    g, f = [], 0
    for k in range(ocp.N):
        g += [Z[k + 1] - ocp.stage(Z[k], V[k], d), V[k][3:6] - Z[k][9:12]]
        f += ocp.stage_cost(Z[k], V[k], ref, Js, q_eta, q_nu, w_travel, smoothing)
    f += ocp.terminal_cost(Z[ocp.N], ref, q_term, q_term_nu)
    written = ca.Function("written", [w, par], [f, ca.vertcat(*g)])
    wv, pv, _ = _point(ocp, 7)
    f1, g1 = written(wv, pv)
    assert float(f1) == float(ocp.f_fn(wv, pv))
    np.testing.assert_array_equal(np.array(g1), np.array(ocp.g_fn(wv, pv)))
    # and the layout's own methods are not shadowed by the stage description
    X, U = ocp.stages(wv)
    assert X.shape == (ocp.N + 1, ocp.nx) and U.shape == (ocp.N, ocp.nu)


def _tiny():
    """A two-interval OCP with every kind of curvature: nonlinear dynamics, path and costs
    that depend on the parameters."""
    z, v, p = ca.SX.sym("z", 2), ca.SX.sym("v", 1), ca.SX.sym("p", 2)
    stages = stagewise.StageFunctions(
        ca.Function("dyn", [z, v, p], [ca.vertcat(z[0] + p[0] * ca.sin(z[1]) * v,
                                                  z[1] * ca.cos(v) + z[0] ** 2)]),
        ca.Function("path", [z, v, p], [z[0] * v ** 2 - p[1]]),
        ca.Function("cost", [z, v, p], [ca.exp(0.3 * z[0]) + p[1] * z[1] ** 2 * v ** 2]),
        ca.Function("term", [z, p], [ca.cos(z[0] * z[1]) + p[0] * z[1] ** 4]))
    return ms.StageLayout(2, np.ones(2), np.ones(1), 1), stages


def test_stagewise_derivatives_match_finite_differences():
    layout, stages = _tiny()
    jac_fg, hess_l = stagewise.derivatives(layout, stages, "tiny")
    rng = np.random.default_rng(3)
    w, par, lam = (rng.uniform(-1, 1, layout.nw), rng.uniform(0.5, 1.5, 2),
                   rng.standard_normal(layout.ng))
    x, p = ca.MX.sym("x", layout.nw), ca.MX.sym("p", 2)
    f, g = stagewise.nlp(layout, stages, x, p)
    fg = ca.Function("fg", [x, p], [f, g])
    f0, grad, g0, A = (np.array(ca.densify(a)) for a in jac_fg(w, par))
    np.testing.assert_allclose(f0.item(), float(fg(w, par)[0]))
    np.testing.assert_allclose(g0.ravel(), np.array(fg(w, par)[1]).ravel())

    def lag_grad(wv):
        _, gr, _, Av = (np.array(ca.densify(a)) for a in jac_fg(wv, par))
        return gr.ravel() + Av.T @ lam

    eps = 1e-6
    for i in range(layout.nw):
        e = np.zeros(layout.nw)
        e[i] = eps
        fp, gp = (np.array(a).ravel() for a in fg(w + e, par))
        fm, gm = (np.array(a).ravel() for a in fg(w - e, par))
        np.testing.assert_allclose(grad[i], (fp - fm)[0] / (2 * eps), rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(A[:, i], (gp - gm) / (2 * eps), rtol=1e-7, atol=1e-8)
        H = np.array(ca.densify(hess_l(w, par, 1.0, lam)))
        np.testing.assert_allclose(H[:, i], (lag_grad(w + e) - lag_grad(w - e)) / (2 * eps),
                                   rtol=1e-6, atol=1e-7)


def test_stage_functions_are_validated():
    layout, stages = _tiny()
    with pytest.raises(ValueError, match="dynamics=.*3 inputs"):
        stagewise.StageFunctions(stages.terminal, stages.path, stages.cost, stages.terminal)
    with pytest.raises(ValueError, match="terminal=.*casadi.Function"):
        stagewise.StageFunctions(stages.dynamics, stages.path, stages.cost, "lN")
    other = ms.StageLayout(2, np.ones(2), np.ones(1), 2)
    with pytest.raises(ValueError, match="n_path=1.*n_path=2"):
        stagewise.derivatives(other, stages)


def test_hess_lag_approximation_has_each_plugins_signature():
    layout, stages = _tiny()
    x, p = ca.MX.sym("x", layout.nw), ca.MX.sym("p", 2)
    f, g = stagewise.nlp(layout, stages, x, p)
    nlp = {"x": x, "p": p, "f": f, "g": g}
    H0 = ca.DM(np.diag(np.arange(1.0, layout.nw + 1)))
    H0[0, 1] = H0[1, 0] = 0.5
    rng = np.random.default_rng(5)
    w, par, lam = (rng.uniform(-1, 1, layout.nw), rng.uniform(0.5, 1.5, 2),
                   rng.standard_normal(layout.ng))
    full = stagewise.hess_lag_approximation("sqpmethod", nlp, H0)
    assert full.name_out() == ["hess_gamma_x_x"]
    np.testing.assert_array_equal(np.array(full(w, par, 2.0, lam)), 2.0 * np.array(H0))
    tri = stagewise.hess_lag_approximation("ipopt", nlp, H0)
    assert tri.name_out() == ["triu_hess_gamma_x_x"]
    np.testing.assert_array_equal(np.array(ca.densify(tri(w, par, 1.0, lam))),
                                  np.triu(np.array(H0)))
    fat = stagewise.hess_lag_approximation("fatrop", nlp, H0)
    assert fat.name_out() == ["grad_gamma_x", "hess_gamma_x_x"]
    jac_fg, _ = stagewise.derivatives(layout, stages, "tiny")
    _, gf, _, A = (np.array(ca.densify(a)) for a in jac_fg(w, par))
    np.testing.assert_allclose(np.array(fat(w, par, 1.0, lam)[0]).ravel(),
                               gf.ravel() + A.T @ lam, rtol=1e-12, atol=1e-12)


def _fatrop_whole_graph(ocp):
    """fatrop's own derivatives of the NLP as one graph (no cache)."""
    plugin, opts = ocp.solver_options("fatrop")
    S = ca.nlpsol("whole_fatrop", plugin, ocp.nlp, opts)
    return S.get_function("nlp_jac_g"), S.get_function("nlp_hess_l")


@pytest.mark.parametrize("thrust_rate", [np.inf, 5e3])
def test_fatrops_stagewise_derivatives_equal_its_whole_graph_ones(platform, thrust_rate):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=6, thrust_rate_max=thrust_rate,
                                           codegen=False))
    mine = stagewise.fatrop_functions(stagewise.derivatives(ocp, ocp.stage_functions, "t")[0],
                                      stagewise.linearisation(ocp, ocp.stage_functions, "t"))
    ref_jac, ref_hess = _fatrop_whole_graph(ocp)
    for name, ref in (("nlp_jac_g", ref_jac), ("nlp_hess_l", ref_hess)):
        fn = mine[name]
        assert fn.name() == name            # the cache takes a Function by its own name
        assert fn.name_in() == ref.name_in() and fn.name_out() == ref.name_out()
    for seed in range(3):
        w, par, lam = _point(ocp, seed)
        for name, args, ref in (("nlp_jac_g", (w, par), ref_jac),
                                ("nlp_hess_l", (w, par, 1.0, lam), ref_hess)):
            for out, a, b in zip(ref.name_out(), mine[name](*args), ref(*args), strict=True):
                a, b = np.array(ca.densify(a)), np.array(ca.densify(b))
                assert np.abs(b).max() > 0
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-11 * np.abs(b).max(),
                                           err_msg=f"{name}:{out}")


def test_the_nmpcs_fatrop_takes_the_stagewise_derivatives_and_solves_the_same(platform):
    ocp = NMPCProblem(platform, NMPCConfig(horizon=8, codegen=False))
    S = ocp.nlpsol("fatrop", max_iter=300)       # the cold start's iterations
    for name, inner in (("nlp_hess_l", "t_nlp_lin"), ("nlp_jac_g", "t_nlp_jac_fg")):
        called = {f.name() for f in S.get_function(name).find_functions()}
        assert inner.replace("t_", "nmpc_") in called, (name, called)
    plugin, opts = ocp.solver_options("fatrop", max_iter=300)
    whole = ca.nlpsol("whole_fatrop", plugin, ocp.nlp, opts)
    x0 = np.array([3.0, -2.0, 0.3, 0.5, -0.2, 0.01, 5e3, 8e3, 1e3, 0.4, -1.0, 2.0])
    par = ocp.parameters(x0, [1.0, 2.0, 0.1], [2e3, -1e3, 5e4])[0]
    lbw, ubw = ocp.bounds(x0)
    sols = []
    for solver in (S, whole):
        sol = solver(x0=ocp.initial_guess(x0), p=par, lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg)
        assert solver.stats()["success"]
        sols.append((np.array(sol["x"]).ravel(), solver.stats()["iter_count"]))
    assert sols[0][1] == sols[1][1]
    np.testing.assert_allclose(sols[0][0], sols[1][0], rtol=0, atol=1e-8)
