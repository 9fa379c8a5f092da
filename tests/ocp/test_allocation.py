"""Allocation of eqs. (7)-(11): round trips, angles, parasitic-thrust reduction."""

import math

import numpy as np
import pytest

from model import Platform, VerenikiParams
from ocp.allocation import PseudoInverseAllocator, parasitic_factor, resolve_jets
from ocp.interface import Measurement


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
    c = parasitic_factor(np.radians([350.0]), np.radians([10.0]), 0.735)
    assert c[0] == pytest.approx(math.exp(-0.735 * math.radians(20.0)))
    assert parasitic_factor(np.array([math.pi]), np.array([0.0]), 0.735)[0] == pytest.approx(
        math.exp(-0.735 * math.pi))


def test_resolve_jets_angles_and_thrusts():
    J, phi = resolve_jets([0.0, -1.0, 1.0, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(J, [1.0, 1.0, 2.0])
    np.testing.assert_allclose(phi, [math.pi, math.pi / 2, 0.0])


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
