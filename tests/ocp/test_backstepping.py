"""Backstepping controller of Sec. IV-A: closed-loop error dynamics (74), Lyapunov function (70),
AD derivatives, the real plant, validation, and the references of Sec. V.

The nominal harness integrates the extended model the design assumes — kinematics (4), dynamics
(15) with the model's calm-water wrench ``Platform.q``, and the wrench build-up (12) written here
independently of ``ocp.classical.backstepping`` — with the controller's command as ``tau_c,des``.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.classical.backstepping import (
    ERROR_NAMES,
    GAIN_NAMES,
    BacksteppingConfig,
    BacksteppingLaw,
    WrenchModel,
    closed_loop_matrix,
    default_config,
    make_backstepping,
)
from ocp.classical.reference import (
    DEFAULT_DURATION,
    ConstantReference,
    QuinticReference,
    body_velocity,
    make_reference,
    quintic_peak_demand,
)
from ocp.interface import ControlProblem
from ocp.registry import make_controller
from sim.environment import ConstantCurrent
from sim.simulate import simulate
from sim.tasks import TASKS

H = 0.05  # RK4 step of the harness [s]


@pytest.fixture(scope="module")
def platform():
    return Platform(VerenikiParams())


@pytest.fixture(scope="module")
def laws(platform):
    """The shipped Task A tuning with AD and with the paper's derivatives."""
    cfg = default_config("A")
    return {"ad": BacksteppingLaw(platform, cfg),
            "paper": BacksteppingLaw(platform, dataclasses.replace(cfg, derivatives="paper"))}


def harness_step(platform, law, cfg, h=H):
    """RK4 step ``(X, ref0, ref_mid, ref1) -> X_next`` of the extended nominal closed loop."""
    X = ca.SX.sym("X", 12)
    refs = [ca.SX.sym(f"ref{i}", 3, 5) for i in range(3)]
    M_inv = ca.DM(platform.M_inv)

    def f(x, ref):
        eta, nu, tau, p = x[0:3], x[3:6], x[6:9], x[9:12]
        u, _ = law.law(x, ref)
        return ca.vertcat(platform.R(eta[2]) @ nu,                        # (4)
                          M_inv @ (platform.q(nu) + tau),                 # (15)
                          p,
                          -p / cfg.tau1 - tau / cfg.tau2 + u / cfg.tau3)  # (12)

    k1 = f(X, refs[0])
    k2 = f(X + h / 2 * k1, refs[1])
    k3 = f(X + h / 2 * k2, refs[1])
    k4 = f(X + h * k3, refs[2])
    return ca.Function("rk4", [X, *refs], [X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def simulate_nominal(platform, law, cfg, reference, X0, t_end, h=H):
    step = harness_step(platform, law, cfg, h)
    n = int(round(t_end / h))
    t = h * np.arange(n + 1)
    X = np.zeros((n + 1, 12))
    X[0] = X0
    jets = [reference.jet(tk)[:, :5] for tk in h / 2 * np.arange(2 * n + 1)]
    for k in range(n):
        X[k + 1] = np.asarray(step(X[k], jets[2 * k], jets[2 * k + 1], jets[2 * k + 2])).ravel()
    return t, X, [jets[2 * k] for k in range(n + 1)]


def errors(law, X, jets):
    return np.array([np.asarray(law.law(x, j)[1]).ravel() for x, j in zip(X, jets, strict=True)])


def on_reference_yaw(law, X0, jet):
    """Set tau_z, p_z so that the yaw errors psi_e, z_r, z_Mz, z_pz all start at zero."""
    X0 = np.array(X0, float)
    X0[6 + 2] = float(law.diagnostics(X0, jet)[0][7])      # tau_z = M_z,des (independent of tau_z)
    X0[9 + 2] = float(law.diagnostics(X0, jet)[0][8])      # p_z = p_z,des (independent of p_z)
    return X0


# --- eq. (74) -----------------------------------------------------------------------------------

@pytest.mark.parametrize("task", ["A", "B"])
def test_closed_loop_matrix_is_hurwitz_for_the_shipped_gains(platform, task):
    cfg = make_backstepping(platform, TASKS[task].problem()).config
    m11, m33 = platform.M[0, 0], platform.M[2, 2]
    W = np.sqrt(cfg.weights())
    gmin = min(cfg.k + cfg.k1, *(v for n, v in cfg.gains().items() if n not in ("k", "k1")))
    for psi in np.linspace(-math.pi, math.pi, 13):
        A = closed_loop_matrix(cfg, m11, m33, psi)
        assert np.max(np.linalg.eigvals(A).real) < 0.0
        # in the scaled errors W w the couplings are skew: A_s + A_s^T = -2 diag(gains), the
        # reason V_f (70) decreases; it bounds every eigenvalue's real part by -g_min (71).
        As = W[:, None] * A / W[None, :]
        S = As + As.T
        assert np.allclose(S - np.diag(np.diag(S)), 0.0, atol=1e-12 * np.abs(As).max())
        assert np.all(np.diag(S) < 0)
        assert np.max(np.linalg.eigvals(A).real) <= -gmin + 1e-9


def test_closed_loop_matrix_has_the_papers_couplings_with_unit_scales(platform):
    cfg = dataclasses.replace(default_config("A"), scales_xy=(1, 1, 1, 1), scales_psi=(1, 1, 1, 1))
    m11, m33 = platform.M[0, 0], platform.M[2, 2]
    A = closed_loop_matrix(cfg, m11, m33, 0.0)
    i = {n: k for k, n in enumerate(ERROR_NAMES)}
    assert A[i["z_u"], i["x_e"]] == pytest.approx(-1.0)          # (37): -(x_e c + y_e s)
    assert A[i["z_Fx"], i["z_u"]] == pytest.approx(-1.0 / m11)   # (43)
    assert A[i["z_px"], i["z_Fx"]] == pytest.approx(-1.0)        # (47)
    assert A[i["z_Mz"], i["z_r"]] == pytest.approx(-1.0 / m33)   # (64)
    assert np.max(np.linalg.eigvals(A).real) < 0.0


def test_error_dynamics_are_exactly_eq_74(platform, laws):
    """Along the nominal closed loop, w_dot = A(psi) w + [delta; 0] (moving reference, heading off)."""
    law, cfg = laws["ad"], laws["ad"].config
    ref = QuinticReference(np.array([-20.0, -20.0, math.radians(-20)]), np.zeros(3), 60.0)
    X0 = np.r_[-18.0, -21.0, math.radians(-5.0), 0.1, -0.05, 0.002, 2e3, -1e3, 1e5, 0, 0, 0]
    t, X, jets = simulate_nominal(platform, law, cfg, ref, X0, 40.0, h=0.01)
    w = errors(law, X, jets)
    m11, m33 = platform.M[0, 0], platform.M[2, 2]
    scale = 1.0 / np.sqrt(cfg.weights())
    for k in range(50, len(t) - 1, 400):
        w_dot_fd = (w[k + 1] - w[k - 1]) / (t[k + 1] - t[k - 1])
        delta = np.asarray(law.diagnostics(X[k], jets[k])[2]).ravel()
        rhs = closed_loop_matrix(cfg, m11, m33, X[k, 2]) @ w[k] + np.r_[delta, np.zeros(10)]
        assert np.all(np.abs(w_dot_fd - rhs) <= 1e-5 * scale + 1e-4 * np.abs(rhs)), k


# --- eq. (70): Lyapunov function and convergence -------------------------------------------------

def test_lyapunov_function_decreases_and_errors_vanish_at_a_constant_reference(platform, laws):
    law, cfg = laws["ad"], laws["ad"].config
    ref = ConstantReference(np.zeros(3))
    X0 = np.r_[3.0, -2.0, math.radians(8.0), 0.05, -0.03, 0.001, 1e3, 2e3, -5e4, 10.0, 0, 0]
    t, X, jets = simulate_nominal(platform, law, cfg, ref, X0, 250.0)
    w = errors(law, X, jets)
    V = 0.5 * np.sum(cfg.weights() * w**2, axis=1)
    assert V[0] > 1.0
    assert np.all(np.diff(V) <= 1e-9 * V[:-1] + 1e-12)
    assert np.hypot(X[-1, 0], X[-1, 1]) < 1e-3                 # measured 2e-11 m
    assert abs(X[-1, 2]) < 1e-3                                # measured 2e-7 rad


def test_lyapunov_function_decreases_along_the_task_a_quintic(platform, laws):
    """Heading on the reference (so delta = 0): V_f never grows and the position converges."""
    law, cfg = laws["ad"], laws["ad"].config
    ref = make_reference(TASKS["A"].problem(), "quintic", cfg.reference_duration)
    X0 = np.r_[-18.5, -21.0, math.radians(-20.0), 0.02, 0.0, 0.0, 0, 0, 0, 0, 0, 0]
    X0 = on_reference_yaw(law, X0, ref.jet(0.0)[:, :5])
    t, X, jets = simulate_nominal(platform, law, cfg, ref, X0, cfg.reference_duration + 100.0)
    w = errors(law, X, jets)
    V = 0.5 * np.sum(cfg.weights() * w**2, axis=1)
    # The quintic's jerk jumps to zero at T and p_des (39), (62) contain it: w (and V_f) jump
    # there once; on either side V_f never grows (after T, nu_R = 0 and so delta = 0 again).
    T = cfg.reference_duration
    assert np.max(np.abs(w[t < T, 2])) < 1e-9                  # the heading stays on its reference
    steady = np.abs(t[:-1] - T) > 1.5 * H
    assert np.all((np.diff(V) <= 1e-9 * V[:-1] + 1e-12)[steady])
    assert np.max(np.hypot(w[-200:, 0], w[-200:, 1])) < 1e-3   # measured 5e-5 m
    # and the reference ended at the target (measured 1e-6 m)
    assert np.hypot(X[-1, 0], X[-1, 1]) < 1e-3


# --- AD derivatives --------------------------------------------------------------------------------

def test_ad_derivatives_of_virtual_controls_match_finite_differences(platform, laws):
    law, cfg = laws["ad"], laws["ad"].config
    ref = QuinticReference(np.array([-20.0, -20.0, math.radians(-20)]), np.zeros(3), 60.0)
    X0 = np.r_[-17.0, -22.0, math.radians(-30.0), 0.2, -0.1, 0.01, 5e3, -2e3, 2e5, 100, 0, 0]
    h = 0.005
    t, X, jets = simulate_nominal(platform, law, cfg, ref, X0, 30.0, h=h)
    assert np.max(np.abs(X[:, 5])) > 1e-3                      # the frame really turns
    checked = 0
    for k in range(200, len(t) - 1, 500):
        v_m = np.asarray(law.diagnostics(X[k - 1], jets[k - 1])[0]).ravel()
        v_p = np.asarray(law.diagnostics(X[k + 1], jets[k + 1])[0]).ravel()
        fd = (v_p - v_m) / (2 * h)
        ad = np.asarray(law.diagnostics(X[k], jets[k])[1]).ravel()
        assert np.allclose(ad, fd, rtol=1e-4, atol=1e-6 * (np.abs(fd).max() + 1e-3)), k
        checked += 1
    assert checked >= 5


def test_paper_derivatives_are_eq_24_and_differ_from_ad_only_through_the_turning(laws):
    k_sum = laws["ad"].config.k + laws["ad"].config.k1
    ref = QuinticReference(np.array([-20.0, -20.0, math.radians(-20)]), np.zeros(3), 60.0)
    jet = ref.jet(20.0)[:, :5]
    X = np.r_[-15.0, -16.0, math.radians(-12.0), 0.3, 0.05, 0.02, 3e3, 1e3, 1e5, 50, 20, 1e3]
    virt_dot = {m: np.asarray(laws[m].diagnostics(X, jet)[1]).ravel() for m in laws}
    # (24): u_e,des_dot = -(k+k1)(u_e + d1 c + d2 s), v_e,des_dot = -(k+k1)(v_e - d1 s + d2 c)
    nu_R = body_velocity(jet)
    delta = np.asarray(laws["paper"].diagnostics(X, jet)[2]).ravel()
    c, s = math.cos(X[2]), math.sin(X[2])
    eq24 = -k_sum * np.array([X[3] - nu_R[0] + delta[0] * c + delta[1] * s,
                              X[4] - nu_R[1] - delta[0] * s + delta[1] * c])
    assert np.allclose(virt_dot["paper"][0:2], eq24, rtol=1e-10, atol=1e-12)
    assert not np.allclose(virt_dot["ad"][0:2], eq24, rtol=1e-3)
    X_still = X.copy()
    X_still[[5, 8, 11]] = 0.0        # no turn rate, nor its first two derivatives: they agree
    a = np.asarray(laws["ad"].diagnostics(X_still, jet)[1]).ravel()
    p = np.asarray(laws["paper"].diagnostics(X_still, jet)[1]).ravel()
    assert np.allclose(a, p, rtol=1e-9, atol=1e-9 * np.abs(a).max())


# --- the real plant --------------------------------------------------------------------------------

@pytest.mark.parametrize("current", [0.0, 0.5])
def test_task_a_on_the_real_plant_ends_in_the_target_within_the_bounds(platform, current):
    task = TASKS["A"]
    env = ConstantCurrent(current, task.disturbance_direction) if current else None
    res = simulate(task, "bs", environment=env, t_final=300.0)
    m = res.metrics
    p = platform.params
    assert m["in_target_at_end"], m["final_position_m"]
    # measured 103.6 s calm, 124.9 s in the current
    assert m["time_to_target_s"] is not None and m["time_to_target_s"] < 200.0
    # the paper's 20 kN and 0.84 rad/s bounds, to round-off
    assert np.all(res.x[:, 6:9] <= p.J_max * (1 + 1e-9))
    assert m["max_angle_rate_rad_s"] <= p.phi_rate_max * (1 + 1e-9)
    # not sitting on the thrust bound: the command exceeds J_max less than 2 % of the time
    # (measured never)
    assert max(m["thrust_command_on_bound_fraction"]) < 0.02
    assert set(res.status) == {"ok"}


def test_task_b_holds_the_target_against_a_current(platform):
    task = TASKS["B"]
    res = simulate(task, "bs", environment=ConstantCurrent(0.5, task.disturbance_direction),
                   t_final=300.0)
    m = res.metrics
    # the task's target circle and 10 deg heading tolerance; measured 2.4 m and 0.3 deg
    assert m["in_target_at_end"] and m["d_max_m"] < task.target_radius
    assert abs(m["final_heading_deg"]) < 10.0


def test_task_a_in_the_realistic_sea_with_gps_reaches_the_target_off_the_thrust_bound(platform):
    from sim.environment import SeaConfig, SeaEnvironment
    from sim.sensors import GPSCompassSensor

    res = simulate("A", "bs", environment=SeaEnvironment(SeaConfig(), task="A"),
                   sensor=GPSCompassSensor(platform, seed=0), t_final=300.0, seed=0)
    m = res.metrics
    # the task's 10 deg heading tolerance; measured 0.4 deg
    assert m["in_target_at_end"] and abs(m["final_heading_deg"]) < 10.0
    assert max(m["thrust_command_on_bound_fraction"]) == 0.0
    assert m["max_angle_rate_rad_s"] <= platform.params.phi_rate_max * (1 + 1e-9)


def test_cli_runs_bs_for_both_tasks(tmp_path, capsys):
    from sim.cli import main

    for task in ("A", "B"):
        assert main(["run", "--task", task, "--controller", "bs", "--t-final", "20",
                     "--no-plots", "--out", str(tmp_path)]) == 0
        assert len(list(tmp_path.glob(f"task{task}_bs_s0_*.json"))) == 1
    assert main(["run", "--task", "A", "--controller", "bs", "--t-final", "5", "--no-plots",
                 "--out", str(tmp_path), "--set", "c_u=0"]) == 2
    assert "c_u" in capsys.readouterr().err


# --- settings ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(GAIN_NAMES) + ["tau1", "tau2", "tau3"])
@pytest.mark.parametrize("value", [0.0, -0.1])
def test_non_positive_gains_and_time_constants_raise_naming_them(name, value):
    with pytest.raises(ValueError, match=rf"\b{name}="):
        BacksteppingConfig(**{name: value})


def test_bad_scales_and_unknown_settings_raise(platform):
    with pytest.raises(ValueError, match="scales_xy"):
        BacksteppingConfig(scales_xy=(1.0, 0.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="derivatives"):
        BacksteppingConfig(derivatives="exact")
    with pytest.raises(ValueError, match="not known to BacksteppingConfig"):
        make_controller("bs", platform, TASKS["A"].problem(), kp=1.0)
    with pytest.raises(ValueError, match="aggressiveness"):
        make_controller("bs", platform, TASKS["A"].problem(), aggressiveness=0.0)


def test_aggressiveness_scales_every_closed_loop_rate_and_parasitic_switches(platform):
    m11, m33 = platform.M[0, 0], platform.M[2, 2]
    base = make_controller("bs", platform, TASKS["B"].problem())
    fast = make_controller("bs", platform, TASKS["B"].problem(), aggressiveness=1.5,
                           parasitic=False)
    ev0 = np.linalg.eigvals(closed_loop_matrix(base.config, m11, m33, 0.4))
    ev1 = np.linalg.eigvals(closed_loop_matrix(fast.config, m11, m33, 0.4))
    dist = np.abs(ev1[:, None] - 1.5 * ev0[None, :]).min(axis=1)
    assert np.all(dist < 1e-9) and np.allclose(np.sum(ev1), 1.5 * np.sum(ev0))
    assert fast.allocator.parasitic is False and base.allocator.parasitic is True


# --- the controller's wrench model and the references ------------------------------------------------

def test_wrench_model_is_the_exact_solution_of_eq_12():
    tau1, tau2, tau3 = 50.0, 40.0, 30.0
    wm = WrenchModel(tau1, tau2, tau3)
    u = np.array([1e4, -2e3, 5e5])
    tau_c, p = np.zeros(3), np.zeros(3)
    for _ in range(100):
        tau_c, p = wm.advance(tau_c, p, u, 0.1)
    # reference: fine RK4 of (12) written out
    x = np.zeros((2, 3))
    h = 0.001
    f = lambda x: np.vstack([x[1], -x[1] / tau1 - x[0] / tau2 + u / tau3])
    for _ in range(10000):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(tau_c, x[0], rtol=1e-9) and np.allclose(p, x[1], rtol=1e-9)
    for _ in range(20000):                                    # steady state (tau2/tau3) u
        tau_c, p = wm.advance(tau_c, p, u, 1.0)
    assert np.allclose(tau_c, tau2 / tau3 * u, rtol=1e-6)


def test_quintic_reference_boundary_conditions_and_derivatives():
    problem = ControlProblem("custom", np.array([5.0, -12.0, math.radians(170)]),
                             np.array([-3.0, 4.0, math.radians(-170)]))
    ref = make_reference(problem, "auto", 80.0)
    assert isinstance(ref, QuinticReference)
    j0, j1 = ref.jet(0.0), ref.jet(80.0)
    assert np.allclose(j0[:, 0], problem.eta_start)
    assert np.allclose(j1[0:2, 0], problem.eta_target[0:2])
    assert math.isclose(math.remainder(j1[2, 0] - problem.eta_target[2], 2 * math.pi), 0.0,
                        abs_tol=1e-12)
    assert abs(j1[2, 0] - j0[2, 0]) == pytest.approx(math.radians(20))   # the shortest way
    assert np.allclose(j0[:, 1:3], 0.0) and np.allclose(j1[:, 1:3], 0.0)
    assert np.allclose(ref.jet(200.0)[:, 1:], 0.0)
    h = 1e-4
    for t in (7.0, 33.0, 61.0):
        fd = (ref.jet(t + h)[:, :-1] - ref.jet(t - h)[:, :-1]) / (2 * h)
        assert np.allclose(fd, ref.jet(t)[:, 1:], rtol=1e-6, atol=1e-9)
    # nu_R from (4) inverted: R(psi_R) nu_R gives back eta_R_dot
    j = ref.jet(30.0)
    nu = body_velocity(j)
    c, s = math.cos(j[2, 0]), math.sin(j[2, 0])
    assert np.allclose([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2]], j[:, 1])


def test_task_b_reference_is_the_constant_target():
    problem = TASKS["B"].problem()
    ref = make_reference(problem)
    assert isinstance(ref, ConstantReference)
    assert np.allclose(ref.jet(12.0)[:, 0], problem.eta_target)
    assert np.allclose(ref.jet(12.0)[:, 1:], 0.0)


def test_default_quintic_duration_leaves_half_the_jets_for_feedback(platform):
    problem = TASKS["A"].problem()
    ref = QuinticReference(problem.eta_start, problem.eta_target, DEFAULT_DURATION)
    cap = platform.params.jet_capacity
    assert quintic_peak_demand(platform, ref, 0.514) <= 0.5 * cap
    faster = QuinticReference(problem.eta_start, problem.eta_target, 0.67 * DEFAULT_DURATION)
    assert quintic_peak_demand(platform, faster, 0.514) > 0.5 * cap


def test_reset_restarts_the_reference_and_clears_the_wrench_model(platform):
    from sim.sensors import IdealSensor

    ctrl = make_controller("bs", platform, TASKS["A"].problem())
    x0 = platform.initial_state(TASKS["A"].eta_start)
    sensor = IdealSensor(platform)
    m = sensor.measure(0.0, x0, np.zeros(12))
    for k in range(20):
        ctrl.step(0.1 * k, m)
    assert np.any(ctrl.tau_c != 0.0)
    ctrl.reset(50.0, m)
    assert np.all(ctrl.tau_c == 0.0) and np.all(ctrl.p == 0.0)
    assert np.allclose(ctrl.reference.jet(50.0)[:, 0], TASKS["A"].eta_start)
    assert np.any(ctrl.reference.jet(50.0)[:, 3] != 0.0)       # the quintic starts at t0 = 50 s
