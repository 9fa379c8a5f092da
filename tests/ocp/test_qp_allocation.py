"""QP thrust allocation (OSQP on the linearised eq. (8)): accuracy, bounds, slack, power, fallback.

Tolerances are stated where they are used. Wrench errors are compared against the *nonlinear*
eq. (8) evaluated by the model at the commanded thrusts and angles (``Platform.jet_wrench``).
"""

import math

import numpy as np
import pytest

from model import Platform, PowerCurve, VerenikiParams, wrap_to_pi
from ocp.allocation import (
    PseudoInverseAllocator,
    QPAllocationConfig,
    QPAllocator,
    make_allocator,
)
from ocp.interface import Measurement
from ocp.qp import OsqpSettings

DT = 0.1
# "matches the request": 1e-3 of the jets' scale per axis (20 N, 20 N, 20 N x d_AG)
REL_TOL = 1e-3


def meas(J, phi):
    z = np.zeros(3)
    return Measurement(0.0, z, z, z, z, np.asarray(J, float), np.asarray(phi, float))


@pytest.fixture(scope="module")
def plat():
    return Platform(VerenikiParams())


@pytest.fixture(scope="module")
def scale(plat):
    p = plat.params
    return np.array([p.J_max, p.J_max, p.J_max * p.d_AG])


def wrench(plat, J, phi):
    return np.asarray(plat.jet_wrench(J, phi)).reshape(3)


def settle(alloc, tau, m, steps):
    """Call the allocator ``steps`` times with a steady request, the jets at the command."""
    alloc.reset()
    for _ in range(steps):
        u, info = alloc.allocate(tau, m)
        m = meas(u[:3], u[3:])
    return u, info


def random_feasible_wrench(plat, rng, frac=0.8):
    """A wrench that three jets produce with thrusts <= frac J_max (inside capacity)."""
    p = plat.params
    return wrench(plat, rng.uniform(0.05, frac, 3) * p.J_max, rng.uniform(0, 2 * math.pi, 3))


def test_wrench_inside_capacity_is_met(plat, scale):
    alloc = QPAllocator(plat, DT)
    rng = np.random.default_rng(0)
    for _ in range(12):
        tau = random_feasible_wrench(plat, rng)
        m = meas(np.full(3, plat.params.J_min), rng.uniform(0, 2 * math.pi, 3))
        # from idle jets at random angles; 40 s leave every jet time to slew 180 deg twice over
        u, info = settle(alloc, tau, m, 400)
        assert info["status"] == "ok" and not info["fallback"]
        err = np.abs(wrench(plat, u[:3], u[3:]) - tau) / scale
        assert err.max() < REL_TOL, (tau, err)
        np.testing.assert_allclose(info["tau_alloc"], wrench(plat, u[:3], u[3:]), atol=1e-6)


def test_one_step_error_is_the_linearisation_remainder(plat, scale):
    # a single call meets the linearised eq. (8); the nonlinear wrench differs from it only by
    # the second-order remainder, bounded by |B_i| (|dJ_i dphi_i| + J0_i dphi_i^2 / 2) per jet
    alloc = QPAllocator(plat, DT)
    rng = np.random.default_rng(1)
    Bn = np.array([np.abs(plat.B[:, 2 * i:2 * i + 2]).sum(axis=1) for i in range(3)]).T
    n_fallback = 0
    for _ in range(100):
        J0 = rng.uniform(plat.params.J_min, plat.params.J_max, 3)
        phi0 = rng.uniform(-10, 10, 3)
        tau = wrench(plat, np.clip(J0 + rng.normal(0, 2e3, 3), 100, 19e3),
                     phi0 + rng.uniform(-1, 1, 3) * alloc.dphi_max)
        alloc.reset()                    # cold: no multipliers, no warm start
        u, info = alloc.allocate(tau, meas(J0, phi0))
        if info["fallback"]:
            n_fallback += 1
            continue
        dJ, dphi = u[:3] - J0, u[3:] - phi0
        remainder = Bn @ (np.abs(dJ * dphi) + J0 * dphi**2 / 2)
        err = np.abs(wrench(plat, u[:3], u[3:]) - tau)
        assert np.all(err <= remainder + np.abs(info["slack"]) + 1e-6 * scale)
    # cold random QPs are the hardest case for OSQP's ADMM (~1 % hit max_iter); in closed loop,
    # warm-started, the failures are rarer still (see the closed-loop tests)
    assert n_fallback <= 3


def test_every_command_respects_thrust_bound_and_one_period_angle_change(plat):
    p = plat.params
    rng = np.random.default_rng(2)
    for mode in ("command", "measured"):
        alloc = QPAllocator(plat, DT, config=QPAllocationConfig(linearize_about=mode))
        m = meas(np.full(3, p.J_min), rng.uniform(0, 2 * math.pi, 3))
        alloc.reset()
        prev = None
        for k in range(300):
            # steady stretches, jumps and requests far beyond the jets' 60 kN capacity
            tau = rng.normal(0, [3e4, 3e4, 8e5]) * (3.0 if k % 50 < 5 else 1.0)
            ref = m.phi if mode == "measured" or prev is None else prev
            u, info = alloc.allocate(tau, m)
            assert not info["fallback"]
            J, phi = u[:3], u[3:]
            assert np.all(J >= p.J_min) and np.all(J <= p.J_max)
            assert np.all(np.abs(phi - ref) <= p.phi_rate_max * DT * (1 + 1e-9))
            prev = phi
            # the jets lag behind the command (a sloppy stand-in for the plant)
            m = meas(0.5 * (m.J + J), 0.5 * (m.phi + phi))


def test_request_beyond_capacity_uses_the_slack_and_stays_in_bounds(plat):
    p = plat.params
    alloc = QPAllocator(plat, DT)
    tau = np.array([1.0e5, 0.0, 0.0])           # 100 kN surge: the jets give at most 60 kN
    u, info = settle(alloc, tau, meas(np.full(3, p.J_min), np.zeros(3)), 200)
    assert info["status"] == "ok"
    np.testing.assert_allclose(u[:3], p.J_max, rtol=1e-6)       # every jet flat out ...
    assert np.all(u[:3] <= p.J_max)
    np.testing.assert_allclose(np.mod(u[3:], 2 * math.pi), math.pi / 2, atol=1e-3)  # ... along +x
    assert info["tau_alloc"][0] == pytest.approx(3 * p.J_max, rel=1e-6)
    assert info["slack"][0] == pytest.approx(tau[0] - 3 * p.J_max, rel=1e-3)   # the slack takes the rest


def test_power_proxy_not_above_pseudo_inverse_for_the_same_wrench(plat):
    smooth = PowerCurve().smooth()

    def power(J):
        return float(np.sum(np.asarray(smooth(np.asarray(J, float).reshape(1, 3))).ravel()))

    pinv = PseudoInverseAllocator(plat, parasitic=False)
    alloc = QPAllocator(plat, DT)
    rng = np.random.default_rng(3)
    n_lower = 0
    for _ in range(20):
        tau = random_feasible_wrench(plat, rng, frac=0.6)
        u0, _ = pinv.allocate(tau, meas(np.full(3, 10.0), np.zeros(3)))
        u, info = settle(alloc, tau, meas(u0[:3], u0[3:]), 150)   # from the pinv allocation
        # the pseudo-inverse for exactly the wrench the QP achieved (a few N below the request)
        up, _ = pinv.allocate(info["tau_alloc"], meas(u0[:3], u0[3:]))
        np.testing.assert_allclose(wrench(plat, up[:3], up[3:]), info["tau_alloc"], atol=1e-6)
        assert power(u[:3]) <= power(up[:3]) * (1 + 1e-9) + 1e-6
        n_lower += power(u[:3]) < power(up[:3]) - 1.0
    assert n_lower >= 10          # and it is strictly better for most wrenches (not a tie)


def test_osqp_failure_falls_back_to_pinv_and_says_so(plat):
    cfg = QPAllocationConfig(osqp=OsqpSettings(max_iter=1, eps_abs=1e-12, eps_rel=1e-12,
                                               polish=False))
    alloc = QPAllocator(plat, DT, parasitic=False, config=cfg)
    pinv = PseudoInverseAllocator(plat, parasitic=False)
    tau = np.array([1.2e4, -4e3, 1.5e5])
    phi_meas = np.array([7.0, -3.0, 20.0])        # continuous plant angles, beyond [0, 2 pi)
    m = meas([500.0, 800.0, 300.0], phi_meas)
    u, info = alloc.allocate(tau, m)
    assert info["fallback"] is True
    assert info["status"] == "fallback" and info["reason"] == info["osqp_status"] != "solved"
    up, _ = pinv.allocate(tau, m)
    np.testing.assert_allclose(u[:3], up[:3])
    np.testing.assert_allclose(wrap_to_pi(u[3:] - up[3:]), 0.0, atol=1e-12)
    assert np.all(np.abs(u[3:] - phi_meas) <= math.pi + 1e-12)   # next to the jets, not in [0, 2pi)
    np.testing.assert_allclose(info["tau_alloc"], tau, rtol=1e-9, atol=1e-6)


def test_continuous_angles_are_used_as_they_come(plat):
    # the same jets reported with angles 2 pi k apart give the same thrusts and the same
    # angle steps: no wrapping of the set-point into [0, 2 pi)
    alloc = QPAllocator(plat, DT)
    tau = np.array([5e3, 8e3, -2e5])
    J = np.array([4e3, 6e3, 2e3])
    phi = np.array([0.3, 2.5, 4.0])
    alloc.reset()
    u1, _ = alloc.allocate(tau, meas(J, phi))
    alloc.reset()
    shift = 2 * math.pi * np.array([3, -2, 1])
    u2, _ = alloc.allocate(tau, meas(J, phi + shift))
    np.testing.assert_allclose(u2[:3], u1[:3], rtol=1e-6, atol=1e-3)
    np.testing.assert_allclose(u2[3:] - shift, u1[3:], atol=1e-6)


def test_set_point_is_resynchronised_when_the_jet_is_far_from_it(plat):
    alloc = QPAllocator(plat, DT)
    tau = np.array([5e3, 0.0, 0.0])
    J, phi = np.full(3, 3e3), np.full(3, math.pi / 2)
    u, _ = alloc.allocate(tau, meas(J, phi))
    far = phi + np.array([0.0, 2.5, 0.0])           # jet B turned elsewhere by someone else
    u2, info = alloc.allocate(tau, meas(J, far))
    assert info["resync"].tolist() == [False, True, False]
    assert abs(u2[4] - far[1]) <= alloc.dphi_max * (1 + 1e-9)


def test_settings_are_validated(plat):
    with pytest.raises(ValueError, match="w_slack"):
        QPAllocationConfig(w_slack=0.0)
    with pytest.raises(ValueError, match="linearize_about"):
        QPAllocationConfig(linearize_about="guess")
    with pytest.raises(ValueError, match="max_iter"):
        OsqpSettings(max_iter=0)
    with pytest.raises(ValueError, match="dt"):
        make_allocator("qp", plat)                   # the QP needs the control period
    with pytest.raises(ValueError, match="allocation"):
        make_allocator("lsq", plat, dt=DT)
    with pytest.raises(ValueError, match="not known"):
        make_allocator("qp", plat, dt=DT, w_nonsense=1.0)
    assert isinstance(make_allocator("qp", plat, dt=DT, w_angle=1e-4), QPAllocator)


def test_mbpid_with_qp_allocation_reaches_the_target_within_bounds():
    from sim import simulate

    r = simulate("A", "mbpid", controller_settings={"allocation": "qp"}, t_final=150.0)
    p = r.config["params"]
    assert set(r.status) == {"ok"}
    assert r.metrics["in_target_at_end"]
    # the paper's 20 kN and 0.84 rad/s bounds, to round-off
    assert r.u[:, :3].max() <= p["J_max"] and r.u[:, :3].min() >= p["J_min"]
    step = np.abs(np.diff(r.u[:, 3:], axis=0))
    assert step.max() <= p["phi_rate_max"] * r.config["control_dt_s"] * (1 + 1e-9)
    assert np.abs(r.xdot[:, 9:12]).max() <= p["phi_rate_max"] + 1e-12


def test_injected_failure_in_closed_loop_is_reported_per_step(plat):
    from ocp.classical.mbpid import make_mbpid
    from sim import TASKS, simulate

    ctrl = make_mbpid(plat, TASKS["B"].problem(), allocation="qp")
    ctrl.allocator = QPAllocator(plat, ctrl.dt, config=QPAllocationConfig(
        osqp=OsqpSettings(max_iter=1, eps_abs=1e-12, eps_rel=1e-12, polish=False)))
    r = simulate("B", ctrl, t_final=5.0)
    assert all(s == "fallback" for s in r.status)
    assert r.metrics["controller_failures"] == len(r.status)
    assert np.all(np.isfinite(r.u))


def test_cli_allocation_option(tmp_path):
    import json
    import subprocess
    import sys

    def vereniki(*args):
        return subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True,
                              text=True, timeout=300)

    r = vereniki("run", "--task", "B", "--controller", "mbpid", "--allocation", "qp",
                 "--t-final", "10", "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    (record,) = tmp_path.glob("taskB_mbpid_s0_*.json")
    summary = json.loads(record.read_text())
    assert summary["config"]["controller_config"]["allocation"] == "qp"
    bad = vereniki("run", "--allocation", "lsq")
    lines = [ln for ln in bad.stderr.splitlines() if ln.strip()]
    assert bad.returncode == 2 and len(lines) == 1 and "--allocation" in lines[0]


@pytest.mark.parametrize("name", ["mbpid", "lmpc", "bs"])
def test_every_allocation_based_controller_takes_the_qp(plat, name):
    from ocp.registry import make_controller
    from sim import TASKS, simulate

    ctrl = make_controller(name, plat, TASKS["A"].problem(), allocation="qp")
    assert isinstance(ctrl.allocator, QPAllocator) and ctrl.allocator.dt == ctrl.dt
    r = simulate("A", ctrl, t_final=10.0)
    assert set(r.status) == {"ok"}                # the allocator's status reaches the run
    assert r.u[:, :3].max() <= plat.params.J_max
