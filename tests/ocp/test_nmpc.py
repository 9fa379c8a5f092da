"""The constrained NMPC: its OCP, its EKF and its closed loop on the real plant.

Closed loops use the ideal sensor unless said otherwise and the default solver (fatrop every
step); durations are as short as the property allows.
"""

import math
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from model import Platform
from ocp.interface import Measurement
from ocp.nmpc import NMPC, NMPCConfig, make_nmpc
from ocp.nmpc import multiple_shooting as ms
from ocp.nmpc.layout import X_SCALE
from ocp.nmpc.observer import DisturbanceEKF, unwrap_like
from ocp.nmpc.problem import NMPCProblem
from ocp.registry import make_controller
from sim import TASKS, simulate
from sim.environment import ConstantCurrent, SeaConfig, SeaEnvironment
from sim.plant import Plant
from sim.sensors import GPSCompassSensor

PLATFORM = Platform()
P = PLATFORM.params
DPHI = P.phi_rate_max * P.tau_phi


def task_a_start():
    return PLATFORM.initial_state(TASKS["A"].eta_start)


@pytest.fixture(scope="module")
def task_a_solution():
    """The OCP at the Task A start: fatrop from the cold guess, then sqpmethod to 1e-10."""
    ocp = NMPCProblem(PLATFORM, NMPCConfig())
    x0 = task_a_start()
    ref, d = np.zeros(3), np.zeros(3)
    first = ocp.solve("fatrop", x0, ref, d, ocp.initial_guess(x0), max_iter=500)
    assert first["stats"]["success"], first["stats"]["return_status"]
    out = ocp.solve("sqp", x0, ref, d, first["w"], first["lam_x"], first["lam_g"],
                    tol=1e-10, max_iter=50)
    return ocp, x0, out


def assert_commands_in_bounds(res, jets_available=(True, True, True)):
    """Every command inside the thrust bounds and within 0.84 tau_phi of the jet's angle (the
    paper's bounds, to round-off: the OCP holds them as constraints, the plant clips)."""
    J_hi = np.where(jets_available, P.J_max, P.J_min)
    U, X = res.u, res.x
    assert np.all(np.isfinite(U))
    assert np.all(U[:, 0:3] >= P.J_min - 1e-9) and np.all(U[:, 0:3] <= J_hi + 1e-9)
    assert np.all(np.abs(U[:, 3:6] - X[:, 9:12]) <= DPHI + 1e-9)
    # so the plant's jets never hit their slew limit by more than round-off
    assert np.abs(res.xdot[:, 9:12]).max() <= P.phi_rate_max + 1e-9


# --- the OCP -----------------------------------------------------------------------------------
def test_ocp_solves_at_task_a_start_to_tolerance(task_a_solution):
    ocp, x0, out = task_a_solution
    st = out["stats"]
    assert st["success"], st["return_status"]
    assert float(out["kkt_inf"]) < 1e-8
    assert float(out["max_violation"]) < 1e-8
    # the plan does something: it pushes towards the target
    assert out["u_plan"][0:3, :10].max() > 10e3


def test_ocp_solution_satisfies_every_bound(task_a_solution):
    ocp, x0, out = task_a_solution
    U = out["u_plan"].T                    # (N, 6)
    X = out["x_plan"].T                    # (N+1, 12)
    # to 1e-8 in the solver's units (thrust in kN, angles in rad)
    kN = U[:, 0:3] / 1e3
    assert np.all(kN >= P.J_min / 1e3 - 1e-8) and np.all(kN <= P.J_max / 1e3 + 1e-8)
    assert np.all(np.abs(U[:, 3:6] - X[:-1, 9:12]) <= DPHI + 1e-8)
    np.testing.assert_allclose(X[0], x0, atol=1e-12)
    # some bounds are active: the constraints do shape this plan
    assert np.isclose(U[:, 0:3], P.J_max, atol=1e-6).any()
    assert np.isclose(np.abs(U[:, 3:6] - X[:-1, 9:12]), DPHI, atol=1e-8).any()


def test_predicted_trajectory_is_a_forward_simulation_of_the_model(task_a_solution):
    ocp, x0, out = task_a_solution
    U = out["u_plan"].T
    X = out["x_plan"].T
    X_sim = ocp.rollout(x0, U)
    # shooting gaps, in the solver's units (m, rad, 0.1 m/s, 0.01 rad/s, kN)
    gaps = np.array([(ocp.F(X[k], U[k], np.zeros(3)).full().ravel() - X[k + 1]) / X_SCALE
                     for k in range(ocp.N)])
    assert np.abs(gaps).max() < 1e-8
    assert np.abs((X_sim - X) / X_SCALE).max() < 1e-8


def test_prediction_matches_the_plant_under_the_plan(task_a_solution):
    # The plan's RK4 (1 s) against the simulator's plant (RK4 at 0.05 s, clipped jets): the
    # commands respect the limits, so the plant follows the smooth model; the difference is the
    # RK4 error of 1 s steps, small against the 28 m the plan travels.
    ocp, x0, out = task_a_solution
    U = out["u_plan"].T
    plant = Plant(PLATFORM, control_dt=ocp.h, plant_dt=0.05)
    x = x0.copy()
    X = out["x_plan"].T
    err = []
    for k in range(ocp.N):
        x = plant.advance(x, U[k], np.zeros((15, plant.n_sub)))
        err.append(np.abs(x - X[k + 1]))
    err = np.array(err)
    assert err[:, 0:2].max() < 0.05 and err[:, 2].max() < 1e-3
    assert err[:, 6:9].max() < 50.0           # thrust [N]: lag error of RK4 with h = tau_J / 2


def test_optional_thrust_rate_bound_holds_on_every_interval():
    rate = 1500.0                                           # N/s
    ocp = NMPCProblem(PLATFORM, NMPCConfig(thrust_rate_max=rate))
    x0 = task_a_start()
    out = ocp.solve("fatrop", x0, np.zeros(3), np.zeros(3), ocp.initial_guess(x0), max_iter=500)
    assert out["stats"]["success"]
    U, X = out["u_plan"].T, out["x_plan"].T
    step = np.abs(U[:, 0:3] - X[:-1, 6:9])
    assert step.max() <= P.tau_J * rate * (1 + 1e-6)
    assert step.max() >= 0.99 * P.tau_J * rate             # and it binds at the start


def test_ocp_function_is_generatable_to_c():
    # what codegen will compile: no plugin that writes '#error' into the C, and one stage
    # Function called per interval (the C stays small)
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=5))
    for solver in ("sqp", "fatrop"):
        fn, meta = ocp.solver_function(solver)
        assert fn.name_in() == ["x0", "eta_ref", "d_hat", "w0", "lam_x0", "lam_g0",
                                "pose_weights"]
        cg = ca.CodeGenerator(f"nmpc_probe_{solver}", {"with_header": False})
        cg.add(fn)
        src = cg.dump()
        assert "#error" not in src
        assert meta["plugin"] in ("sqpmethod", "fatrop")


def test_function_equals_in_memory_solve():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(horizon=10))
    x0 = task_a_start()
    w0 = ocp.initial_guess(x0)
    a = ocp.solve("fatrop", x0, np.zeros(3), np.zeros(3), w0, max_iter=300)
    fn = ocp.function("fatrop", max_iter=300)
    b = fn(x0, np.zeros(3), np.zeros(3), w0, np.zeros(ocp.nw), np.zeros(ocp.ng),
           ocp.pose_weights)
    np.testing.assert_allclose(np.asarray(b[0]).ravel(), a["w"].ravel(), atol=1e-10)
    assert float(b[6]) == pytest.approx(float(a["max_violation"]), abs=1e-12)


def test_pose_weights_are_inputs_so_every_aggressiveness_shares_one_generated_solver():
    import codegen

    base = NMPCConfig(horizon=10)
    ocp1, ocp2 = NMPCProblem(PLATFORM, base), NMPCProblem(PLATFORM, base.scaled(2.0))
    np.testing.assert_allclose(ocp2.pose_weights,
                               np.concatenate([16.0 * np.asarray(base.q_eta + base.terminal_eta),
                                               4.0 * np.asarray(base.q_nu + base.terminal_nu),
                                               [base.w_travel, base.travel_smoothing]]))
    for solver in ("sqp", "fatrop"):          # same Function, hence the same compiled library
        assert codegen.cache_key(ocp1.function(solver)) == codegen.cache_key(ocp2.function(solver))
    # the weights given at run time act as the config's would
    x0 = task_a_start()
    w0 = ocp1.initial_guess(x0)
    a = ocp2.solve("fatrop", x0, np.zeros(3), np.zeros(3), w0, max_iter=300)
    b = ocp1.solve("fatrop", x0, np.zeros(3), np.zeros(3), w0, max_iter=300,
                   pose_weights=ocp2.pose_weights)
    c = ocp1.solve("fatrop", x0, np.zeros(3), np.zeros(3), w0, max_iter=300)
    np.testing.assert_allclose(b["w"], a["w"], atol=1e-9)
    assert np.abs(c["u_plan"] - a["u_plan"]).max() > 1.0    # and they do change the plan [N]


def test_jet_out_of_service_is_held_at_idle_in_the_plan():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(jets_available=(True, True, False)))
    x0 = task_a_start()
    out = ocp.solve("fatrop", x0, np.zeros(3), np.zeros(3), ocp.initial_guess(x0), max_iter=500)
    assert out["stats"]["success"]
    np.testing.assert_allclose(out["u_plan"][2], P.J_min, atol=1e-6)
    assert out["u_plan"][0:2].max() > 10e3


@pytest.mark.parametrize("d_hat", [(-8.9e3, 0.0, 0.0), (3e3, -5e3, 2e5), (-2e3, 7e3, -1e5)])
def test_steady_state_target_is_the_power_optimal_allocation(d_hat):
    # The target the OCP tracks: the jets' forces give exactly the wrench that holds the
    # platform against d_hat, at less power than the minimum-norm (pseudo-inverse) allocation.
    from model import PowerCurve

    ocp = NMPCProblem(PLATFORM, NMPCConfig())
    ref = np.array([0.0, 0.0, 0.2])
    c, tau = (np.asarray(v).ravel() for v in ocp.target_forces(ref, d_hat))
    np.testing.assert_allclose(PLATFORM.B @ c, tau, atol=2.0)
    R = PLATFORM.R(ref[2]).full()
    np.testing.assert_allclose(R @ tau, -np.asarray(d_hat), atol=2.0)   # holds against d_hat
    J = np.asarray(ocp.target(ref, d_hat)).ravel()
    J_pinv = np.hypot(*(np.linalg.pinv(PLATFORM.B) @ tau).reshape(3, 2).T)
    pc = PowerCurve()
    assert pc.power(J).sum() < pc.power(J_pinv).sum()


def test_target_with_a_jet_out_of_service_uses_the_other_two():
    ocp = NMPCProblem(PLATFORM, NMPCConfig(jets_available=(True, True, False)))
    c, tau = (np.asarray(v).ravel() for v in ocp.target_forces(np.zeros(3), (-8.9e3, 0, 0)))
    np.testing.assert_allclose(c[4:6], 0.0, atol=1e-9)
    np.testing.assert_allclose(PLATFORM.B @ c, tau, atol=2.0)


# --- the observer ------------------------------------------------------------------------------
def test_the_measured_angles_are_unwrapped_as_the_exported_c_unwraps_them():
    # the C library's atan2(sin, cos), bit for bit: NumPy's vectorised arctan2 differs from it
    # in the last place on about a tenth of these angles on an AVX-512 machine, and a one-ulp
    # initial state parted the exported controller's commands from the Python one's
    rng = np.random.default_rng(3)
    for _ in range(2000):
        ref = rng.uniform(-20.0, 20.0, 12)
        x = ref + rng.uniform(-7.0, 7.0, 12)
        got = unwrap_like(x, ref)
        for i in (2, 9, 10, 11):
            d = float(x[i] - ref[i])
            assert got[i] == ref[i] + math.atan2(math.sin(d), math.cos(d))
        others = [i for i in range(12) if i not in (2, 9, 10, 11)]
        assert np.array_equal(got[others], x[others])


def test_ekf_estimates_a_constant_inertial_wrench():
    cfg = NMPCConfig()
    ekf = DisturbanceEKF(PLATFORM, 1.0, cfg)
    plant = Plant(PLATFORM, control_dt=1.0, plant_dt=0.05)
    d_true = np.array([4e3, -2.5e3, 3e4])             # in {I}
    x = PLATFORM.initial_state([0, 0, 0.3], J=[3e3, 3e3, 3e3], phi=[0.5, 2.0, -1.0])
    ekf.reset(x)
    u = np.concatenate([x[6:9], x[9:12]])
    for _ in range(60):
        c, s = math.cos(x[2]), math.sin(x[2])         # wind slot of w is in {B}
        W = np.zeros((15, plant.n_sub))
        W[12:15] = np.array([c * d_true[0] + s * d_true[1], -s * d_true[0] + c * d_true[1],
                             d_true[2]])[:, None]
        x = plant.advance(x, u, W)
        ekf.predict(u)
        ekf.update(x)
    np.testing.assert_allclose(ekf.d, d_true, rtol=0.02, atol=50.0)


# --- closed loop on the real plant ---------------------------------------------------------------
#: The NMPC as the studies run it (the generated real-time iteration on hpipm, see
#: ocp.registry.study_settings) and the in-memory converged NMPC: one design, two solvers (not
#: one bit for bit, ocp/nmpc/rti.py says why); every limit below holds for both.
NMPC_VARIANTS = {"generated-rti": {"mode": "rti", "codegen": True},
                 "in-memory": {"mode": "converged", "codegen": False}}
variants = pytest.mark.parametrize("variant", list(NMPC_VARIANTS))


@pytest.fixture(scope="module", params=list(NMPC_VARIANTS))
def task_a_calm(request):
    return request.param, simulate("A", "nmpc", t_final=150.0,
                                   controller_settings=NMPC_VARIANTS[request.param])


def test_task_a_calm_true_state_ends_on_target(task_a_calm):
    variant, r = task_a_calm
    assert_commands_in_bounds(r)
    assert r.metrics["controller_failures"] == 0
    # measured 0.283 m (generated rti) and 0.268 m (in memory, converged); 10 % margin
    limit = {"generated-rti": 0.311, "in-memory": 0.295}[variant]
    assert math.hypot(*r.metrics["final_position_m"]) < limit
    assert abs(r.metrics["final_heading_deg"]) < 0.5               # measured 0.08 and 0.05 deg
    assert r.metrics["in_target_at_end"]
    # the constraints are used: some jet at full thrust during the approach (on the paper's
    # 20 kN bound, measured exactly J_max; 1 % below it)
    assert r.u[:, 0:3].max() > 0.99 * P.J_max


@variants
def test_constant_current_against_task_a_no_steady_offset(variant):
    env = ConstantCurrent(0.5, TASKS["A"].disturbance_direction)
    r = simulate("A", "nmpc", environment=env, t_final=200.0,
                 controller_settings=NMPC_VARIANTS[variant])
    assert_commands_in_bounds(r)
    assert math.hypot(*r.metrics["final_position_m"]) < 0.5        # measured 0.12 m (both)
    assert abs(r.metrics["final_heading_deg"]) < 1.0               # measured 0.02 deg (both)


@variants
def test_without_the_observer_the_current_leaves_an_offset(variant):
    # the contrast to the test above: it is the disturbance estimate that removes the offset
    env = ConstantCurrent(0.5, TASKS["B"].disturbance_direction)
    r = simulate("B", "nmpc", environment=env, t_final=100.0,
                 controller_settings={**NMPC_VARIANTS[variant], "observer": "none"})
    assert_commands_in_bounds(r)
    assert math.hypot(*r.metrics["final_position_m"]) > 0.5        # measured 3.3 m (both)


def test_task_b_with_jet_c_out_of_service_holds_station():
    env = ConstantCurrent(0.3, TASKS["B"].disturbance_direction)
    r = simulate("B", "nmpc", environment=env, t_final=120.0,
                 controller_settings={"jets_available": (True, True, False)})
    assert_commands_in_bounds(r, jets_available=(True, True, False))
    np.testing.assert_allclose(r.u[:, 2], P.J_min)
    # the task's 5 m target circle (sim/tasks.py); measured 0.23 m
    assert r.metrics["in_target_at_end"] and r.metrics["d_max_m"] < 5.0


@variants
def test_task_a_in_the_realistic_sea_with_gps_ends_in_the_target_circle(variant):
    # the default sea (current, waves, gusty wind against the task) and the GPS/compass chain
    task = TASKS["A"]
    r = simulate(task, "nmpc", environment=SeaEnvironment(SeaConfig(), task=task),
                 sensor=GPSCompassSensor(PLATFORM, seed=0), seed=0, t_final=90.0,
                 controller_settings=NMPC_VARIANTS[variant])
    assert_commands_in_bounds(r)
    assert r.metrics["in_target_at_end"]
    # measured 47.0 s for both (the solves are bounded by iteration limits, not by a clock)
    assert r.metrics["time_to_target_s"] is not None and r.metrics["time_to_target_s"] < 80.0


def test_the_real_time_iteration_is_one_scheme():
    # real_time_iterations caps mode="rti"'s SQP steps; the converged mode solves to tol
    with pytest.raises(ValueError, match="applies to mode='rti' only"):
        NMPCConfig(mode="converged", solver="sqp", cold_start_solver="fatrop",
                   real_time_iterations=1)
    assert NMPCConfig(mode="rti", real_time_iterations=1).real_time_iterations == 1


@pytest.mark.parametrize("settings, fragment", [
    ({"mode": "converged", "rti_hessian": "jets"}, "rti_hessian='jets' applies to mode='rti'"),
    ({"hessian": "gauss-newton", "rti_hessian": "exact"}, "applies with hessian='exact' only"),
    ({"rti_hessian": "gauss-newton"}, "rti_hessian='gauss-newton' is not known"),
])
def test_the_real_time_hessian_is_refused_where_it_does_not_apply(settings, fragment):
    with pytest.raises(ValueError, match=fragment):
        NMPCConfig(**settings)
    assert NMPCConfig().rti_hessian == "jets"
    assert NMPCConfig(mode="converged").rti_hessian == ""
    assert NMPCConfig(hessian="gauss-newton").rti_hessian == ""


def test_stats_free_function_path_gives_the_same_closed_loop():
    # A generated solver has no stats(): the controller then judges a plan by the Function's own
    # max_violation and kkt_inf outputs. The in-memory Function stands in for the generated one.
    task = TASKS["A"]
    ref = simulate(task, "nmpc", t_final=15.0)
    ctrl = NMPC(PLATFORM, task.problem())
    for name, (fn, _) in ctrl.solver_specs().items():
        ctrl.use_function(name, fn)
    alt = simulate(task, ctrl, t_final=15.0)
    np.testing.assert_allclose(alt.x, ref.x, atol=1e-6)      # measured identical
    assert alt.metrics["controller_failures"] == 0


# --- failures ------------------------------------------------------------------------------------
def _measurement(x, t=0.0):
    return Measurement(t, x[0:3], x[3:6], np.zeros(3), np.zeros(3), x[6:9], x[9:12])


def assert_safe(u, x, jets_available=(True, True, True)):
    J_hi = np.where(jets_available, P.J_max, P.J_min)
    assert np.all(np.isfinite(u))
    assert np.all(u[0:3] >= P.J_min) and np.all(u[0:3] <= J_hi)
    assert np.all(np.abs(u[3:6] - x[9:12]) <= DPHI + 1e-12)


def test_iteration_limit_zero_gives_a_safe_command_and_reports_failure():
    ctrl = make_nmpc(PLATFORM, TASKS["A"].problem(), max_iter=0, cold_start_solver="",
                     cold_start_max_iter=0)
    x = task_a_start()
    ctrl.reset(0.0, _measurement(x))
    u, info = ctrl.step(0.0, _measurement(x))
    assert_safe(u, x)
    assert info["status"] == "solver_failed" and info["fallback"]      # no plan to fall back on
    assert info["reason"].startswith("fatrop:")
    np.testing.assert_allclose(u, np.concatenate([np.full(3, P.J_min), x[9:12]]))


def test_nan_measurement_and_solver_failure_then_recovery(monkeypatch):
    # the converged mode: every solve goes through ocp.solve (the real-time feedback does not;
    # tests/sim/test_deploy.py injects its failures)
    ctrl = NMPC(PLATFORM, TASKS["A"].problem(), NMPCConfig(mode="converged"))
    plant = Plant(PLATFORM, control_dt=ctrl.dt, plant_dt=0.05)
    x = task_a_start()
    ctrl.reset(0.0, _measurement(x))
    W = np.zeros((15, plant.n_sub))
    statuses = []
    for k in range(8):
        m = _measurement(x, float(k))
        if k == 3:                                        # a sensor drop-out
            m = _measurement(np.full(12, np.nan), float(k))
        if k == 5:                                        # every solver raises for one step
            def broken(*a, **kw):
                raise RuntimeError("injected failure")
            monkeypatch.setattr(ctrl.ocp, "solve", broken)
        u, info = ctrl.step(float(k), m)
        if k == 5:
            monkeypatch.undo()
        statuses.append(info["status"])
        assert_safe(u, x)
        if k in (3, 5):
            assert info["fallback"]
            # the shifted previous plan, not the idle command: the platform keeps pushing
            assert u[0:3].max() > 1e3
        x = plant.advance(x, u, W)
    assert statuses[3] == "nonfinite_measurement"
    assert statuses[5] == "fallback"                      # the shifted plan, said so
    assert all(s == "ok" for i, s in enumerate(statuses) if i not in (3, 5))


def test_nan_measurement_at_the_start_gives_the_idle_command():
    ctrl = NMPC(PLATFORM, TASKS["B"].problem())
    x = PLATFORM.initial_state(TASKS["B"].eta_start)
    ctrl.reset(0.0, _measurement(x))
    u, info = ctrl.step(0.0, _measurement(np.full(12, np.nan)))
    assert info["status"] == "nonfinite_measurement"
    assert_safe(u, x)


# --- settings ------------------------------------------------------------------------------------
@pytest.mark.parametrize("settings", [
    {"horizon": 0}, {"horizon": -3}, {"horizon": 2.5}, {"interval": 0.0}, {"interval": -1.0},
    {"q_eta": (1.0, 1.0)}, {"q_nu": (1.0, -1.0, 1.0)}, {"r_thrust": (1, 2, 3, 4)},
    {"terminal_eta": (1.0, float("nan"), 1.0)}, {"w_power": -0.1}, {"solver": "snopt"},
    {"jets_available": (True, False)}, {"jets_available": (False, False, False)},
    {"dt": 0.0}, {"dt": 1.5}, {"max_iter": -1}, {"hessian": "bfgs"}, {"no_such_field": 1},
    {"real_time_iterations": 1, "solver": "fatrop"}, {"aggressiveness": -1.0},
])
def test_invalid_settings_raise_value_error(settings):
    with pytest.raises(ValueError):
        make_controller("nmpc", PLATFORM, TASKS["A"].problem(), **settings)


def test_cli_rejects_a_bad_horizon_with_exit_code_2():
    exe = Path(sys.executable).with_name("vereniki")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "sim.cli"]
    r = subprocess.run(cmd + ["run", "--task", "A", "--controller", "nmpc", "--calm",
                              "--sensor", "ideal", "--set", "horizon=0", "--no-plots"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "horizon" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_cli_runs_the_nmpc_through_the_registry(tmp_path):
    import json

    exe = Path(sys.executable).with_name("vereniki")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "sim.cli"]
    r = subprocess.run(cmd + ["run", "--task", "B", "--controller", "nmpc", "--calm", "--sensor",
                              "ideal", "--t-final", "5", "--no-plots", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (record,) = tmp_path.glob("taskB_nmpc_s0_*.json")
    summary = json.loads(record.read_text())
    assert summary["controller"] == "nmpc"
    assert summary["config"]["controller_config"]["horizon"] == NMPCConfig().horizon
    assert summary["metrics"]["controller_failures"] == 0


# --- the shared multiple-shooting machinery (ocp.nmpc.multiple_shooting) ------------------------------

def test_stage_layout_packs_shifts_and_bounds_stage_by_stage():
    lay = ms.StageLayout(3, [1.0, 10.0], [100.0], n_path=1)
    assert (lay.nw, lay.ng) == (3 * 3 + 2, 3 * 3)
    assert lay.equality == [True, True, False] * 3
    X = np.arange(8.0).reshape(4, 2) + 1.0
    U = np.array([[100.0], [200.0], [300.0]])
    w = lay.pack(X, U)
    assert w[lay.state_index(1)].tolist() == [3.0, 0.4] and w[lay.command_index(2)] == 3.0
    X2, U2 = lay.unpack(w)
    np.testing.assert_allclose(X2, X) and np.testing.assert_allclose(U2, U)
    step = lambda x, u: x + u[0]                                    # noqa: E731
    Xs, Us = lay.unpack(lay.shift_solution(w, [9.0, 9.0], 2, step))
    np.testing.assert_allclose(Us[:, 0], [300.0, 300.0, 300.0])
    np.testing.assert_allclose(Xs, [[9.0, 9.0], [7.0, 8.0], [307.0, 308.0], [607.0, 608.0]])
    lx, lg = lay.shift_dual(np.arange(lay.nw, dtype=float), np.arange(lay.ng, dtype=float), 1)
    assert lx[:2].tolist() == [0.0, 0.0] and lx[2] == 5.0 and lx[-2:].tolist() == [9.0, 10.0]
    assert lg.tolist() == [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 6.0, 7.0, 8.0]
    lbw, ubw = lay.fix_initial(*lay.command_bounds([0.0], [500.0]), [2.0, 20.0])
    assert lbw[:2].tolist() == ubw[:2].tolist() == [2.0, 2.0]
    assert lbw[lay.command_index(0)] == 0.0 and ubw[lay.command_index(1)] == 5.0
    assert np.isinf(lbw[lay.state_index(1)]).all()


def test_solve_in_order_stops_at_the_first_accepted_result():
    seen = []

    def attempt(c):
        seen.append(c)
        return c * 10, c >= 2, f"tried {c}"

    tried = ms.solve_in_order([1, 2, 3], attempt)
    assert seen == [1, 2] and [t[0] for t in tried] == [1, 2] and tried[-1][1:] == (20, True,
                                                                                    "tried 2")
    assert ms.solve_in_order([0, 1], attempt)[-1][2] is False
