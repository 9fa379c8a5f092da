"""The Laguerre MPC of Sec. IV-B: Laguerre math, prediction integrals, gain, stability, closed loop."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad_vec
from scipy.special import eval_laguerre

from model import Platform
from ocp.lmpc.controller import (
    TUNINGS,
    LaguerreMPC,
    LaguerreMPCConfig,
    LaguerreMPCDesign,
    augmented_model,
    critical_alpha,
    stability_table,
)
from ocp.lmpc.laguerre import (
    LaguerreBasis,
    laguerre_functions,
    laguerre_gram,
    laguerre_initial,
    laguerre_matrix,
    laguerre_rodrigues,
    phi_block_exponential,
    phi_sylvester,
    prediction_gramian,
)
from ocp.registry import make_controller
from sim import TASKS, simulate
from sim.environment import ConstantCurrent

# --- Laguerre functions ---------------------------------------------------------------------


@pytest.mark.parametrize("p,N", [(0.05, 3), (0.3, 6), (1.0, 10)])
def test_laguerre_functions_are_orthonormal_on_zero_to_infinity(p, N):
    # independent of the code's Lyapunov route: adaptive quadrature of the analytic formula (83)
    G, err = quad_vec(lambda t: np.outer(*[laguerre_rodrigues(t, p, N)[:, 0]] * 2), 0.0, np.inf,
                      epsabs=1e-12, epsrel=1e-12)
    assert err < 1e-9
    assert np.abs(G - np.eye(N)).max() < 1e-8
    assert np.abs(laguerre_gram(p, N) - np.eye(N)).max() < 1e-8


@pytest.mark.parametrize("p,N", [(0.06, 3), (0.5, 8)])
def test_state_space_form_matches_the_analytic_formula(p, N):
    t = np.linspace(0.0, 12.0 / p, 41)
    L_ss = laguerre_functions(t, p, N)                  # exp(A_p t) L(0), eq. (94)
    L_83 = laguerre_rodrigues(t, p, N)                  # eq. (83) by Leibniz' rule
    # a third, independent form: sqrt(2p) e^{-pt} L_{i-1}(2pt) with scipy's Laguerre polynomials
    L_sp = np.array([math.sqrt(2 * p) * np.exp(-p * t) * eval_laguerre(i, 2 * p * t)
                     for i in range(N)])
    assert np.abs(L_ss - L_83).max() < 1e-10
    assert np.abs(L_83 - L_sp).max() < 1e-10
    assert np.allclose(L_ss[:, 0], laguerre_initial(p, N))
    assert np.allclose(np.diag(laguerre_matrix(p, N)), -p)
    assert np.allclose(np.tril(laguerre_matrix(p, N), -1)[np.tril_indices(N, -1)], -2 * p)


# --- prediction: phi(tau), Omega, Psi -------------------------------------------------------

BASIS = LaguerreBasis((0.05, 0.1, 0.2), (3, 2, 4))


def _phi_quadrature(A_a, B, basis, tau):
    """Eq. (92) by adaptive quadrature, the Laguerre functions from the analytic formula (83)."""
    def lblock(g):
        out = np.zeros((basis.m, basis.n_coef))
        for j, (pj, Nj) in enumerate(zip(basis.p, basis.N, strict=True)):
            out[j, basis.slices[j]] = laguerre_rodrigues(g, pj, Nj)[:, 0]
        return out
    val, err = quad_vec(lambda g: sla.expm(A_a * (tau - g)) @ B @ lblock(g), 0.0, tau,
                        epsabs=1e-12, epsrel=1e-12)
    return val


@pytest.mark.parametrize("alpha", [0.0, 0.03, -0.02])
@pytest.mark.parametrize("tau", [0.7, 25.0])
def test_phi_from_the_sylvester_equation_equals_quadrature_of_92(alpha, tau):
    A, B = augmented_model()
    A_a = A - alpha * np.eye(9)
    ref = _phi_quadrature(A_a, B, BASIS, tau)
    scale = np.abs(ref).max()
    # (93)'s right-hand side is a difference of O(1) terms for small tau, amplified by the
    # inverse separation of A_alpha and A_p (alpha = 0.03 vs p = 0.05): measured <= 1.5e-9
    assert np.abs(phi_sylvester(A_a, B, BASIS, tau) - ref).max() < 1e-8 * scale
    assert np.abs(phi_block_exponential(A_a, B, BASIS, tau) - ref).max() < 1e-12 * scale


def test_sylvester_is_refused_where_it_is_singular_and_the_design_falls_back():
    A, B = augmented_model()
    with pytest.raises(ValueError, match="singular"):
        phi_sylvester(A - 0.1 * np.eye(9), B, BASIS, 3.0)      # alpha = p_2
    cfg = TUNINGS["A"]
    d = LaguerreMPCDesign(dataclasses.replace(cfg, alpha=cfg.p[0]))  # alpha = p_j of the tuning
    ref = phi_block_exponential(d.A_alpha, d.B, d.basis, 3.0)
    assert np.allclose(d.phi(3.0), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("alpha", [0.0, 0.04])
def test_omega_and_psi_in_closed_form_match_adaptive_quadrature(alpha):
    A, B = augmented_model()
    A_a = A - alpha * np.eye(9)
    Q = np.diag([3.0, 2.0, 1.0, 0.5, 0.4, 0.3, 1.0, 2.0, 0.7])
    T_p = 80.0

    def integrand(s):
        G = np.hstack([sla.expm(A_a * s), phi_block_exponential(A_a, B, BASIS, s)])
        return G.T @ Q @ G

    ref, err = quad_vec(integrand, 0.0, T_p, epsabs=0.0, epsrel=1e-11)
    H = prediction_gramian(A_a, B, Q, BASIS, T_p)
    n = 9
    for blk in (np.s_[n:, n:], np.s_[n:, :n]):        # int phi Q phi^T ; Psi
        assert np.abs(H[blk] - ref[blk]).max() < 1e-9 * np.abs(ref[blk]).max()


# --- the gain --------------------------------------------------------------------------------


def test_augmented_model_is_controllable_and_position_weight_gives_detectability():
    A, B = augmented_model()
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(9)])
    assert np.linalg.matrix_rank(ctrb) == 9
    assert np.allclose(np.linalg.eigvals(A), 0.0, atol=1e-6)
    # without pose weights the pose is an unobservable mode at 0: refused
    with pytest.raises(ValueError, match="detectable"):
        LaguerreMPCConfig(Q=(1.0,) * 6 + (0.0, 1.0, 1.0))


def test_gain_approaches_the_continuous_lqr_gain():
    """alpha = 0, long horizon, many Laguerre functions: K_mpc -> W^-1 B^T P of the CARE.

    Measured (Task A weights), relative Frobenius difference: the shipped N = 3, p = 0.045,
    T_p = 250 s: 0.29; N = 12, p = 0.05, T_p = 1000 s: 9.4e-4; N = 14, T_p = 2000 s: 3.0e-4.
    """
    base = dataclasses.replace(TUNINGS["A"], alpha=0.0)
    coarse = LaguerreMPCDesign(base)
    fine = LaguerreMPCDesign(dataclasses.replace(base, T_p=2000.0, N=(14, 14, 14),
                                                 p=(0.05, 0.05, 0.05)))
    A, B = augmented_model()
    P = sla.solve_continuous_are(A, B, base.Q_matrix, base.W_matrix)
    K_lqr = np.linalg.solve(base.W_matrix, B.T @ P)
    assert np.allclose(fine.lqr_gain(), K_lqr)
    rel_fine = np.linalg.norm(fine.K - K_lqr) / np.linalg.norm(K_lqr)
    rel_coarse = np.linalg.norm(coarse.K - K_lqr) / np.linalg.norm(K_lqr)
    assert rel_fine < 1e-3
    assert rel_fine < 0.05 * rel_coarse          # more functions and horizon: much closer
    # and the closed-loop eigenvalues agree too
    lam_f = np.linalg.eigvals(A - B @ fine.K)
    lam_l = np.linalg.eigvals(A - B @ K_lqr)
    dist = np.abs(lam_f[:, None] - lam_l[None, :]).min(axis=1)   # repeated eigenvalues per axis
    assert dist.max() < 1e-3 * np.abs(lam_l).max()


def test_gain_is_eq_100_and_the_initial_value_of_the_optimal_trajectory():
    d = LaguerreMPCDesign(TUNINGS["A"])
    x = np.array([0.1, -0.2, 0.01, 0.003, 0.001, 1e-4, -20.0, -20.0, -0.35])
    eta = d.coefficients(x)
    # eq. (97) is the minimiser of eta^T Omega eta + 2 eta^T Psi x: zero gradient
    assert np.allclose(d.Omega @ eta + d.Psi @ x, 0.0, atol=1e-10 * np.abs(d.Psi @ x).max())
    # eq. (99): f_fb_dot(0) = L(0) block @ eta = -K x
    assert np.allclose(d.basis.C_L @ eta, -d.K @ x)


@pytest.mark.parametrize("task", ["A", "B"])
def test_shipped_tunings_are_asymptotically_stable(task):
    d = LaguerreMPCDesign(TUNINGS[task])
    lam = d.closed_loop_eigenvalues()
    assert lam.shape == (9,) and np.max(lam.real) < -0.01
    assert np.allclose(lam, np.linalg.eigvals(d.A - d.B @ d.K)[np.argsort(
        -np.linalg.eigvals(d.A - d.B @ d.K).real)])


@pytest.mark.parametrize("task", ["A", "B"])
def test_which_alpha_keeps_the_closed_loop_stable(task):
    cfg = TUNINGS[task]
    a_crit = critical_alpha(cfg)
    assert 0.0 < a_crit < 1.0
    rows = stability_table(cfg, [-0.05, -0.01, cfg.alpha, 0.0, 0.5 * a_crit, 0.98 * a_crit,
                                 1.02 * a_crit, 1.5 * a_crit])
    stable = [r["stable"] for r in rows]
    assert stable == [True] * 6 + [False] * 2
    # negative alpha (growing weight) adds stability margin, positive alpha removes it
    m = [r["max_real"] for r in rows]
    assert m[0] < m[1] < m[2] < m[4] < m[5]


@pytest.mark.parametrize("task", ["A", "B"])
def test_shipped_tunings_tolerate_the_jet_lag_and_a_filtered_gps(task):
    d = LaguerreMPCDesign(TUNINGS[task])
    # consistency: with a negligible jet lag and no filter the loop is the design's (80)
    lam = d.lagged_loop_eigenvalues(jet_lag_s=1e-4, filter_order=0)
    slow = lam[np.abs(lam) < 1.0]
    assert slow.size == 9
    dist = np.abs(slow[:, None] - d.closed_loop_eigenvalues()[None, :]).min(axis=1)
    assert dist.max() < 1e-3
    # 2 s thrust lag and a 4th-order 0.1 Hz Butterworth (4.2 s group delay) on the pose
    lam = d.lagged_loop_eigenvalues(jet_lag_s=2.0, filter_order=4, cutoff_hz=0.1)
    zeta = -lam.real / np.abs(lam)
    assert zeta.min() > 0.3
    # the same lags destabilise the loop at twice the bandwidth: the analysis discriminates
    fast = LaguerreMPCDesign(TUNINGS[task].scaled(2.0)).lagged_loop_eigenvalues()
    assert fast.real.max() > 0.0
    with pytest.raises(ValueError, match="filter_order"):
        d.lagged_loop_eigenvalues(filter_order=2)


def test_aggressiveness_time_scales_the_closed_loop_exactly():
    base = TUNINGS["A"]
    lam1 = LaguerreMPCDesign(base).closed_loop_eigenvalues()
    lam2 = LaguerreMPCDesign(base.scaled(1.7)).closed_loop_eigenvalues()
    assert np.allclose(np.sort_complex(lam2), 1.7 * np.sort_complex(lam1), rtol=1e-6, atol=1e-9)
    ctrl = make_controller("lmpc", Platform(), TASKS["A"].problem(), aggressiveness=1.7)
    assert np.allclose(ctrl.K, LaguerreMPCDesign(base.scaled(1.7)).K)


def test_prediction_matrices_predict_the_augmented_model():
    d = LaguerreMPCDesign(dataclasses.replace(TUNINGS["A"], alpha=0.02))
    x0 = np.array([0.05, 0.0, 0.001, 0.0, 0.002, 0.0, -20.0, -15.0, -0.3])
    eta = d.coefficients(x0)
    taus = np.array([0.0, 5.0, 40.0])
    P = d.prediction_matrices(taus)
    # reference: integrate x' = A x + B u, f' = u with u(tau) = e^{alpha tau} Lblk(tau) eta
    n, nc = 9, d.basis.n_coef
    F = np.zeros((n + 3 + nc, n + 3 + nc))
    F[:n, :n] = d.A
    F[:n, n + 3:] = d.B @ d.basis.C_L
    F[n:n + 3, n + 3:] = d.basis.C_L
    F[n + 3:, n + 3:] = d.basis.A_L.T + d.alpha * np.eye(nc)
    z0 = np.concatenate([x0, np.zeros(3), eta])
    for k, tau in enumerate(taus):
        z = sla.expm(F * tau) @ z0
        x_pred = P["expA"][k] @ x0 + P["phi_T_unweighted"][k] @ eta
        assert np.allclose(x_pred, z[:n], rtol=1e-9, atol=1e-9 * np.abs(z[:n]).max())
        assert np.allclose(P["input_integral"][k] @ eta, z[n:n + 3], rtol=1e-8, atol=1e-14)
        assert np.allclose(P["input_rate"][k] @ eta, d.basis.C_L @ z[n + 3:], atol=1e-14)
    assert np.allclose(P["input_rate"][0] @ eta, -d.K @ x0)
    assert P["phi_T"].shape == (3, 9, nc) and P["L0_block"].shape == (3, nc)


# --- invalid settings --------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [
    {"N": (3, 0, 3)}, {"N": (3, 2.5, 3)}, {"p": (0.1, 0.0, 0.1)}, {"p": (-0.1, 0.1, 0.1)},
    {"T_p": 0.0}, {"T_p": -5.0}, {"Q": (1.0, -1.0) + (1.0,) * 7},
    {"Q": tuple((np.eye(9) + 3.0 * (np.eye(9, k=6) + np.eye(9, k=-6))).ravel())},  # indefinite
    {"Q": (1.0,) * 8}, {"W": (1.0, 0.0, 1.0)}, {"W": (1.0, 1.0, -2.0)},
    {"W": (1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)},              # not symmetric
    {"alpha": float("nan")}, {"derivatives": "magic"}, {"derivative_filter_s": -1.0},
    {"dt": 0.0},
])
def test_invalid_settings_raise_value_error(bad):
    with pytest.raises(ValueError):
        make_controller("lmpc", Platform(), TASKS["A"].problem(), **bad)


def test_unknown_setting_and_bad_aggressiveness_raise_value_error():
    with pytest.raises(ValueError, match="not known"):
        make_controller("lmpc", Platform(), TASKS["A"].problem(), kp=1.0)
    with pytest.raises(ValueError, match="aggressiveness"):
        make_controller("lmpc", Platform(), TASKS["A"].problem(), aggressiveness=-1.0)


# --- closed loop on the real plant -------------------------------------------------------------


class _Recorder:
    """Wraps a controller and keeps its info dicts."""

    def __init__(self, ctrl):
        self.ctrl, self.infos = ctrl, []
        self.name, self.dt, self.config = ctrl.name, ctrl.dt, ctrl.config

    def reset(self, t0, m):
        self.infos.clear()
        self.ctrl.reset(t0, m)

    def step(self, t, m):
        u, info = self.ctrl.step(t, m)
        self.infos.append(info)
        return u, info


def _in_target(res):
    # the tasks' 5 m target circle and 10 deg heading tolerance (sim/tasks.py)
    m = res.metrics
    return (m["in_target_at_end"] and math.hypot(*m["final_position_m"]) <= 5.0
            and abs(m["final_heading_deg"]) <= 10.0)


def test_task_a_ends_in_target_circle_at_zero_heading():
    res = simulate("A", "lmpc")
    assert _in_target(res)
    assert res.metrics["time_to_target_s"] is not None
    assert res.metrics["controller_failures"] == 0
    # the shipped tuning stays inside the thrust limit in calm water
    assert max(res.metrics["thrust_command_on_bound_fraction"]) == 0.0


def test_task_a_against_a_current_and_the_integral_action():
    env = ConstantCurrent(0.5, TASKS["A"].disturbance_direction)
    res = simulate("A", "lmpc", environment=env, t_final=400.0)
    assert _in_target(res)
    # f_fb is an integrator: no steady offset against the constant current (measured 9.3 mm)
    assert math.hypot(*res.metrics["final_position_m"]) < 0.05


def test_task_b_holds_station_against_a_current_with_differenced_derivatives():
    env = ConstantCurrent(0.5, TASKS["B"].disturbance_direction)
    res = simulate("B", "lmpc", environment=env, t_final=200.0,
                   controller_settings={"derivatives": "difference"})
    # the task's 5 m target circle; measured 1.5 m
    assert _in_target(res) and res.metrics["d_max_m"] < 5.0
    assert res.config["controller_config"]["derivatives"] == "difference"


def test_task_b_in_the_realistic_sea_with_gps_stays_in_the_circle_below_the_thrust_bound():
    from sim.environment import SeaConfig, SeaEnvironment
    from sim.sensors import GPSCompassSensor

    res = simulate("B", "lmpc", environment=SeaEnvironment(SeaConfig(), task="B"),
                   sensor=GPSCompassSensor(Platform(), seed=0), t_final=300.0, seed=0)
    # the task's 5 m target circle; measured 2.3 m
    assert _in_target(res) and res.metrics["d_max_m"] < 5.0
    # tuned for the sensor's lag: no limit cycle that would drive the jets onto their bound
    assert max(res.metrics["thrust_command_on_bound_fraction"]) == 0.0


def test_info_reports_thrust_commands_above_the_limit_like_the_metric():
    ctrl = _Recorder(LaguerreMPC(Platform(), TASKS["A"].problem(), TUNINGS["A"].scaled(2.5)))
    res = simulate("A", ctrl, t_final=60.0)
    sat = np.array([i["saturated"] for i in ctrl.infos])
    assert sat.shape == (len(res.t), 3) and sat.any()          # too aggressive: over 20 kN
    assert np.allclose(sat.mean(axis=0), res.metrics["thrust_command_on_bound_fraction"])
    assert all(i["thrust_command_over_limit"] == bool(i["saturated"].any()) for i in ctrl.infos)
    assert all(i["status"] == "ok" and i["tau_des"].shape == (3,) for i in ctrl.infos)


def test_difference_mode_estimates_the_derivatives():
    plat = Platform()
    ctrl = _Recorder(LaguerreMPC(plat, TASKS["A"].problem(),
                                 dataclasses.replace(TUNINGS["A"], derivatives="difference")))
    res = simulate("A", ctrl, t_final=40.0)
    x_aug = np.array([i["x_aug"] for i in ctrl.infos])
    true_vel = res.xdot[:, 0:3]
    k = slice(20, None)        # after the start-up transient of the differences
    # measured 0.24 % of the largest speed
    assert np.abs(x_aug[k, 0:3] - true_vel[k]).max() < 0.02 * np.abs(true_vel[k]).max() + 1e-4
    assert np.allclose(x_aug[:, 6:8], res.x[:, 0:2])            # target at the origin


def test_reset_clears_the_integrator():
    ctrl = LaguerreMPC(Platform(), TASKS["A"].problem(), TUNINGS["A"])
    simulate("A", ctrl, t_final=5.0)
    assert np.any(ctrl.f_fb != 0.0)
    ctrl.reset(0.0, None)
    assert np.all(ctrl.f_fb == 0.0)


def test_cli_runs_lmpc_and_prints_both_bound_shares(tmp_path, capsys):
    from sim.cli import main

    rc = main(["run", "--task", "B", "--controller", "lmpc", "--t-final", "20", "--no-plots",
               "--current", "0.3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "time on angle-rate bound [%]" in out and "time thrust command >= J_max [%]" in out
    assert len(list(tmp_path.glob("taskB_lmpc_s0_*.json"))) == 1
