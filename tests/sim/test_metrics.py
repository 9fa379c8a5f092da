"""Metrics on trajectories whose integrals are known in closed form."""

import math

import numpy as np
import pytest

from model import PowerCurve
from sim.metrics import compute_metrics, energy_by_window, time_to_target


def write_curve(tmp_path, a, b):
    path = tmp_path / "lin.csv"
    rows = "\n".join(f"{t},{a + b * t}" for t in np.linspace(0, 2e4, 5))
    path.write_text("thrust_N,power_W\n" + rows + "\n")
    return PowerCurve(path)


def base(n=6001, T=600.0):
    t = np.linspace(0, T, n)
    X = np.zeros((n, 12))
    U = np.zeros((n, 6))
    Xd = np.zeros((n, 12))
    return t, X, U, Xd


TOL = math.radians(10.0)


def run(t, X, U, Xd, pc, radius=5.0, tol=TOL):
    return compute_metrics(t, X, U, Xd, pc, (0.0, 0.0, 0.0), radius, tol, 20e3, 0.84)


def test_energy_of_a_linear_thrust_ramp(tmp_path):
    # P = a + b J (linear curve), J_i(t) = k t  ->  E = 3 (a T + b k T^2 / 2)
    a, b, k = 1000.0, 5.0, 20.0
    pc = write_curve(tmp_path, a, b)
    t, X, U, Xd = base()
    X[:, 6:9] = (k * t)[:, None]
    m = run(t, X, U, Xd, pc)
    T = 600.0
    assert m["E_J"] == pytest.approx(3 * (a * T + b * k * T**2 / 2), rel=1e-12)


def test_energy_by_window_of_a_linear_thrust_ramp(tmp_path):
    # the same ramp: E over [t0, t1] = 3 (a (t1 - t0) + b k (t1^2 - t0^2) / 2), and the
    # windows add up to the whole run's E
    a, b, k = 1000.0, 5.0, 20.0
    pc = write_curve(tmp_path, a, b)
    t, X, U, Xd = base()
    X[:, 6:9] = (k * t)[:, None]
    edges = [0.0, 60.0, 120.0, 600.0]
    parts = energy_by_window(t, X, pc, edges)
    for t0, t1, e in zip(edges[:-1], edges[1:], parts, strict=True):
        assert e == pytest.approx(3 * (a * (t1 - t0) + b * k * (t1**2 - t0**2) / 2), rel=1e-12)
    assert sum(parts) == pytest.approx(run(t, X, U, Xd, pc)["E_J"], rel=1e-12)


@pytest.mark.parametrize("edges", [[0.0], [0.0, 60.0, 60.0], [120.0, 60.0], [[0.0, 1.0]]])
def test_energy_windows_must_be_increasing_times(tmp_path, edges):
    t, X, _, _ = base()
    with pytest.raises(ValueError, match="edges="):
        energy_by_window(t, X, write_curve(tmp_path, 1.0, 1.0), edges)


def test_accuracy_G_and_PI_on_an_exponential_approach(tmp_path):
    # x(t) = x0 e^{-t/s}, y = 0, psi = 0  ->  G = x0 s (1 - e^{-T/s})
    pc = write_curve(tmp_path, 100.0, 0.0)
    t, X, U, Xd = base(n=60001)
    x0, s, T = -20.0, 50.0, 600.0
    X[:, 0] = x0 * np.exp(-t / s)
    m = run(t, X, U, Xd, pc)
    G = abs(x0) * s * (1 - math.exp(-T / s))
    assert m["G"] == pytest.approx(G, rel=1e-6)
    assert m["E_J"] == pytest.approx(3 * 100.0 * T, rel=1e-12)
    assert m["PI"] == pytest.approx((m["E_J"] / T) * (G / T), rel=1e-6)
    assert m["d_max_m"] == pytest.approx(20.0)
    # inside the 5 m circle from x0 e^{-t/s} = 5, i.e. t = s ln 4
    assert m["time_to_target_s"] == pytest.approx(s * math.log(4.0), abs=0.02)
    assert m["in_target_at_end"] is True


def test_heading_error_counts_in_radians_and_wraps(tmp_path):
    pc = write_curve(tmp_path, 0.0, 0.0)
    t, X, U, Xd = base()
    X[:, 2] = 2 * math.pi + 0.1                      # same as 0.1 rad
    m = run(t, X, U, Xd, pc)
    assert m["G"] == pytest.approx(0.1 * 600.0, rel=1e-12)
    assert m["final_heading_deg"] == pytest.approx(math.degrees(0.1))


def test_bound_shares_and_peaks(tmp_path):
    pc = write_curve(tmp_path, 0.0, 0.0)
    t, X, U, Xd = base(n=1001)
    U[:250, 0] = 25e3                                  # a quarter of the time above 20 kN
    Xd[:100, 9] = 0.84                                 # a tenth on the rate bound
    Xd[100:200, 10] = -0.5
    X[:, 7] = 12e3
    m = run(t, X, U, Xd, pc)
    assert m["thrust_command_on_bound_fraction"][0] == pytest.approx(250 / 1001)
    assert m["angle_rate_on_bound_fraction"] == pytest.approx([100 / 1001, 0.0, 0.0])
    assert m["max_angle_rate_rad_s"] == pytest.approx(0.84)
    assert m["max_thrust_N"] == pytest.approx(12e3)


def test_time_to_target_requires_staying_inside():
    t = np.arange(6.0)
    assert time_to_target(t, np.array([0, 1, 0, 1, 1, 1], bool)) == 3.0
    assert time_to_target(t, np.array([1, 1, 1, 1, 1, 0], bool)) is None
    assert time_to_target(t, np.ones(6, bool)) == 0.0
