"""Allocation of eqs. (7)-(11): round trips, angles, parasitic-thrust reduction."""

import math

import casadi as ca
import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.allocation import PseudoInverseAllocator, mod_2pi, parasitic_factor, resolve_jets
from ocp.interface import Measurement
from ocp.model_based import ModelBasedWrench


def meas(phi, J=(10.0, 10.0, 10.0)):
    z = np.zeros(3)
    return Measurement(0.0, z, z, z, z, np.asarray(J, float), np.asarray(phi, float))


@pytest.fixture(scope="module")
def plat():
    return Platform(VerenikiParams())


def test_B_times_pinv_is_identity(plat):
    alloc = PseudoInverseAllocator(plat)
    np.testing.assert_allclose(plat.B @ alloc.B_pinv, np.eye(3), atol=1e-12)


def test_allocated_jets_reproduce_the_wrench(plat):
    alloc = PseudoInverseAllocator(plat, parasitic=False)
    rng = np.random.default_rng(0)
    for _ in range(100):
        tau = rng.normal(0, [1.5e4, 1.5e4, 2e5])
        u, info = alloc.allocate(tau, meas(rng.uniform(0, 2 * math.pi, 3)))
        J, phi = u[:3], u[3:]
        assert np.all((phi >= 0) & (phi < 2 * math.pi))      # eq. (9)
        np.testing.assert_allclose(np.asarray(plat.jet_wrench(J, phi)).ravel(), tau,
                                   rtol=1e-9, atol=1e-6)


def test_minimum_norm_solution(plat):
    # eq. (10): among all f with B f = tau the pseudo-inverse one has the least norm
    alloc = PseudoInverseAllocator(plat, parasitic=False)
    rng = np.random.default_rng(1)
    tau = np.array([1e4, -5e3, 1e5])
    f0 = alloc.B_pinv @ tau
    null = np.linalg.svd(plat.B)[2][3:].T
    for _ in range(20):
        f = f0 + null @ rng.normal(0, 1e3, 3)
        assert np.linalg.norm(f) >= np.linalg.norm(f0)


def test_parasitic_factor_lowers_thrust_when_jet_points_away(plat):
    on = PseudoInverseAllocator(plat, parasitic=True)
    off = PseudoInverseAllocator(plat, parasitic=False)
    tau = np.array([2e4, 0.0, 0.0])
    u_off, _ = off.allocate(tau, meas([0.0, 0.0, 0.0]))
    target = u_off[3:]
    aligned, _ = on.allocate(tau, meas(target))
    away, info = on.allocate(tau, meas(np.mod(target + math.pi * 0.9, 2 * math.pi)))
    np.testing.assert_allclose(aligned[:3], u_off[:3], rtol=1e-12)   # c = 1 when aligned
    assert np.all(away[:3] < 0.2 * u_off[:3])
    np.testing.assert_allclose(info["parasitic_factor"], math.exp(-0.735 * 0.9 * math.pi), rtol=1e-9)


def test_parasitic_factor_wraps_the_angle_difference():
    # 350 deg vs 10 deg is 20 deg apart, not 340
    c = parasitic_factor(ca.DM(np.radians([350.0])), ca.DM(np.radians([10.0])), 0.735)
    assert float(c[0]) == pytest.approx(math.exp(-0.735 * math.radians(20.0)))
    assert float(parasitic_factor(ca.DM(math.pi), ca.DM(0.0), 0.735)) == pytest.approx(
        math.exp(-0.735 * math.pi))


def test_resolve_jets_angles_and_thrusts():
    J, phi = resolve_jets(ca.DM([0.0, -1.0, 1.0, 0.0, 0.0, 2.0]))
    np.testing.assert_allclose(np.asarray(J).ravel(), [1.0, 1.0, 2.0])
    np.testing.assert_allclose(np.asarray(phi).ravel(), [math.pi, math.pi / 2, 0.0])


def test_mod_2pi_follows_numpy():
    a = np.array([-13.0, -2 * math.pi, -1.0, -1e-300, 0.0, 1.0, 2 * math.pi, 7.0, 40.0])
    np.testing.assert_array_equal(np.asarray(mod_2pi(ca.DM(a))).ravel(), np.mod(a, 2 * math.pi))


def numpy_allocation(alloc, tau, phi):
    """Eqs. (7)-(11) in NumPy, written independently of the package's CasADi Function."""
    f = (alloc.B_pinv @ tau).reshape(3, 2)
    J = np.hypot(f[:, 0], f[:, 1])
    phi_des = np.mod(np.arctan2(f[:, 0], f[:, 1]), 2 * np.pi)
    phi_now = np.mod(phi, 2 * np.pi)
    phi_des = np.where(J < max(alloc.hold_below, 1e-9), phi_now, phi_des)
    d = np.abs(np.arctan2(np.sin(phi_des - phi_now), np.cos(phi_des - phi_now)))
    c = np.exp(-alloc.a * d) if alloc.parasitic else np.ones(3)
    J_cmd = np.maximum(c * J, alloc.params.J_min)
    return np.concatenate([J_cmd, phi_des]), J, c, J_cmd > alloc.params.J_max


@pytest.mark.parametrize("parasitic", [True, False])
def test_the_casadi_allocation_matches_a_numpy_reference(plat, parasitic):
    alloc = PseudoInverseAllocator(plat, parasitic=parasitic, hold_below=200.0)
    rng = np.random.default_rng(3)
    for i in range(2000):
        tau = rng.normal(0, [1.5e4, 1.5e4, 2e5]) * (1e-2 if i % 4 == 0 else 1.0)  # some held
        phi = rng.uniform(-8.0, 8.0, 3)
        u, info = alloc.allocate(tau, meas(phi))
        u_ref, J_ref, c_ref, sat_ref = numpy_allocation(alloc, tau, phi)
        # the same operations; libm and NumPy's vector loops may round the last bit apart
        np.testing.assert_allclose(u, u_ref, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(info["J_alloc"], J_ref, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(info["parasitic_factor"], c_ref, rtol=1e-13)
        assert info["saturated"].dtype == bool
        np.testing.assert_array_equal(info["saturated"], sat_ref)
        np.testing.assert_array_equal(info["tau_des"], tau)


def test_the_composed_command_is_the_wrench_then_the_allocation(plat):
    wrench = ModelBasedWrench(plat)
    alloc = PseudoInverseAllocator(plat)
    rng = np.random.default_rng(4)
    for _ in range(200):
        eta, eta_dot = rng.normal(0, [20, 20, 2]), rng.normal(0, [0.5, 0.5, 0.05])
        f_fb, m = rng.normal(0, 0.05, 3), meas(rng.uniform(-4, 4, 3))
        u, info = wrench.command(eta, eta_dot, f_fb, alloc, m)
        u_2, info_2 = alloc.allocate(wrench(eta, eta_dot, f_fb), m)
        np.testing.assert_array_equal(u, u_2)               # one call, the same numbers
        assert info.keys() == info_2.keys()
        for k in info:
            np.testing.assert_array_equal(info[k], info_2[k])


def test_the_command_follows_a_swapped_allocator(plat):
    wrench = ModelBasedWrench(plat)
    on, off = PseudoInverseAllocator(plat), PseudoInverseAllocator(plat, parasitic=False)
    tau_args = (np.zeros(3), np.zeros(3), np.array([0.02, 0.0, 0.0]))
    m = meas([math.pi, math.pi, math.pi])                    # every jet pointing away
    u_on, _ = wrench.command(*tau_args, on, m)
    u_off, info = wrench.command(*tau_args, off, m)
    np.testing.assert_array_equal(info["parasitic_factor"], np.ones(3))
    assert np.all(u_off[:3] > u_on[:3])

    class Other:                                           # no CasADi allocation: the wrench
        def allocate(self, tau, measurement):
            return np.concatenate([tau, tau]), {"tau_des": tau}
    u, info = wrench.command(*tau_args, Other(), m)
    np.testing.assert_array_equal(u[:3], wrench(*tau_args))

    class HalfCasadi(Other):                              # a Function, but no evaluated()
        function = on.function
    u, info = wrench.command(*tau_args, HalfCasadi(), m)
    np.testing.assert_array_equal(u[:3], wrench(*tau_args))


def test_commanded_thrust_never_below_idle(plat):
    alloc = PseudoInverseAllocator(plat)
    u, _ = alloc.allocate(np.zeros(3), meas([1.0, 2.0, 3.0]))
    assert np.all(u[:3] >= plat.params.J_min)
    np.testing.assert_allclose(u[3:], [1.0, 2.0, 3.0])        # no direction: hold the angle


def test_small_allocations_hold_the_jet_angle(plat):
    hold = PseudoInverseAllocator(plat, parasitic=False, hold_below=200.0)
    paper = PseudoInverseAllocator(plat, parasitic=False, hold_below=0.0)
    tau = np.array([30.0, 0.0, 0.0])                  # a few tens of newtons: no jet above 200 N
    phi_now = np.array([0.3, 1.0, 2.0])
    u_hold, info = hold.allocate(tau, meas(phi_now))
    u_paper, _ = paper.allocate(tau, meas(phi_now))
    assert np.all(info["J_alloc"] < hold.hold_below)
    np.testing.assert_allclose(u_hold[3:], phi_now)
    assert not np.allclose(u_paper[3:], phi_now)      # eq. (9) turns them
    assert PseudoInverseAllocator(plat).hold_below == plat.params.J_min
    big, _ = hold.allocate(100 * tau * 10, meas(phi_now))
    assert not np.allclose(big[3:], phi_now)          # a real demand still turns them
