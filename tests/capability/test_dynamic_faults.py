"""Jet failures in the closed loop: the plant's failed jet stays at J_min,
the controller re-allocates through its bounds, and a controller that cannot is refused."""

import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.allocation import QPAllocator
from ocp.interface import Measurement
from ocp.registry import make_controller
from sim.environment import make_environment
from sim.faults import FailureUnsupported, JetFailure, failed_controller, failure_settings, prepare_failed
from sim.plant import Plant
from sim.sensors import IdealSensor
from sim.simulate import closed_loop
from sim.study.engine.spec import RunSpec, execute
from sim.tasks import get_task

P = VerenikiParams()
TASK = get_task("B")


def test_failed_jet_applied_thrust_is_j_min_throughout():
    settings = failure_settings("mbpid", {}, "B", TASK.problem())
    assert settings == {"allocation": "qp"}
    ctrl = failed_controller("mbpid", settings, "B", TASK.problem())
    assert ctrl.allocator.J_upper[1] == P.J_min and ctrl.allocator.J_upper[0] == P.J_max
    task = TASK.with_duration(60.0)
    env = make_environment("sea", direction=0.0)
    plant = Plant(Platform(P), control_dt=ctrl.dt)
    steps = list(closed_loop(task, ctrl, plant, env, IdealSensor(Platform(P)), 0,
                             JetFailure("B")))
    applied = np.array([s.applied for s in steps])
    x = np.array([s.x for s in steps])
    assert np.all(applied[:, 1] == P.J_min)
    assert np.allclose(x[:, 7], P.J_min)                      # the plant's jet B: J_min
    # the controller re-allocated: it never asked jet B for more than J_min either, and the
    # other two jets carried the load (measured 8.1 kN and 4.9 kN)
    assert np.all(np.array([s.u for s in steps])[:, 1] <= P.J_min + 1e-9)
    assert x[:, 6].max() > 1000.0 and x[:, 8].max() > 1000.0


def test_qp_allocation_with_a_failed_jet_meets_a_feasible_request():
    alloc = QPAllocator(Platform(P), dt=0.1)
    alloc.fail_jet(0)
    z = np.zeros(3)

    def measured(J, phi):
        return Measurement(0.0, z, z, z, z, np.asarray(J, float), np.asarray(phi, float))

    m = measured(np.full(3, 4000.0), z)
    tau = np.array([-3000.0, 0.0, 0.0])
    for _ in range(200):                        # the angles turn at their rate limit
        u, info = alloc.allocate(tau, m)
        m = measured(u[:3], u[3:])
    assert u[0] == P.J_min
    assert np.allclose(info["tau_alloc"], tau, atol=30.0)       # measured within 0.4 N


def test_a_controller_without_bounds_cannot_run_a_failure():
    ctrl = failed_controller("mbpid", {"allocation": "qp"}, "A", TASK.problem())
    assert ctrl.allocator.J_upper[0] == P.J_min
    pinv = make_controller("mbpid", Platform(P), TASK.problem())
    with pytest.raises(FailureUnsupported, match="pinv"):
        prepare_failed(pinv, "A")
    # a run spec that asks for it records the reason instead of raising
    rec, _ = execute(RunSpec("B", "mbpid", failed_jet="A", t_final=1.0))
    assert rec["status"] == "failed" and "cannot re-allocate" in rec["error"]


def test_the_nmpc_is_told_through_its_bounds():
    s = failure_settings("nmpc", {}, "C", TASK.problem())
    assert s["jets_available"] == (True, True, False)


def test_failed_jet_is_left_out_of_existing_run_keys():
    a = RunSpec("B", "mbpid")
    assert "failed_jet" not in a.to_dict()
    b = a.replace(failed_jet="A")
    assert b.to_dict()["failed_jet"] == "A" and b.key != a.key
    assert RunSpec.from_dict(b.to_dict()) == b
    with pytest.raises(ValueError, match="failed_jet='D'"):
        a.replace(failed_jet="D")
    with pytest.raises(ValueError, match="jet"):
        JetFailure("X")
