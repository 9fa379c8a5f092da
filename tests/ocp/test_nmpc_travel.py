"""The NMPC's azimuth-travel cost ``w_travel``: its value, derivatives, effect and checks."""

import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from model import Platform
from ocp.nmpc import NMPCConfig
from ocp.nmpc.layout import NPW, U_SCALE, X_SCALE
from ocp.nmpc.problem import NMPCProblem, travel_term
from ocp.registry import make_controller
from sim import TASKS

PLATFORM = Platform()


def _stage_cost_inputs(ocp, rng, same_angles: bool):
    z = rng.uniform(-1, 1, 12)
    z[6:9] = rng.uniform(1, 10, 3)                 # thrusts [kN]
    v = np.concatenate([rng.uniform(1, 10, 3), rng.uniform(-1, 1, 3)])
    if same_angles:
        v[3:6] = z[9:12]                           # commands at the jets' angles
    return (z, v, rng.uniform(-1, 1, 3), rng.uniform(1e3, 1e4, 3), ocp.config.q_eta,
            ocp.config.q_nu)


def test_travel_term_is_the_smoothed_absolute_change():
    x = ca.SX.sym("x", 3)
    f = ca.Function("t", [x], [travel_term(x, 0.01)])
    assert float(f([0.0, 0.0, 0.0])) == 0.0
    # far from zero: |x| less the smoothing width, to second order in eps/|x|
    assert float(f([0.5, -1.0, 2.0])) == pytest.approx(3.5 - 3 * 0.01, abs=1e-3)
    assert float(f([0.3, 0.0, 0.0])) == pytest.approx(float(f([-0.3, 0.0, 0.0])))


def test_travel_cost_vanishes_for_commands_at_the_jets_angles():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=5))
    rng = np.random.default_rng(0)
    for same, changes in ((True, False), (False, True)):
        z, v, ref, Js, q_eta, q_nu = _stage_cost_inputs(ocp, rng, same)
        l0 = float(ocp.stage_cost(z, v, ref, Js, q_eta, q_nu, 0.0, 0.01))
        l5 = float(ocp.stage_cost(z, v, ref, Js, q_eta, q_nu, 5.0, 0.01))
        assert (abs(l5 - l0) > 1e-3) == changes
        if changes:              # h w_travel sum J_s/(J_s + travel_load) |dphi| to the smoothing
            dphi = U_SCALE[3:6] * v[3:6] - X_SCALE[9:12] * z[9:12]
            load = Js / (Js + ocp.config.travel_load)
            assert l5 - l0 == pytest.approx(ocp.h * 5.0 * (load * np.abs(dphi)).sum(), rel=0.05)


def _travel_cost(ocp, load, dphi, w=5.0):
    """The travel part of the stage cost [-] of jets whose steady-state target is ``load`` [N],
    commanded by ``dphi`` [rad]."""
    rng = np.random.default_rng(3)
    z, v, ref, _, q_eta, q_nu = _stage_cost_inputs(ocp, rng, True)
    Js = np.asarray(load, float)
    v[3:6] = z[9:12] + np.asarray(dphi, float) / U_SCALE[3:6]
    return (float(ocp.stage_cost(z, v, ref, Js, q_eta, q_nu, w, 0.03))
            - float(ocp.stage_cost(z, v, ref, Js, q_eta, q_nu, 0.0, 0.03)))


def test_travel_is_weighted_by_the_jets_load_so_an_idle_jet_turns_almost_freely():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=5))
    p, J_half = PLATFORM.params, ocp.config.travel_load
    slew = [0.5, 0.0, 0.0]
    full, half, idle = (_travel_cost(ocp, [J, 5e3, 5e3], slew) for J in (p.J_max, J_half, p.J_min))
    share = lambda J: J / (J + J_half)                              # noqa: E731
    assert full > 0 and half == pytest.approx(full * 0.5 / share(p.J_max), rel=1e-9)
    assert idle == pytest.approx(full * share(p.J_min) / share(p.J_max), rel=1e-9)
    assert idle < 0.01 * full                   # calm water (J_s = J_min): the slew is free
    # the same slew of another jet at the same load costs the same
    assert _travel_cost(ocp, [5e3, p.J_max, 5e3], [0.0, 0.5, 0.0]) == pytest.approx(full)


def test_travel_cost_gradient_and_curvature_match_finite_differences():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(mode="converged", horizon=5, hessian="gauss-newton",
                                           solver="sqp"))
    z, v, ref, Js, q_eta, q_nu = _stage_cost_inputs(ocp, np.random.default_rng(1), False)
    zs, vs, w = ca.SX.sym("z", 12), ca.SX.sym("v", 6), ca.SX.sym("w")
    zv = ca.vertcat(zs, vs)
    travel = ca.Function("t", [zs, vs, w], [ocp.stage_cost(zs, vs, ref, Js, q_eta, q_nu, w, 0.01)
                                            - ocp.stage_cost(zs, vs, ref, Js, q_eta, q_nu, 0, 0.01)])
    grad = ca.Function("g", [zs, vs, w], [ca.gradient(travel(zs, vs, w), zv)])
    x, eps = np.concatenate([z, v]), 1e-6
    g = np.asarray(grad(z, v, 2.0)).ravel()
    for i in range(18):
        e = np.zeros(18)
        e[i] = eps
        fd = (float(travel(*np.split(x + e, [12]), 2.0))
              - float(travel(*np.split(x - e, [12]), 2.0))) / (2 * eps)
        assert g[i] == pytest.approx(fd, rel=1e-6, abs=1e-8)
    # its curvature enters the Gauss-Newton Hessian exactly (the term is convex: its load
    # weights are parameters of the OCP)
    H1 = np.asarray(ocp.gn_stage(z, v, ref, Js, q_eta, q_nu, 2.0, 0.01))
    H0 = np.asarray(ocp.gn_stage(z, v, ref, Js, q_eta, q_nu, 0.0, 0.01))
    gp = lambda xx: np.asarray(grad(*np.split(xx, [12]), 2.0)).ravel()    # noqa: E731
    for i in (9, 10, 11, 15, 16, 17):
        e = np.zeros(18)
        e[i] = eps
        np.testing.assert_allclose((H1 - H0)[:, i], (gp(x + e) - gp(x - e)) / (2 * eps),
                                   rtol=1e-5, atol=1e-6)
    assert np.linalg.eigvalsh(H1 - H0).min() > -1e-9


def _plan_travel(ocp, x0, pose_weights, d_hat=(0.0, 0.0, 0.0)):
    out = ocp.solve("fatrop", x0, np.zeros(3), np.asarray(d_hat, float), ocp.initial_guess(x0),
                    max_iter=500, pose_weights=pose_weights)
    phi = np.vstack([x0[9:12], out["u_plan"][3:6].T])
    return np.abs(np.diff(phi, axis=0)).sum(), out


#: a steady push [N, N, N m] in {I}: it loads the jets (their steady-state target J_s)
PUSH = (6e3, 3e3, 0.0)


def test_a_higher_travel_weight_gives_a_plan_with_less_azimuth_travel_under_load():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=20))
    x0 = PLATFORM.initial_state(TASKS["A"].eta_start)
    base = ocp.pose_weights.copy()
    travel = []
    for w in (0.0, 3.0, 30.0):
        pw = base.copy()
        pw[NPW - 2] = w
        t, out = _plan_travel(ocp, x0, pw, PUSH)
        assert out["max_violation"] < 1e-6
        travel.append(t)
    assert travel[0] > travel[1] > travel[2]
    # the run-time weight acts as the config's does
    ocp3 = NMPCProblem(PLATFORM, NMPCConfig(horizon=20, w_travel=3.0))
    assert ocp3.pose_weights[NPW - 2] == 3.0
    assert _plan_travel(ocp3, x0, None, PUSH)[0] == pytest.approx(travel[1], rel=1e-6)


def test_the_travel_weight_holds_loaded_jets_and_lets_idle_ones_turn():
    # no disturbance: every jet's target is J_min, its travel weighs J_min / (J_min + travel_load)
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=20))
    x0 = PLATFORM.initial_state(TASKS["A"].eta_start)
    t0, t30 = [], []
    for w, out in ((0.0, t0), (30.0, t30)):
        pw = ocp.pose_weights.copy()
        pw[NPW - 2] = w
        out.append(_plan_travel(ocp, x0, pw)[0])
        out.append(_plan_travel(ocp, x0, pw, PUSH)[0])
    # loaded, the plan all but stops turning its jets (measured 0.2 % of its travel at 0);
    # idle, it still turns them (the cold start's slews to the approach, measured 67 %)
    assert t30[1] < 0.05 * t0[1]
    assert t30[0] > 0.5 * t0[0]


@pytest.mark.parametrize("settings, name", [
    ({"w_travel": -1.0}, "w_travel"), ({"w_travel": float("nan")}, "w_travel"),
    ({"travel_smoothing": 0.0}, "travel_smoothing"), ({"travel_smoothing": -0.1},
                                                      "travel_smoothing"),
])
def test_bad_travel_settings_raise_value_error_naming_the_field(settings, name):
    with pytest.raises(ValueError, match=name):
        make_controller("nmpc", PLATFORM, TASKS["A"].problem(), **settings)


def test_cli_rejects_a_negative_travel_weight_in_one_line():
    r = subprocess.run([sys.executable, "-m", "sim.cli", "run", "--task", "A", "--controller",
                        "nmpc", "--calm", "--sensor", "ideal", "--set", "w_travel=-2",
                        "--no-plots"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "w_travel" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_detuning_scales_the_travel_weight_as_the_pose_weights():
    base = NMPCConfig(w_travel=6.0)
    slow, sharp = base.scaled(0.5), base.scaled(2.0)
    assert slow.w_travel == pytest.approx(6.0 * 0.5**4)
    assert slow.q_eta[0] / base.q_eta[0] == pytest.approx(slow.w_travel / base.w_travel)
    assert sharp.w_travel == 6.0                  # a sharper NMPC keeps the shipped weight
