"""Dynamics consistency: the CasADi model against an independent NumPy implementation of the
paper's eqs. (1)-(8), AD Jacobians against finite differences, the derived values of docs/architecture.md."""

import math

import casadi as ca
import numpy as np
import pytest

from model import NW, NX, Platform, PowerCurve, VerenikiParams

# --- independent NumPy reference, written from the paper (not calling model/ code) ---------------
PAPER = dict(m=425e3, I_zz=1.8159e8, m_a=-7.791e4, rho=1025.0, C_a=0.55, C_d=0.8, R_uc=2.2,
             H_uc=6.3, R_lc=3.4, H_lc=3.0, d_AG=26.694, d_BD=18.241, tau_J=2.0, tau_phi=1.0,
             J_max=20e3, J_min=10.0, rate=0.84)


def ref_h():
    p = PAPER
    return p["H_uc"] - (-p["m_a"] / (p["rho"] * math.pi * p["C_a"]) - p["R_lc"] ** 2 * p["H_lc"]) \
        / p["R_uc"] ** 2


def ref_ode(x, u, w):
    p = PAPER
    h = ref_h()
    d_DG = p["d_AG"] / 2
    m_a = p["m_a"]
    m11 = p["m"] - 3 * m_a
    m33 = p["I_zz"] - (p["d_AG"] ** 2 + 2 * p["d_BD"] ** 2 + 2 * d_DG ** 2) * m_a
    kd = p["C_d"] * p["rho"] * (p["R_uc"] * (p["H_uc"] - h) + p["R_lc"] * p["H_lc"])
    ka = p["C_a"] * math.pi * p["rho"] * (p["R_uc"] ** 2 * (p["H_uc"] - h) + p["R_lc"] ** 2 * p["H_lc"])
    psi = x[2]
    c, s = math.cos(psi), math.sin(psi)
    Rm = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    uu, vv, r = x[3:6]
    corners = [(p["d_AG"], 0.0), (-d_DG, p["d_BD"]), (-d_DG, -p["d_BD"])]
    q = np.zeros(3)
    for i, (xi, yi) in enumerate(corners):
        vw = Rm[:2, :2].T @ w[2 * i:2 * i + 2]
        aw = Rm[:2, :2].T @ w[6 + 2 * i:8 + 2 * i]
        vrel = vw - np.array([uu - r * yi, vv + r * xi])
        f = ka * aw + kd * np.linalg.norm(vrel) * vrel           # eq. (2)
        q += np.array([f[0], f[1], xi * f[1] - yi * f[0]])        # eq. (3), s x f
    J, phi = x[6:9], x[9:12]
    d_DC = p["d_BD"]
    Bt = np.array([[1, 0, 0], [0, -1, -p["d_AG"]], [1, 0, -d_DC], [0, -1, d_DG],
                   [1, 0, d_DC], [0, -1, d_DG]])                  # eq. (8) as printed
    fc = np.ravel(np.column_stack([J * np.sin(phi), J * np.cos(phi)]))
    tau_c = Bt.T @ fc
    nu_dot = (q + w[12:15] + tau_c) / np.array([m11, m11, m33])  # eqs. (5)-(6)
    Jc = np.clip(u[0:3], p["J_min"], p["J_max"])
    J_dot = (Jc - J) / p["tau_J"]                                 # eq. (1) with the plant limits
    dphi = np.angle(np.exp(1j * (u[3:6] - phi)))
    phi_dot = np.clip(dphi / p["tau_phi"], -p["rate"], p["rate"])
    return np.concatenate([Rm @ x[3:6], nu_dot, J_dot, phi_dot])


def random_inputs(rng, n):
    for _ in range(n):
        x = np.concatenate([rng.uniform(-30, 30, 2), rng.uniform(-math.pi, math.pi, 1),
                            rng.normal(0, 0.5, 2), rng.normal(0, 0.01, 1),
                            rng.uniform(10, 20e3, 3), rng.uniform(-2 * math.pi, 2 * math.pi, 3)])
        u = np.concatenate([rng.uniform(-5e3, 25e3, 3), rng.uniform(-2 * math.pi, 4 * math.pi, 3)])
        w = np.concatenate([rng.normal(0, 0.5, 6), rng.normal(0, 0.3, 6), rng.normal(0, 5e3, 2),
                            rng.normal(0, 1e5, 1)])
        yield x, u, w


@pytest.fixture(scope="module")
def plat():
    return Platform(VerenikiParams())


def test_ode_matches_independent_numpy_reference(plat):
    rng = np.random.default_rng(1)
    worst = 0.0
    for x, u, w in random_inputs(rng, 150):
        got = np.asarray(plat.ode(x, u, w)).ravel()
        ref = ref_ode(x, u, w)
        # per-component relative error, floored at 1 % of its 3-group's largest entry: the
        # yaw acceleration is a small difference of moments of 1e5..1e6 N m, and the model
        # smooths |v| as sqrt(|v|^2 + 1e-12) (a 6e-9 N change of the drag per corner)
        group = np.repeat(np.abs(ref).reshape(4, 3).max(axis=1), 3)
        scale = np.maximum(np.abs(ref), 1e-2 * group)
        worst = max(worst, float(np.max(np.abs(got - ref) / scale)))
    assert worst <= 1e-10, worst


def test_nominal_ode_is_ode_in_calm_water(plat):
    rng = np.random.default_rng(2)
    for x, u, _ in random_inputs(rng, 20):
        np.testing.assert_allclose(np.asarray(plat.nominal_ode(x, u)),
                                   np.asarray(plat.ode(x, u, np.zeros(NW))), rtol=0, atol=0)


def test_smooth_ode_has_plain_lags_and_same_body_dynamics(plat):
    rng = np.random.default_rng(3)
    for x, u, w in random_inputs(rng, 20):
        a = np.asarray(plat.smooth_ode(x, u, w)).ravel()
        b = np.asarray(plat.ode(x, u, w)).ravel()
        np.testing.assert_allclose(a[:6], b[:6], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(a[6:9], (u[:3] - x[6:9]) / 2.0, rtol=1e-13)
        np.testing.assert_allclose(a[9:12], (u[3:6] - x[9:12]) / 1.0, rtol=1e-13)


@pytest.mark.parametrize("wrt", ["x", "u", "w"])
def test_ad_jacobians_match_central_differences(plat, wrt):
    fn = plat.ode
    jac = fn.factory("ode_jac", ["x", "u", "w"], [f"jac:xdot:{wrt}"])
    rng = np.random.default_rng(4)
    for x, u, w in random_inputs(rng, 10):
        # keep clear of the kinks of clip/saturation so that the FD is meaningful
        u[:3] = np.clip(u[:3], 100.0, 19e3)
        u[3:6] = x[9:12] + rng.uniform(-0.5, 0.5, 3)
        args = {"x": x, "u": u, "w": w}
        J_ad = np.asarray(jac(x=x, u=u, w=w)[f"jac_xdot_{wrt}"])
        base = args[wrt]
        J_fd = np.zeros_like(J_ad)
        for j in range(base.size):
            hstep = 1e-6 * max(1.0, abs(base[j]))
            plus, minus = base.copy(), base.copy()
            plus[j] += hstep
            minus[j] -= hstep
            fp = np.asarray(fn(**{**args, wrt: plus})["xdot"]).ravel()
            fm = np.asarray(fn(**{**args, wrt: minus})["xdot"]).ravel()
            J_fd[:, j] = (fp - fm) / (2 * hstep)
        np.testing.assert_allclose(J_ad, J_fd, rtol=1e-5, atol=1e-9 * max(1.0, np.abs(J_ad).max()))


def test_derived_values_match_design_and_paper():
    p = VerenikiParams()
    assert p.h == pytest.approx(4.376, rel=1e-3)
    assert p.m11 == pytest.approx(658_730, rel=1e-3)
    assert p.m33 == pytest.approx(3.167e8, rel=1e-3)
    assert p.m_a == pytest.approx(-7.791e4, rel=1e-3)        # recomputed from the geometry
    assert p.drag_factor == pytest.approx(1.183e4, rel=1e-3)
    assert p.d_DG == pytest.approx(p.d_AG / 2)
    # G is the centroid of the triangle A, B, C
    np.testing.assert_allclose(p.jet_positions.mean(axis=0), [0.0, 0.0], atol=1e-12)


def test_drag_is_dissipative_in_calm_water(plat):
    rng = np.random.default_rng(5)
    for _ in range(200):
        nu = rng.normal(0, [1.0, 1.0, 0.05])
        q = np.asarray(plat.q(nu)).ravel()
        assert float(nu @ q) <= 0.0


def test_mass_factor_scales_rigid_body_only():
    p = VerenikiParams()
    s = p.with_mass_factor(1.5)
    assert s.m == pytest.approx(1.5 * p.m) and s.I_zz == pytest.approx(1.5 * p.I_zz)
    assert s.m_a == pytest.approx(p.m_a) and s.h == pytest.approx(p.h)
    assert s.m11 == pytest.approx(1.5 * p.m - 3 * p.m_a)


@pytest.mark.parametrize("field,value,fragment", [
    ("m", -1.0, "m=-1"), ("m", 0.0, "must be > 0"), ("I_zz", float("nan"), "not finite"),
    ("J_min", 20e3, "J_min"), ("J_min", 0.0, "J_min"), ("tau_J", 0.0, "tau_J"),
    ("m_a_paper", 1.0, "m_a_paper"), ("rho", float("inf"), "rho"),
])
def test_nonphysical_parameters_raise(field, value, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(")):
        VerenikiParams(**{field: value})


def test_jet_wrench_matches_B_matrix(plat):
    rng = np.random.default_rng(6)
    J = rng.uniform(0, 2e4, 3)
    phi = rng.uniform(0, 2 * math.pi, 3)
    f = np.ravel(np.column_stack([J * np.sin(phi), J * np.cos(phi)]))
    np.testing.assert_allclose(np.asarray(plat.jet_wrench(J, phi)).ravel(), plat.B @ f, rtol=1e-14)


def test_eta_ddot_by_ad_matches_differentiated_kinematics(plat):
    rng = np.random.default_rng(7)
    x = next(random_inputs(rng, 1))[0]
    xdot = rng.normal(size=NX)
    c, s, r = math.cos(x[2]), math.sin(x[2]), xdot[2]
    Rm = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    Rdot = r * np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0]])
    expected = Rm @ xdot[3:6] + Rdot @ x[3:6]
    np.testing.assert_allclose(np.asarray(plat.eta_ddot(x, xdot)).ravel(), expected, rtol=1e-12)


def test_power_curve_views_agree_on_the_table(tmp_path):
    pc = PowerCurve()
    np.testing.assert_allclose(pc.power(pc.thrust_N), pc.power_W)
    smooth = pc.smooth()
    np.testing.assert_allclose([float(smooth(t)) for t in pc.thrust_N], pc.power_W, rtol=1e-9)
    # smooth view is differentiable and increasing over the operating range
    J = ca.MX.sym("J")
    dP = ca.Function("dP", [J], [ca.jacobian(smooth(J), J)])
    assert all(float(dP(t)) > 0 for t in np.linspace(1e3, 2e4, 20))
    # between the nodes the linear view interpolates linearly
    mid = 0.5 * (pc.thrust_N[3] + pc.thrust_N[4])
    assert pc.power(mid) == pytest.approx(0.5 * (pc.power_W[3] + pc.power_W[4]))


def test_power_curve_rejects_bad_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        PowerCurve(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("thrust_N,power_W\n0,1\n2,3\n1,4\n5,6\n")
    with pytest.raises(ValueError, match="increase strictly"):
        PowerCurve(bad)
    bad.write_text("T,P\n0,1\n")
    with pytest.raises(ValueError, match="header"):
        PowerCurve(bad)
    good = tmp_path / "good.csv"
    good.write_text("# a user's curve\nthrust_N,power_W\n0,0\n1e4,5e4\n2e4,2e5\n3e4,4e5\n")
    assert PowerCurve(good).power(5e3) == pytest.approx(2.5e4)


def test_shared_platform_is_one_instance_per_parameter_set():
    nominal = Platform.shared()
    assert Platform.shared(VerenikiParams()) is nominal
    heavy = Platform.shared(VerenikiParams().with_mass_factor(2.0))
    assert heavy is not nominal and heavy is Platform.shared(VerenikiParams().with_mass_factor(2.0))
    np.testing.assert_array_equal(heavy.M, Platform(VerenikiParams().with_mass_factor(2.0)).M)
    x, u, w = np.linspace(0.1, 1.2, NX), np.array([5e3, 6e3, 7e3, 0.3, 1.0, 2.0]), np.zeros(NW)
    np.testing.assert_array_equal(np.asarray(nominal.ode(x, u, w)),
                                  np.asarray(Platform().ode(x, u, w)))   # the same model
    with pytest.raises(ValueError, match="params="):
        Platform.shared({"m": 1.0})
