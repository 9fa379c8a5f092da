"""The jets' wear metrics on angle and thrust series whose travel and reversals are known."""

import math

import numpy as np
import pytest

from model import PowerCurve
from sim.metrics import REVERSAL_DEADBAND, compute_metrics, reversals, wear_metrics

RATE_MAX = 0.84
T = 600.0


def series(n=60001):
    t = np.linspace(0.0, T, n)
    return t, np.zeros((n, 12)), np.zeros((n, 12))


def triangle(t, amplitude, period):
    """Starts at 0 rising; peaks of +-amplitude at a quarter and three quarters of a period."""
    phase = (t / period + 0.25) % 1.0
    return amplitude * (4.0 * np.abs(phase - 0.5) - 1.0) * -1.0


def test_a_triangle_wave_travels_four_amplitudes_and_reverses_twice_per_period():
    t, X, Xd = series()
    amps = np.radians([10.0, 20.0, 5.0])
    period = 6.0                                    # 100 periods; rates 0.06 to 0.23 rad/s
    for j, a in enumerate(amps):
        X[:, 9 + j] = triangle(t, a, period)
        Xd[:, 9 + j] = np.gradient(X[:, 9 + j], t)
    m = wear_metrics(t, X, Xd, RATE_MAX)
    f_per_h = 3600.0 / period
    want = [4 * math.degrees(a) * f_per_h for a in amps]
    assert m["azimuth_travel_deg_per_h"] == pytest.approx(want, rel=1e-9)
    assert m["azimuth_travel_total_deg_per_h"] == pytest.approx(sum(want), rel=1e-9)
    # 2 per period over 100 whole periods, counted per hour of the 600 s run
    assert m["azimuth_reversals_per_h"] == pytest.approx([200 * 3600.0 / T] * 3)
    assert m["azimuth_reversals_total_per_h"] == pytest.approx(3 * 200 * 3600.0 / T)
    assert m["azimuth_range_deg"] == pytest.approx([2 * math.degrees(a) for a in amps], rel=1e-9)
    assert m["thrust_variation_kN_per_h"] == [0.0, 0.0, 0.0]


def test_noise_below_the_deadband_adds_no_reversal_but_would_without_it():
    t, X, Xd = series()
    w = 2 * math.pi / 100.0                         # 6 periods: 12 reversals
    a = 1.0                                         # rate amplitude a w = 0.063 rad/s
    band = REVERSAL_DEADBAND * RATE_MAX
    noise = np.random.default_rng(1).uniform(-0.9 * band, 0.9 * band, (t.size, 3))
    X[:, 9:12] = (a * np.sin(w * t))[:, None]
    Xd[:, 9:12] = (a * w * np.cos(w * t))[:, None] + noise
    assert a * w > band                             # the sine's own swings do pass the band
    np.testing.assert_array_equal(reversals(Xd[:, 9:12], band), [12, 12, 12])
    assert (reversals(Xd[:, 9:12], 0.0) > 1000).all()
    m = wear_metrics(t, X, Xd, RATE_MAX)
    assert m["azimuth_reversals_per_h"] == pytest.approx([12 * 3600.0 / T] * 3)


def test_a_rate_inside_the_band_never_reverses():
    rate = np.array([[0.5], [0.01], [-0.01], [0.01], [0.5], [-0.01], [-0.5], [0.0], [0.5]])
    np.testing.assert_array_equal(reversals(rate, 0.042), [2])


def test_thrust_variation_of_a_ramp_up_and_down_in_kN_per_hour():
    t, X, Xd = series()
    up = np.minimum(t, T - t) / (T / 2)             # 0 -> 1 -> 0
    X[:, 6] = 10e3 * up                             # 20 kN of variation
    X[:, 7] = 5e3                                   # constant: none
    X[:, 8] = 20e3 * up
    m = wear_metrics(t, X, Xd, RATE_MAX)
    per_h = 3600.0 / T
    assert m["thrust_variation_kN_per_h"] == pytest.approx([20 * per_h, 0.0, 40 * per_h])
    assert m["thrust_variation_total_kN_per_h"] == pytest.approx(60 * per_h)
    assert m["azimuth_travel_deg_per_h"] == [0.0, 0.0, 0.0]


def test_the_window_after_a_settling_time():
    t, X, Xd = series()
    X[:, 9] = np.where(t < 100.0, np.radians(90.0) * t / 100.0, np.radians(90.0))
    X[:, 10] = np.where(t < 100.0, 0.0, np.radians(30.0) * (t - 100.0) / (T - 100.0))
    whole = wear_metrics(t, X, Xd, RATE_MAX)
    late = wear_metrics(t, X, Xd, RATE_MAX, from_s=100.0)
    assert whole["azimuth_travel_deg_per_h"][:2] == pytest.approx([90 * 6, 30 * 6])
    assert late["azimuth_travel_deg_per_h"][:2] == pytest.approx([0.0, 30 * 3600 / 500], abs=1e-9)
    assert late["wear_from_s"] == 100.0 and whole["wear_from_s"] == 0.0


def test_wrapped_angles_travel_the_short_way():
    t, X, Xd = series(n=6001)
    X[:, 9] = ((np.radians(30.0) * t / T + np.pi) % (2 * np.pi)) - np.pi + np.radians(179.0)
    X[:, 9] = (X[:, 9] + np.pi) % (2 * np.pi) - np.pi     # passes +-180 deg once
    m = wear_metrics(t, X, Xd, RATE_MAX)
    assert m["azimuth_travel_deg_per_h"][0] == pytest.approx(30 * 6, rel=1e-9)


@pytest.mark.parametrize("kwargs", [dict(from_s=-1.0), dict(from_s=T), dict(from_s=math.nan),
                                    dict(phi_rate_max=0.0), dict(deadband=-0.1)])
def test_bad_settings_are_refused_by_name(kwargs):
    t, X, Xd = series(n=11)
    args = {"phi_rate_max": RATE_MAX, **kwargs}
    with pytest.raises(ValueError, match=next(iter(kwargs)).replace("from_s", "wear_from_s")):
        wear_metrics(t, X, Xd, **args)


def test_compute_metrics_carries_the_wear_and_its_window(tmp_path):
    path = tmp_path / "lin.csv"
    path.write_text("thrust_N,power_W\n0,0\n5000,250\n10000,500\n20000,1000\n")
    t, X, Xd = series(n=6001)
    X[:, 9:12] = triangle(t, np.radians(10.0), 60.0)[:, None]
    Xd[:, 9:12] = np.gradient(X[:, 9:12], t, axis=0)
    U = np.zeros((t.size, 6))
    m = compute_metrics(t, X, U, Xd, PowerCurve(path), (0, 0, 0), 5.0, 0.1, 20e3, RATE_MAX,
                        wear_from_s=120.0)
    assert m["azimuth_travel_total_deg_per_h"] == pytest.approx(3 * 40 * 60, rel=1e-6)
    assert m["wear_from_s"] == 120.0
    assert m["angle_rate_on_bound_fraction"] == [0.0, 0.0, 0.0]
