"""The static capability: closed forms, monotonicity, mirror symmetry, the direct problem
against an independent bisection."""

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import norm

from model import Platform
from model.wind import WindLoad
from sim.study.capability import (
    CASES,
    QUICK_DIRECTIONS,
    CapabilityConfig,
    IntensityRelation,
    MeanLoads,
    StaticCapability,
    static_capability,
    worst_failure,
)
from sim.study.capability.loads import wave_kinematics_std

PLATFORM = Platform()
P = PLATFORM.params


def drag_factor_by_hand():
    """C_d rho (R_uc (H_uc - h) + R_lc H_lc) of eq. (2), written out here."""
    return P.C_d * P.rho * (P.R_uc * (P.H_uc - P.h) + P.R_lc * P.H_lc)


def current_only_loads():
    """A load that only current drag produces: the intensity V is the current speed [m/s],
    flowing towards beta, through the model's own Morison expression at rest."""
    rel = IntensityRelation.parse("beaufort,wind_speed_m_s,hs_m,tp_s\n0,0.5,0,1\n1,1.0,0,1\n"
                                  "2,2.0,0,1\n3,4.0,0,1\n", "current-only", 0.0)
    V, beta = ca.SX.sym("V"), ca.SX.sym("beta")
    vb = ca.repmat(V * ca.vertcat(ca.cos(beta), ca.sin(beta)), 1, 3)
    tau = PLATFORM.morison(ca.DM.zeros(3), vb, ca.DM.zeros(2, 3))[0]
    fn = ca.Function("current_only", [V, beta], [tau, 0 * tau, tau])
    return SimpleNamespace(relation=rel, platform=PLATFORM, function=fn)


@pytest.fixture(scope="module")
def current_solver():
    return StaticCapability(current_only_loads())


@pytest.mark.parametrize("direction_deg", [0.0, 180.0])
@pytest.mark.parametrize("u", [0.5, 0.8, 1.0])
def test_current_along_the_symmetry_axis_intact(current_solver, direction_deg, u):
    # along x the three jets all push along -x (no moment: A on the axis, B and C mirrored),
    # so 3 k V^2 = 3 u J_max by hand
    k = drag_factor_by_hand()
    expected = math.sqrt(u * P.J_max / k)
    lim = current_solver.limit(math.radians(direction_deg), "intact", u)
    assert lim.wind_speed_m_s == pytest.approx(expected, rel=1e-6)
    np.testing.assert_allclose(lim.J, u * P.J_max, rtol=1e-6)


@pytest.mark.parametrize("direction_deg", [0.0, 180.0])
def test_current_along_the_symmetry_axis_jet_A_failed(current_solver, direction_deg):
    # B and C push along -x at u J_max; A idles at J_min on the axis, pushing along -x too
    k, u = drag_factor_by_hand(), 0.8
    expected = math.sqrt((2 * u * P.J_max + P.J_min) / (3 * k))
    lim = current_solver.limit(math.radians(direction_deg), "jet_A_failed", u)
    assert lim.wind_speed_m_s == pytest.approx(expected, rel=1e-6)
    assert lim.J[0] == pytest.approx(P.J_min)


def mean_drag_by_hand(U, sigma):
    """E[|X| X] for X ~ N(U, sigma^2), the mean of the quadratic drag over Gaussian waves."""
    if sigma == 0:
        return U * abs(U)
    a = U / sigma
    return (U**2 + sigma**2) * (2 * norm.cdf(a) - 1) + 2 * U * sigma * norm.pdf(a)


@pytest.fixture(scope="module")
def default_loads():
    return MeanLoads(IntensityRelation.default())


def test_default_loads_along_x_match_a_hand_balance(default_loads):
    # wind, current and waves along +x give no y force and no moment (the platform's mirror
    # symmetry), so the intact limit solves X(V) = 3 u J_max with X written out independently
    rel, k, u = default_loads.relation, drag_factor_by_hand(), 0.8
    wind = WindLoad()

    def X(V):
        s = rel.at(V)
        sigma = wave_kinematics_std(s.hs_m, s.tp_s, "pm")[0]
        return wind(0.0, np.zeros(3), V, 0.0)[0] + 3 * k * mean_drag_by_hand(
            s.current_speed_m_s, sigma)

    expected = brentq(lambda V: X(V) - 3 * u * P.J_max, 1.0, rel.max_wind_speed_m_s, xtol=1e-6)
    lim = StaticCapability(default_loads).limit(0.0, "intact", u)
    # the model's mean is a 64-node Gauss-Hermite rule on the kinked |v| v: ~0.1 % of the drag
    assert lim.wind_speed_m_s == pytest.approx(expected, abs=0.02)


@pytest.mark.parametrize("V", [3.0, 3.4, 10.0, 20.0])
def test_mean_water_load_is_the_gaussian_mean_of_the_drag(default_loads, V):
    parts = default_loads.parts(V, 0.0)
    # the default relation's current follows DNV-ST-0111's table: 0.5 m/s at 3.4 m/s, 0.75 above
    k, U = drag_factor_by_hand(), default_loads.relation.at(V).current_speed_m_s
    assert parts["current_m_s"] == pytest.approx(U)
    assert parts["current"][0] == pytest.approx(3 * k * U**2, rel=1e-9)
    total_water = parts["current"][0] + parts["waves"][0]
    assert total_water == pytest.approx(3 * k * mean_drag_by_hand(U, parts["sigma_u_m_s"]),
                                        rel=2e-3)
    assert parts["waves"][0] > 0                      # waves raise the mean current drag
    assert abs(parts["waves"][2]) < 1e-6 * abs(parts["waves"][0])   # no mean yaw moment


def test_waves_without_current_have_no_mean_load():
    rel = IntensityRelation.default(current_speed_m_s=0.0)
    parts = MeanLoads(rel).parts(15.0, 0.3)
    assert np.max(np.abs(parts["waves"])) < 1e-6 * 3 * drag_factor_by_hand()
    assert parts["sigma_u_m_s"] > 0.5


@pytest.fixture(scope="module")
def quick_static():
    return {u: static_capability(CapabilityConfig(directions_deg=QUICK_DIRECTIONS,
                                                  utilisation_limit=u))
            for u in (0.6, 0.8, 1.0)}


def test_a_failure_never_increases_capability(quick_static):
    for res in quick_static.values():
        intact = np.asarray(res.curves["intact"].limit_wind_speed_m_s)
        for case in CASES[1:]:
            assert np.all(np.asarray(res.curves[case].limit_wind_speed_m_s) <= intact + 1e-9)
        assert np.all(np.asarray(res.curves["intact"].dp_number)
                      >= np.asarray(res.worst.dp_number))


def test_a_larger_utilisation_never_decreases_capability(quick_static):
    for case in CASES:
        a, b, c = (np.asarray(quick_static[u].curves[case].limit_wind_speed_m_s)
                   for u in (0.6, 0.8, 1.0))
        assert np.all(a <= b + 1e-9) and np.all(b <= c + 1e-9)
        assert np.any(a < b)


def test_limits_are_in_range_and_jets_within_their_bounds(quick_static):
    res = quick_static[0.8]
    for case, curve in res.curves.items():
        u = np.asarray(curve.utilisation)
        assert np.all(u <= 0.8 + 1e-7) and np.all(u >= P.J_min / P.J_max - 1e-9)
        # at the limit some jet is at the utilisation limit (otherwise it was not a limit)
        assert np.all(np.max(u, axis=1) == pytest.approx(0.8, abs=1e-6)), case
        v = np.asarray(curve.limit_wind_speed_m_s)
        assert np.all((v > 0) & (v < res.relation.max_wind_speed_m_s))


def test_mirror_symmetry_about_the_x_axis(quick_static):
    res = quick_static[0.8]
    dirs = np.asarray(QUICK_DIRECTIONS)
    mirror = [list(dirs).index((360 - d) % 360) for d in dirs]
    swap = {"intact": "intact", "jet_A_failed": "jet_A_failed", "jet_B_failed": "jet_C_failed",
            "jet_C_failed": "jet_B_failed"}
    for case, other in swap.items():
        v = np.asarray(res.curves[case].limit_wind_speed_m_s)
        w = np.asarray(res.curves[other].limit_wind_speed_m_s)[mirror]
        np.testing.assert_allclose(v, w, rtol=1e-6)
        u = np.asarray(res.curves[case].utilisation)
        uw = np.asarray(res.curves[other].utilisation)[mirror][:, [0, 2, 1]]   # B <-> C
        np.testing.assert_allclose(u, uw, atol=1e-5)


def test_worst_failure_is_the_envelope(quick_static):
    res = quick_static[0.8]
    limits = np.array([res.curves[c].limit_wind_speed_m_s for c in CASES[1:]])
    np.testing.assert_allclose(res.worst.limit_wind_speed_m_s, limits.min(axis=0))
    for i, name in enumerate(res.worst_case):
        assert res.curves[name].limit_wind_speed_m_s[i] == res.worst.limit_wind_speed_m_s[i]
    again, _ = worst_failure(res.curves)
    assert again == res.worst


@pytest.mark.parametrize("case,direction_deg", [("intact", 60.0), ("jet_A_failed", 120.0),
                                                 ("jet_C_failed", 250.0)])
def test_direct_problem_agrees_with_bisection_on_the_convex_problem(default_loads, case,
                                                                    direction_deg):
    solver = StaticCapability(default_loads)
    beta = math.radians(direction_deg)
    direct = solver.limit(beta, case, 0.8)
    bisect = solver._bisect(beta, case, 0.8, tol=1e-4)
    assert direct.method == "nlp" and bisect.method == "bisection"
    # the convex problem frees the failed jet's 10 N and drops the others' J_min floor: a few mm/s
    assert direct.wind_speed_m_s == pytest.approx(bisect.wind_speed_m_s, abs=3e-3)
    # r(V) is the least largest utilisation: at the limit it is the limit
    assert solver.ratio(beta, direct.wind_speed_m_s, case)[0] == pytest.approx(0.8, abs=1e-3)
