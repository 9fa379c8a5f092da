"""The command guard: the failing cases it was built for, garbage controllers, injected OSQP
failures, the plausibility envelope and the guard's attribute pass-through; its per-controller
request limit (``bs-paper`` saturates where the shipped ones refuse)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.allocation import QPAllocator
from ocp.guard import (
    ANGLE_WRAP_RAD,
    REQUEST_LIMIT_FACTOR,
    GuardedController,
    PlausibilityEnvelope,
    check_measurement,
    guard,
    is_guarded,
)
from ocp.interface import Measurement, Status
from ocp.qp import FixedPatternQP
from ocp.registry import (
    ControllerInfo,
    available_controllers,
    controller_info,
    make_controller,
    register_controller,
    unregister_controller,
)
from sim.environment import make_environment
from sim.plant import Plant
from sim.sensors import make_sensor
from sim.simulate import closed_loop
from sim.tasks import TASKS

P = VerenikiParams()
PLATFORM = Platform(P)
PROBLEM = TASKS["B"].problem()
#: The package's own controllers without the NMPC (its cases are in test_guard_properties.py,
#: with a short horizon).
FAST = sorted(n for n in available_controllers()
              if isinstance(controller_info(n).factory, str) and n not in ("nmpc", "nmpc-c"))


def measurement(t: float = 0.0, **entries) -> Measurement:
    """At rest at Task B's start, jets idle; ``entries`` as ``name=(index, value)``."""
    d = dict(eta=PROBLEM.eta_start, nu=np.zeros(3), eta_dot=np.zeros(3), eta_ddot=np.zeros(3),
             J=np.full(3, P.J_min), phi=np.zeros(3))
    for name, (i, v) in entries.items():
        a = np.array(d[name], float)
        a[i] = v
        d[name] = a
    return Measurement(t, **d)


def in_bounds(u) -> bool:
    u = np.asarray(u, float)
    return (u.shape == (6,) and bool(np.all(np.isfinite(u)))
            and bool(np.all((u[:3] >= P.J_min) & (u[:3] <= P.J_max))))


# --- the issue's cases ----------------------------------------------------------------------------
ISSUE_CASES = [
    ("mbpid", "eta", 0, np.nan, Status.NONFINITE_MEASUREMENT),   # was NaN thrust, status ok
    ("mbpid", "phi", 0, -np.inf, Status.NONFINITE_MEASUREMENT),  # was J_A = NaN
    ("bs", "phi", 0, -np.inf, Status.NONFINITE_MEASUREMENT),     # was NaN angles
    ("lmpc-constrained", "eta", 0, 1e300, Status.IMPLAUSIBLE_MEASUREMENT),  # was 1.09e300 N, ok
    ("lmpc", "eta", 0, 1e300, Status.IMPLAUSIBLE_MEASUREMENT),   # was 1e300 N, "saturated"
    ("mbpid", "eta", 0, 1e300, Status.IMPLAUSIBLE_MEASUREMENT),
    ("bs", "eta", 0, 1e300, Status.IMPLAUSIBLE_MEASUREMENT),
]


@pytest.mark.parametrize(("name", "entry", "index", "value", "status"), ISSUE_CASES)
def test_the_issues_measurements_give_the_idle_command_and_the_right_status(name, entry, index,
                                                                           value, status):
    ctrl = make_controller(name, PLATFORM, PROBLEM)
    ctrl.reset(0.0, measurement())
    u, info = ctrl.step(0.0, measurement(**{entry: (index, value)}))
    assert in_bounds(u), u
    assert info["status"] == status
    assert f"{entry}[{index}" in info["reason"]
    # the jets idle at their present (last valid) state
    np.testing.assert_array_equal(u, np.concatenate([np.full(3, P.J_min), np.zeros(3)]))
    # and the controller was not poisoned: the next normal steps are in bounds and ok
    for k in range(1, 4):
        u, info = ctrl.step(0.1 * k, measurement(0.1 * k))
        assert in_bounds(u), (k, u)
        assert info["status"] == Status.OK


def test_a_bad_phi_entry_holds_the_last_valid_measured_angle():
    ctrl = make_controller("mbpid", PLATFORM, PROBLEM)
    ctrl.reset(0.0, measurement())
    ctrl.step(0.0, measurement(phi=(0, 1.25)))
    u, info = ctrl.step(0.1, measurement(0.1, phi=(0, np.nan)))
    assert info["status"] == Status.NONFINITE_MEASUREMENT
    np.testing.assert_array_equal(u[3:], [1.25, 0.0, 0.0])


# --- every controller is guarded -----------------------------------------------------------------
@pytest.mark.parametrize("name", FAST)
def test_make_controller_returns_it_guarded_with_its_attributes(name):
    ctrl = make_controller(name, PLATFORM, PROBLEM)
    assert is_guarded(ctrl) and not is_guarded(ctrl.inner)
    assert ctrl.name == ctrl.inner.name == name
    assert ctrl.dt == ctrl.inner.dt and ctrl.config is ctrl.inner.config
    assert guard(ctrl) is ctrl                               # never guarded twice
    ctrl.name = "renamed"                                    # writes go to the controller
    assert ctrl.inner.name == "renamed"


def test_the_lmpc_qp_names_survive_the_guard():
    qp = make_controller("lmpc+qp", PLATFORM, PROBLEM)
    assert qp.name == "lmpc+qp" and isinstance(qp.allocator, QPAllocator)


class _Garbage:
    """A user's controller that answers with whatever it is told to."""

    name = "garbage"
    dt = 0.1

    def __init__(self, answer):
        self.answer = answer

    def reset(self, t0, measurement):
        pass

    def step(self, t, measurement):
        if isinstance(self.answer, Exception):
            raise self.answer
        return self.answer


GARBAGE = {
    "nan": (np.full(6, np.nan), {}),
    "huge": (np.array([1e300, 1e300, 1e300, 0.0, 0.0, 0.0]), {}),
    "-inf angle": (np.array([100.0, 100.0, 100.0, -np.inf, 0.0, 0.0]), {}),
    "wrong shape": (np.zeros(5), {}),
    "not numeric": (["a"] * 6, {}),
    "not a pair": np.zeros(6),
    "raises": RuntimeError("boom"),
    "unknown status": (np.full(6, 100.0), {"status": "solved"}),
}


@pytest.mark.parametrize("kind", sorted(GARBAGE))
def test_closed_loop_guards_a_users_controller_that_returns_garbage(kind):
    ctrl = _Garbage(GARBAGE[kind])
    task = TASKS["B"].with_duration(0.3)
    plant = Plant(PLATFORM, control_dt=0.1, plant_dt=0.05)
    steps = list(closed_loop(task, ctrl, plant, make_environment("calm", task),
                             make_sensor("ideal", PLATFORM), 0))
    assert len(steps) == 4
    for s in steps:
        assert in_bounds(s.applied) and in_bounds(s.u), s.applied
        assert s.info["status"] == Status.SOLVER_FAILED, s.info
        assert s.info["reason"]
        assert np.all(np.isfinite(s.x))


def test_a_users_good_controller_passes_unchanged_but_for_the_thrust_bound():
    ctrl = guard(_Garbage((np.array([5.0, 3e4, 500.0, 1.0, -2.0, 7.0]), {"status": "ok"})))
    ctrl.reset(0.0, measurement())
    u, info = ctrl.step(0.0, measurement())
    np.testing.assert_array_equal(u, [P.J_min, P.J_max, 500.0, 1.0, -2.0, 7.0])
    np.testing.assert_array_equal(info["command_requested"], [5.0, 3e4, 500.0, 1.0, -2.0, 7.0])
    assert info["status"] == Status.OK


def test_angles_beyond_the_wrap_range_are_wrapped_and_within_it_kept():
    far = ANGLE_WRAP_RAD + 3.0
    ctrl = guard(_Garbage((np.array([100.0, 100.0, 100.0, far, -far, 12.5]), {})))
    u, _ = ctrl.step(0.0, measurement())
    assert np.all(np.abs(u[3:5]) <= np.pi)
    np.testing.assert_allclose(np.sin(u[3:5]), np.sin([far, -far]), atol=1e-9)
    assert u[5] == 12.5


class _Planned(_Garbage):
    """A controller with a plan (the NMPC's protocol)."""

    plan = np.array([3e4, 500.0, 500.0, 0.5, 0.5, 0.5])

    def safe_command(self, measurement):
        return self.plan


def test_the_safe_command_is_the_controllers_plan_where_it_has_one():
    ctrl = guard(_Planned(RuntimeError("solver crashed")))
    u, info = ctrl.step(0.0, measurement())
    assert info["status"] == Status.FALLBACK and "RuntimeError" in info["reason"]
    np.testing.assert_array_equal(u, [P.J_max, 500.0, 500.0, 0.5, 0.5, 0.5])
    u, info = ctrl.step(0.1, measurement(0.1, nu=(1, np.inf)))
    assert info["status"] == Status.NONFINITE_MEASUREMENT
    np.testing.assert_array_equal(u, [P.J_max, 500.0, 500.0, 0.5, 0.5, 0.5])


def test_a_broken_plan_falls_back_to_holding_the_jets():
    ctrl = _Planned(RuntimeError("x"))
    ctrl.plan = np.full(6, np.nan)
    u, info = guard(ctrl).step(0.0, measurement())
    assert info["status"] == Status.SOLVER_FAILED
    np.testing.assert_array_equal(u, np.concatenate([np.full(3, P.J_min), np.zeros(3)]))


def test_guarding_rejects_what_is_not_a_controller_and_a_wrong_measurement_type():
    with pytest.raises(TypeError, match="controller=.*no step"):
        GuardedController(object())
    ctrl = make_controller("mbpid", PLATFORM, PROBLEM)
    with pytest.raises(TypeError, match="measurement=dict"):
        ctrl.step(0.0, {"eta": [0, 0, 0]})


# --- injected OSQP failures --------------------------------------------------------------------
def _failing_solve(status):
    def solve(self):
        return np.full(self.n, np.nan), {"status": status, "solved": False, "iter": 4000,
                                         "y": np.full(self.m, np.nan), "polished": False,
                                         "solve_time_s": 0.0, "wall_time_s": 0.0}
    return solve


@pytest.mark.parametrize("status", ["maximum iterations reached", "primal infeasible",
                                    "problem non convex"])
@pytest.mark.parametrize("name", ["lmpc-constrained", "lmpc+qp"])
def test_an_osqp_failure_gives_fallback_with_the_reason_and_bounded_commands(monkeypatch, name,
                                                                            status):
    ctrl = make_controller(name, PLATFORM, PROBLEM)
    ctrl.reset(0.0, measurement())
    ctrl.step(0.0, measurement())
    with monkeypatch.context() as mp:
        mp.setattr(FixedPatternQP, "solve", _failing_solve(status))
        u, info = ctrl.step(0.1, measurement(0.1, eta=(0, PROBLEM.eta_start[0] + 50.0)))
    assert info["status"] == Status.FALLBACK and status in info["reason"]
    assert in_bounds(u)
    for k in range(2, 5):                                   # not poisoned
        u, info = ctrl.step(0.1 * k, measurement(0.1 * k))
        assert in_bounds(u) and info["status"] == Status.OK, info


@pytest.mark.parametrize("name", ["lmpc-constrained", "lmpc+qp"])
def test_qp_data_osqp_cannot_take_is_rejected_before_osqp_sees_it(monkeypatch, capfd, name):
    """The issue's "OSQP prints a data-validation error yet returns solved": the data are
    checked first, the step falls back and says why, OSQP prints nothing."""
    ctrl = make_controller(name, PLATFORM, PROBLEM)
    ctrl.reset(0.0, measurement())
    ctrl.step(0.0, measurement())
    real_update = FixedPatternQP.update

    def poisoned(self, P=None, A=None, q=None, l=None, u=None):
        real_update(self, P=P, A=A, q=None if q is None else np.full(len(q), 1e300), l=l, u=u)

    monkeypatch.setattr(FixedPatternQP, "update", poisoned)
    u, info = ctrl.step(0.1, measurement(0.1))
    monkeypatch.undo()
    assert info["status"] == Status.FALLBACK
    assert "data_invalid" in info["reason"] and "q[0]=1e+300" in info["reason"]
    assert in_bounds(u)
    assert "ERROR" not in capfd.readouterr().out
    u, info = ctrl.step(0.2, measurement(0.2))
    assert in_bounds(u) and info["status"] == Status.OK


def test_fixed_pattern_qp_reports_invalid_data_and_recovers():
    qp = FixedPatternQP(ca.Sparsity.diag(2), ca.Sparsity.diag(2),
                        make_controller("lmpc-constrained", PLATFORM, PROBLEM).config.osqp,
                        [1.0, 1.0], [1.0, 1.0], [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
    for bad, where in (({"q": [np.nan, 0.0]}, "q[0]=nan"), ({"A": [1e25, 1.0]}, "Ax[0]=1e+25"),
                       ({"l": [2.0, 0.0], "u": [1.0, 1.0]}, "l[0]=2.0 > u[0]=1.0")):
        qp.update(**bad)
        z, info = qp.solve()
        assert info["status"] == "data_invalid" and where in info["data_error"]
        assert not info["solved"] and np.all(np.isnan(z))
    qp.update(q=[1.0, -1.0], l=[-np.inf, -1.0], u=[np.inf, 1.0], A=[1.0, 1.0])
    z, info = qp.solve()
    assert info["solved"]
    np.testing.assert_allclose(z, [-1.0, 1.0], atol=1e-6)


# --- the envelope ------------------------------------------------------------------------------
def test_the_envelope_names_the_entry_and_its_bounds():
    env = PlausibilityEnvelope()
    tgt = PROBLEM.eta_target
    assert check_measurement(measurement(), P.J_max, tgt, env) is None
    cases = {"nu": (0, 6.0), "eta_dot": (2, 0.6), "eta_ddot": (1, -6.0), "J": (2, 25_001.0),
             "phi": (1, 2e4)}
    for name, (i, v) in cases.items():
        status, reason = check_measurement(measurement(**{name: (i, v)}), P.J_max, tgt, env)
        assert status == Status.IMPLAUSIBLE_MEASUREMENT and reason.startswith(f"{name}[{i}]=")
    status, reason = check_measurement(measurement(J=(0, -1.0)), P.J_max, tgt, env)
    assert status == Status.IMPLAUSIBLE_MEASUREMENT and "J[0]=-1" in reason
    far = measurement(eta=(1, tgt[1] + 1001.0))
    status, reason = check_measurement(far, P.J_max, tgt, env)
    assert status == Status.IMPLAUSIBLE_MEASUREMENT and "1001 m from the target" in reason
    assert check_measurement(measurement(eta=(1, tgt[1] + 999.0)), P.J_max, tgt, env) is None


@pytest.mark.parametrize("field", ["position_radius", "speed_max", "thrust_margin"])
def test_the_envelope_rejects_a_bound_that_is_not_positive(field):
    with pytest.raises(ValueError, match=field):
        PlausibilityEnvelope(**{field: -1.0})


def test_a_realistic_run_never_leaves_the_envelope():
    """Sea, GPS/compass noise and a 30 % heavier plant: every measurement is plausible."""
    task = TASKS["A"].with_duration(60.0)
    heavy = Platform(P.with_mass_factor(1.3))
    ctrl = make_controller("mbpid", PLATFORM, task.problem())
    steps = closed_loop(task, ctrl, Plant(heavy, control_dt=ctrl.dt, plant_dt=0.05),
                        make_environment("sea", task), make_sensor("gps", PLATFORM), 3)
    statuses = {s.info["status"] for s in steps}
    assert statuses == {Status.OK}


# --- the per-controller request limit (bs-paper saturates as the paper did) -------------------
def test_an_infinite_limit_saturates_a_huge_finite_request_and_keeps_what_was_asked():
    asked = np.array([1e9, -1e9, 5e3, 0.3, -0.2, 0.1])
    ctrl = guard(_Garbage((asked, {"status": Status.OK})), P, request_limit_factor=math.inf)
    u, info = ctrl.step(0.0, measurement())
    np.testing.assert_array_equal(u, [P.J_max, P.J_min, 5e3, 0.3, -0.2, 0.1])
    assert info["status"] == Status.OK       # as for an in-range saturated request
    assert "reason" not in info
    np.testing.assert_array_equal(info["command_requested"], asked)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_an_infinite_limit_still_refuses_a_non_finite_request(bad):
    ctrl = guard(_Garbage((np.array([1e4, bad, 1e4, 0.0, 0.0, 0.0]), {})), P,
                 request_limit_factor=math.inf)
    u, info = ctrl.step(0.0, measurement())
    assert info["status"] == Status.SOLVER_FAILED and "not finite" in info["reason"]
    np.testing.assert_array_equal(u, np.concatenate([np.full(3, P.J_min), np.zeros(3)]))


@pytest.mark.parametrize(("factor_of_j_max", "refused"),
                         [(0.99 * REQUEST_LIMIT_FACTOR, False), (1.01 * REQUEST_LIMIT_FACTOR, True),
                          (5e4, True)])
def test_the_default_limit_refuses_beyond_100_j_max_and_saturates_within(factor_of_j_max, refused):
    ctrl = guard(_Garbage((np.array([factor_of_j_max * P.J_max, 1e3, 1e3, 0, 0, 0.0]), {})), P)
    assert ctrl.request_limit_factor == REQUEST_LIMIT_FACTOR == 100.0
    u, info = ctrl.step(0.0, measurement())
    if refused:
        assert info["status"] == Status.SOLVER_FAILED
        assert f"{REQUEST_LIMIT_FACTOR:g} J_max" in info["reason"]
        assert u[0] == P.J_min
    else:
        assert info["status"] == Status.OK and u[0] == P.J_max


@pytest.mark.parametrize("value", [0.5, -1.0, np.nan, "100", True, None])
def test_a_request_limit_that_is_not_a_number_at_least_one_is_refused(value):
    with pytest.raises(ValueError, match="request_limit_factor="):
        GuardedController(_Garbage((np.zeros(6), {})), P, request_limit_factor=value)
    with pytest.raises(ValueError, match="request_limit_factor="):
        ControllerInfo("x", "a:b", request_limit_factor=value)


def test_only_bs_paper_lifts_the_default_limit():
    factors = {n: controller_info(n).request_limit_factor for n in available_controllers()}
    assert factors.pop("bs-paper") == math.inf
    assert factors and set(factors.values()) == {REQUEST_LIMIT_FACTOR}


@pytest.mark.parametrize(("name", "factor"), [("bs", REQUEST_LIMIT_FACTOR), ("bs-paper", math.inf)])
def test_make_controller_gives_the_guard_the_controllers_limit(name, factor):
    assert make_controller(name, PLATFORM, PROBLEM).request_limit_factor == factor


def test_a_registered_controller_can_set_its_limit():
    big = (np.array([1e9, 0, 0, 0, 0, 0.0]), {})
    register_controller("asks-big", lambda platform, problem: _Garbage(big),
                        request_limit_factor=math.inf)
    try:
        u, info = make_controller("asks-big", PLATFORM, PROBLEM).step(0.0, measurement())
    finally:
        unregister_controller("asks-big")
    assert info["status"] == Status.OK and u[0] == P.J_max


def test_bs_paper_runs_saturated_where_bs_with_the_default_limit_is_refused():
    """The paper's unit-weight BS asks for far beyond 100 J_max from the start: with its own
    limit the jets run on the bound; the same law behind the default limit is refused."""
    task = TASKS["B"].with_duration(0.5)
    plant = Plant(PLATFORM, control_dt=0.1, plant_dt=0.05)
    env = make_environment("calm", task)
    runs = {}
    for factor in (math.inf, REQUEST_LIMIT_FACTOR):
        ctrl = guard(make_controller("bs-paper", PLATFORM, task.problem()).inner, P,
                     task.eta_target, request_limit_factor=factor)
        runs[factor] = list(closed_loop(task, ctrl, plant, env, make_sensor("ideal", PLATFORM), 0))
    saturated, refused = runs[math.inf], runs[REQUEST_LIMIT_FACTOR]
    # the guard's default limit; measured 1070 J_max
    assert max(np.abs(s.u[:3]).max() for s in saturated) > REQUEST_LIMIT_FACTOR * P.J_max
    assert all(s.info["status"] == Status.OK for s in saturated)
    assert any(np.isclose(s.applied[:3], P.J_max).any() for s in saturated)
    assert all(s.info["status"] == Status.SOLVER_FAILED for s in refused)
    assert all(np.all(s.applied[:3] == P.J_min) for s in refused)


# --- the preparation phase ----------------------------------------------------------------------
class _Preparing:
    name, dt = "preparing", 1.0

    def __init__(self, fail=False):
        self.fail, self.prepared, self.steps = fail, 0, 0

    def reset(self, t0, m):
        pass

    def prepare(self):
        self.prepared += 1
        if self.fail:
            raise ValueError("broken preparation")

    def step(self, t, m):
        self.steps += 1
        return np.array([10.0, 10.0, 10.0, 0.0, 0.0, 0.0]), {"status": Status.OK}


@pytest.mark.parametrize("fail", [False, True])
def test_the_closed_loop_prepares_after_each_command_and_a_failing_preparation_is_dropped(fail):
    inner = _Preparing(fail)
    task = TASKS["A"].with_duration(5.0)
    plant = Plant(Platform(), control_dt=1.0, plant_dt=0.05)
    steps = list(closed_loop(task, inner, plant, make_environment("calm"),
                             make_sensor("ideal", Platform()), seed=0))
    # after every step but the last, before the next measurement
    assert inner.steps == len(steps) == 6 and inner.prepared == 5
    assert all(s.info["status"] == Status.OK for s in steps)


def test_a_controller_without_a_preparation_is_not_prepared():
    guarded = GuardedController(_Unprepared := type("U", (), {
        "name": "u", "dt": 1.0, "reset": lambda self, t, m: None,
        "step": lambda self, t, m: (np.zeros(6), {})})())
    guarded.prepare()            # nothing to call, nothing raised
    assert not hasattr(_Unprepared, "prepare")
