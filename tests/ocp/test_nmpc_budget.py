"""The NMPC's time budget per step, its absurd-measurement defence and
``NMPC.safe_command`` (what a command guard applies instead of a step).

The budget acts only with ``deadline=True``; it is forced deterministically with a tiny
``time_budget_s`` (every solve is then late); wall-clock limits appear only as generous hang guards.
"""

import dataclasses
import math
import time

import numpy as np
import pytest

from model import Platform
from ocp.interface import Measurement
from ocp.nmpc import NMPC, STATE_RANGE, NMPCConfig
from ocp.nmpc.problem import NMPCProblem
from sim import TASKS

PLATFORM = Platform()
P = PLATFORM.params
DPHI = P.phi_rate_max * P.tau_phi
SMALL = {"mode": "converged", "horizon": 10, "codegen": False}
HANG_GUARD_S = 60.0      # far above any legitimate step of this configuration (< 5 s loaded)


def _measurement(x, t=0.0):
    return Measurement(t, x[0:3], x[3:6], np.zeros(3), np.zeros(3), x[6:9], x[9:12])


def _start():
    return PLATFORM.initial_state(TASKS["A"].eta_start)


def _controller(**settings) -> NMPC:
    return NMPC(PLATFORM, TASKS["A"].problem(), NMPCConfig(**{**SMALL, **settings}))


def _assert_safe(u, x):
    assert np.all(np.isfinite(u))
    assert np.all(u[0:3] >= P.J_min) and np.all(u[0:3] <= P.J_max)
    assert np.all(np.abs(u[3:6] - x[9:12]) <= DPHI + 1e-12)


# --- the setting -------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, "fast"])
def test_time_budget_must_be_a_positive_finite_number(value):
    with pytest.raises(ValueError, match="time_budget_s"):
        NMPCConfig(deadline=True, time_budget_s=value)


def test_without_a_deadline_there_is_no_budget():
    assert NMPCConfig().time_budget == math.inf and not NMPCConfig().deadline
    with pytest.raises(ValueError, match="time_budget_s=0.25 s applies only with deadline=True"):
        NMPCConfig(time_budget_s=0.25)
    with pytest.raises(ValueError, match="deadline='yes' is not allowed"):
        NMPCConfig(deadline="yes")


def test_the_deadline_defaults_to_the_control_period():
    assert NMPCConfig(deadline=True).time_budget == 1.0
    assert NMPCConfig(deadline=True, dt=2.0).time_budget == 2.0
    assert NMPCConfig(deadline=True, time_budget_s=0.25).time_budget == 0.25


def test_the_budget_does_not_change_the_generated_functions():
    """Checked after the call, so every budget shares the default's Functions (and cache keys);
    only the in-memory ipopt gets a time option of its own."""
    a = NMPCProblem(PLATFORM, NMPCConfig(**SMALL))
    b = NMPCProblem(PLATFORM, NMPCConfig(**SMALL, deadline=True, time_budget_s=0.05))
    sa, sb = a.solver_specs(), b.solver_specs()
    assert sa.keys() == sb.keys()
    for name in sa:
        assert sa[name][0].serialize() == sb[name][0].serialize()
        assert "max_cpu_time" not in repr(sa[name][1])
    assert a.solver_options("ipopt", cpu_time=0.5)[1]["ipopt"]["max_cpu_time"] == 0.5
    assert "max_cpu_time" not in a.solver_options("ipopt")[1]["ipopt"]


# --- past the budget ---------------------------------------------------------------------------
def test_a_late_first_step_is_applied_when_there_is_no_plan_to_fall_back_on():
    ctrl = _controller(deadline=True, time_budget_s=1e-6)
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    u, first = ctrl.step(0.0, _measurement(x))
    # the alternative would be idle jets: the late plan is applied, and flagged
    assert first["status"] == "ok" and first["budget_exceeded"]
    assert first["solve_cpu_s"] > 1e-6


def test_a_late_solve_falls_back_to_the_shifted_plan_and_says_so():
    ctrl = _controller(cold_start_solver="ipopt")
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    ctrl.step(0.0, _measurement(x))                  # the first plan, within the budget
    ctrl.config = dataclasses.replace(ctrl.config, deadline=True, time_budget_s=1e-6)
    plan = ctrl._plan.copy()
    u1, info = ctrl.step(1.0, _measurement(x, 1.0))
    assert info["status"] == "fallback" and info["fallback"] and info["budget_exceeded"]
    assert "time_budget_exceeded" in info["reason"] and "time budget of 1e-06 s" in info["reason"]
    assert info["solve_cpu_s"] > 1e-6 and info["solve_time_s"] >= info["solve_cpu_s"] * 0.5
    assert [a["status"] for a in info["attempts"]][-1] == "skipped"     # no rescue solve
    np.testing.assert_allclose(u1, plan[1])                  # the plan shifted by one interval
    _assert_safe(u1, x)


def test_within_the_budget_nothing_changes():
    x = _start()
    runs = []
    for budget in (None, 1e6):
        ctrl = _controller(deadline=budget is not None, time_budget_s=budget)
        ctrl.reset(0.0, _measurement(x))
        runs.append([ctrl.step(float(k), _measurement(x, float(k))) for k in range(3)])
    for (ua, ia), (ub, ib) in zip(*runs, strict=True):
        assert ia["status"] == ib["status"] == "ok" and not ib["budget_exceeded"]
        np.testing.assert_array_equal(ua, ub)


def test_ipopt_stops_itself_at_the_budget():
    """ipopt alone has a time option (max_cpu_time): the solve stops inside the call."""
    ctrl = _controller(solver="ipopt")
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    ctrl.step(0.0, _measurement(x))                  # no plan yet: ipopt runs uncapped
    ctrl.config = dataclasses.replace(ctrl.config, deadline=True, time_budget_s=1e-6)
    u, info = ctrl.step(1.0, _measurement(x, 1.0))
    assert info["status"] == "fallback" and info["budget_exceeded"]
    assert "Maximum_CpuTime_Exceeded" in info["reason"] and "time budget" in info["reason"]
    _assert_safe(u, x)


# --- absurd measurements (the guard's second line of defence) ----------------------------------
@pytest.mark.parametrize("x0", [1e6, 1e12, 1e300])
@pytest.mark.parametrize("warm", [False, True], ids=["cold", "warm"])
def test_an_absurd_position_returns_promptly_with_a_safe_command(x0, warm):
    """fatrop started at eta[0] = 1e12 or 1e300 m iterated for minutes (a warm step did not
    return in 60 s and 100 s; 1e6 took 300 iterations, 5-7 s in memory): beyond the OCP's range
    the solver is not started."""
    ctrl = _controller()
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    if warm:
        ctrl.step(0.0, _measurement(x))
    bad = x.copy()
    bad[0] = x0
    t0 = time.perf_counter()
    u, info = ctrl.step(1.0, _measurement(bad, 1.0))
    assert time.perf_counter() - t0 < HANG_GUARD_S
    assert info["status"] == ("fallback" if warm else "solver_failed")
    _assert_safe(u, x)
    assert "state_out_of_range" in info["reason"] and info["attempts"] == []


def test_a_state_just_inside_the_range_reaches_the_solver():
    ctrl = _controller()
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    ctrl.step(0.0, _measurement(x))
    x2 = x.copy()
    x2[0] = 0.5 * STATE_RANGE
    u, info = ctrl.step(1.0, _measurement(x2, 1.0))
    assert info["attempts"] and "out_of_range" not in info["reason"]
    _assert_safe(u, x2)


def test_a_guess_whose_cost_overflows_is_refused(monkeypatch):
    ctrl = _controller()
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    monkeypatch.setattr(ctrl.ocp, "f_fn", lambda w, p: np.array([np.inf]))
    u, info = ctrl.step(0.0, _measurement(x))
    assert info["status"] == "solver_failed" and "nonfinite_guess" in info["reason"]
    _assert_safe(u, x)


# --- safe_command ------------------------------------------------------------------------------
def test_safe_command_is_the_shifted_plan_then_idle_jets():
    ctrl = _controller()
    x = _start()
    ctrl.reset(0.0, _measurement(x))
    idle = ctrl.safe_command(_measurement(x))        # no plan yet: J_min at the present angles
    np.testing.assert_allclose(idle, np.concatenate([np.full(3, P.J_min), x[9:12]]))
    ctrl.step(0.0, _measurement(x))
    plan = ctrl._plan.copy()
    for k in range(1, 4):                            # advances one interval per call, as a step
        u = ctrl.safe_command(_measurement(x, float(k)))
        np.testing.assert_allclose(u, np.clip(plan[k], np.r_[[P.J_min] * 3, x[9:12] - DPHI],
                                              np.r_[[P.J_max] * 3, x[9:12] + DPHI]))
        _assert_safe(u, x)
    for junk in (np.full(12, np.nan), np.full(12, 1e300)):   # never taken as the jets' state
        _assert_safe(ctrl.safe_command(_measurement(junk)), x)
    u, info = ctrl.step(4.0, _measurement(x, 4.0))   # the law resumes from the shifted plan
    assert info["status"] == "ok"
