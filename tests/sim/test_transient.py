"""A jet failing during the run: the plant's jet goes to J_min through its own lag from the
failure time, the controller is told after the detection delay, and the transient metrics."""

import math

import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.registry import make_controller
from sim.environment import CalmWater, make_environment
from sim.faults import (
    FailureUnsupported,
    JetFailure,
    failed_controller,
    failure_run,
    failure_settings,
    reconfigure,
    replacement,
)
from sim.plant import Plant
from sim.sensors import IdealSensor
from sim.simulate import closed_loop, simulate
from sim.tasks import get_task
from sim.transient import TRANSIENT_KEYS, transient_metrics

P = VerenikiParams()
TASK = get_task("B")


def _loop(ctrl, fault, environment=None, t_final=20.0):
    task = TASK.with_duration(t_final)
    plant = Plant(Platform(P), control_dt=ctrl.dt)
    env = environment if environment is not None else CalmWater()
    return list(closed_loop(task, ctrl, plant, env, IdealSensor(Platform(P)), 0, fault))


class _ApplyOnly:
    """A fault with ``apply`` alone, on every step: the from-start failure's plant side."""

    def apply(self, u):
        out = np.array(u, float)
        out[1] = P.J_min
        return out


def test_a_failure_from_the_start_is_the_plant_side_on_every_step():
    settings = failure_settings("mbpid", {}, "B", TASK.problem())
    runs = []
    for fault in (JetFailure("B"), JetFailure("B", at=0.0, detected_after=5.0), _ApplyOnly()):
        ctrl = failed_controller("mbpid", settings, "B", TASK.problem())
        runs.append(np.array([s.x for s in _loop(ctrl, fault, make_environment("sea", direction=0.0))]))
    assert np.array_equal(runs[0], runs[2]) and np.array_equal(runs[1], runs[2])


class _IdleA:
    """Commands jet A at J_min always (it carries no load) and records when it is told."""

    name, dt = "idle_a", 0.1

    def __init__(self):
        self.told, self.seen = [], []       # the jets it was told of; (t, told yet) per step
        self.allocator = self

    def fail_jet(self, index):
        self.told.append(index)

    def reset(self, t0, measurement):
        pass

    def step(self, t, m):
        self.seen.append((t, bool(self.told)))
        return np.array([P.J_min, 2000.0, 2000.0, 0.3, -0.2, 0.1]), {}


def test_a_jet_that_carries_no_load_fails_without_changing_the_run():
    # a jet told J_min anyway: holding its command at J_min from t_f is the same command,
    # so the plant's path is bit for bit the intact one; the controller is told at t_f + delay
    intact = _loop(_IdleA(), None)
    ctrl = _IdleA()
    for s in _loop(ctrl, JetFailure("A", at=5.0, detected_after=1.5)):
        assert np.array_equal(s.x, intact[s.k].x)
    assert ctrl.told == [0]
    assert [t for t, told in ctrl.seen if told][0] == pytest.approx(6.5)


def test_before_the_failure_the_run_is_the_intact_one_and_after_it_the_jet_decays():
    settings, fault = failure_run("lmpc", None, "A", TASK.problem(), at=10.0, detected_after=1.0)
    assert settings == {"allocation": "qp"}
    env = make_environment("sea", direction=0.0)
    a = simulate(TASK, "lmpc", controller_settings=settings, environment=env, t_final=30.0)
    b = simulate(TASK, "lmpc", controller_settings=settings, environment=env, t_final=30.0,
                 fault=fault)
    k = int(np.searchsorted(a.t, 10.0 - 1e-9))
    assert np.array_equal(a.x[:k + 1], b.x[:k + 1]) and np.array_equal(a.u[:k], b.u[:k])
    assert not np.array_equal(a.x[k + 1:], b.x[k + 1:])
    # the plant's first-order thrust lag, not a jump: J - J_min shrinks by exp(-dt/tau_J)
    J = b.x[k:k + 6, 6] - P.J_min
    assert J[0] > 1000.0
    assert np.allclose(J[1:] / J[:-1], math.exp(-b.config["control_dt_s"] / P.tau_J), rtol=1e-3)
    # told 1 s later: the controller asks jet A for J_min from then on, not before
    kd = int(np.searchsorted(b.t, 11.0 - 1e-9))
    assert np.all(b.u[kd:, 0] <= P.J_min + 1e-9) and b.u[k:kd, 0].max() > 1000.0
    m = b.metrics
    assert set(TRANSIENT_KEYS) <= set(m) and m["failure_detected_at_s"] == pytest.approx(11.0)
    assert "failure_at_s" not in a.metrics
    assert b.summary["config"]["fault"]["at"] == 10.0


def test_the_nmpc_is_rebuilt_without_the_jet_and_keeps_its_estimate():
    ctrl = make_controller("nmpc", Platform.shared(), TASK.problem(), codegen=False)
    spare = replacement(ctrl, "C")
    new = reconfigure(ctrl, "C", 3.0, None, spare)
    assert new is spare and new.config.jets_available == (True, True, False)
    assert new.ocp.u_upper[2] == P.J_min and new.observer is ctrl.observer
    assert new.config.horizon == ctrl.config.horizon


def _series(r):
    return np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])


def test_transient_metrics_on_a_hand_made_radius():
    t = np.arange(0.0, 10.5, 1.0)
    r = np.array([0, 1, 2, 6, 8, 4, 7, 3, 2, 1, 1], float)       # circle 5 m
    X = _series(r)
    X[8, 2] = math.radians(20.0)                                 # heading out at t = 8
    m = transient_metrics(t, X, (0, 0, 0), 5.0, math.radians(10.0), 2.0, 3.0)
    assert m["peak_radius_after_failure_m"] == 8.0 and m["inside_at_failure"]
    assert m["peak_heading_error_after_failure_deg"] == pytest.approx(20.0)
    assert m["time_to_recover_s"] == pytest.approx(7.0)          # inside from t = 9 on
    assert not m["footprint_held_after_failure"]
    # what happens before the failure is not judged; never out: recovered at once
    held = transient_metrics(t, _series(np.minimum(r, 4.0)), (0, 0, 0), 5.0, 0.1, 2.0)
    assert held["time_to_recover_s"] == 0.0 and held["footprint_held_after_failure"]
    assert held["failure_detected_at_s"] is None
    out = transient_metrics(t, _series(r + 10.0 * (t > 5)), (0, 0, 0), 5.0, 0.1, 2.0)
    assert out["time_to_recover_s"] is None


@pytest.mark.parametrize("kwargs, name", [({"at": -1.0}, "at"), ({"at": math.nan}, "at"),
                                           ({"detected_after": -0.5}, "detected_after"),
                                           ({"jet": "D"}, "failed_jet")])
def test_bad_failures_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        JetFailure(**{"jet": "A", **kwargs})


def test_a_controller_that_cannot_be_told_is_refused_before_the_first_step():
    pinv = make_controller("mbpid", Platform.shared(), TASK.problem())
    with pytest.raises(FailureUnsupported, match="pinv"):
        next(iter(_loop(pinv, JetFailure("A", at=5.0))))


def test_a_failure_after_the_end_is_refused_before_the_run():
    with pytest.raises(ValueError, match="fault.at"):
        simulate(TASK, "mbpid", t_final=5.0, fault=JetFailure("A", at=5.0))
    with pytest.raises(ValueError, match="t_fail"):
        transient_metrics(np.arange(3.0), np.zeros((3, 3)), (0, 0, 0), 1.0, 0.1, 7.0)


def test_the_capability_fails_the_jet_at_the_settling_time_in_transient_mode():
    from sim.study.capability import CapabilityConfig
    from sim.study.capability.dynamic import capability_spec
    from sim.study.engine.spec import RunSpec, execute

    kw = dict(directions_deg=(90.0,), duration_s=30.0, settling_time_s=10.0)
    start = capability_spec(CapabilityConfig(**kw), "lmpc", "jet_A_failed", 90.0, 5.0,
                            {"allocation": "qp"})
    tr_cfg = CapabilityConfig(**kw, failure_mode="transient")
    tr = capability_spec(tr_cfg, "lmpc", "jet_A_failed", 90.0, 5.0, {"allocation": "qp"})
    intact = capability_spec(tr_cfg, "lmpc", "intact", 90.0, 5.0)
    assert start.fail_at == 0.0 and "fail_at" not in start.to_dict()
    assert tr.fail_at == 10.0 and tr.to_dict()["fail_at"] == 10.0 and tr.key != start.key
    assert intact.fail_at == 0.0 and intact.failed_jet is None
    rec, _ = execute(tr)
    assert rec["status"] == "ok", rec["error"]
    assert rec["metrics"]["failure_at_s"] == 10.0
    assert rec["metrics"]["failure_detected_at_s"] == pytest.approx(11.0)
    with pytest.raises(ValueError, match="fail_at"):
        RunSpec("B", "lmpc", fail_at=5.0)
    from sim.study.capability.report import settings_entry
    assert settings_entry(tr_cfg, tr_cfg.relation(), P.J_max)["failure_mode"] == "transient"
    assert CapabilityConfig(**kw).failure_mode == "from-start"
