"""GPS/compass sensing: the Butterworth filter against its design, differencing against
a known sinusoid, noise levels, seeds, heading unwrapping, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from model import Platform
from sim import simulate
from sim.sensors import (
    ButterworthFilter,
    FiniteDifference,
    GPSCompassConfig,
    GPSCompassSensor,
    IdealSensor,
    available_sensors,
    default_sensor,
    make_sensor,
)

PLAT = Platform()


def _fit_amplitude(t, y, f):
    """Least-squares amplitude and phase of the f [Hz] component of y."""
    A = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    return math.hypot(c[0], c[1]), math.atan2(c[1], c[0])


@pytest.mark.parametrize("order,fc,f", [(4, 0.1, 0.1), (4, 0.1, 0.05), (2, 0.3, 0.45),
                                        (4, 0.1, 0.3)])
def test_butterworth_measured_gain_matches_its_design_within_1_percent(order, fc, f):
    dt = 0.1
    filt = ButterworthFilter(order, fc, dt, n_channels=2)
    filt.reset([0.0, 0.0])
    t = dt * np.arange(int(400 / dt))
    x = np.column_stack([np.sin(2 * np.pi * f * t), 3.0 * np.sin(2 * np.pi * f * t)])
    y = np.array([filt.step(xk) for xk in x])
    keep = t >= 200.0                                          # transient gone
    gain, _ = _fit_amplitude(t[keep], y[keep, 0], f)
    gain3, _ = _fit_amplitude(t[keep], y[keep, 1], f)
    design = abs(filt.response(f)[0])
    assert gain == pytest.approx(design, rel=0.01)
    assert gain3 / 3.0 == pytest.approx(design, rel=0.01)     # channels are independent
    if f == fc:                                                # -3 dB at the cut-off, as designed
        assert gain == pytest.approx(1 / math.sqrt(2), rel=0.01)
    if f < 0.6 * fc:                                           # far below Nyquist: the analog law
        assert gain == pytest.approx(filt.analog_gain(f), rel=0.01)


def test_stepped_filter_equals_batch_sosfilt():
    filt = ButterworthFilter(4, 0.1, 0.1, 1)
    filt.reset([2.0])
    rng = np.random.default_rng(0)
    x = 2.0 + rng.standard_normal(500)
    y = np.array([filt.step([v])[0] for v in x])
    zi = scipy.signal.sosfilt_zi(filt.sos) * 2.0
    ref, _ = scipy.signal.sosfilt(filt.sos, x, zi=zi)
    assert np.allclose(y, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("order,fc,channels", [(1, 0.2, 1), (4, 0.1, 3), (5, 1.5, 2), (8, 0.05, 3)])
def test_stepped_filter_is_bit_identical_to_sosfilt_sample_by_sample(order, fc, channels):
    # the step is sosfilt's recursion written out: the same numbers, to the last bit
    filt = ButterworthFilter(order, fc, 0.1, channels)
    rng = np.random.default_rng(order)
    y0 = rng.normal(size=channels) * 100.0
    filt.reset(y0)
    zi = scipy.signal.sosfilt_zi(filt.sos)[:, None, :] * y0[None, :, None]
    np.testing.assert_array_equal(filt.zi, zi)
    for x in rng.normal(size=(300, channels)) * rng.lognormal(size=(300, 1)):
        ref, zi = scipy.signal.sosfilt(filt.sos, x.reshape(channels, 1), axis=-1, zi=zi)
        np.testing.assert_array_equal(filt.step(x), ref[:, 0])
    np.testing.assert_array_equal(filt.zi, zi)


def test_filter_step_before_reset_raises():
    with pytest.raises(RuntimeError, match="reset"):
        ButterworthFilter(4, 0.1, 0.1, 3).step([0.0, 0.0, 0.0])


def test_finite_difference_of_a_sinusoid_is_within_its_stated_error():
    A, w, dt = 2.0, 0.3, 0.1
    fd = FiniteDifference(1)
    t = dt * np.arange(2000)
    y = A * np.sin(w * t)
    fd.reset(y[0], A * w)
    est = np.array([fd.step([yk], dt)[0] for yk in y[1:]])
    tt = t[1:]
    err_now = np.abs(est - A * w * np.cos(w * tt))            # against y'(t)
    bound_now = A * w**2 * dt / 2 + A * w**3 * dt**2 / 6
    assert err_now.max() <= bound_now
    assert err_now.max() > 0.5 * bound_now                    # the bound is the right size
    err_mid = np.abs(est - A * w * np.cos(w * (tt - dt / 2)))  # against y'(t - dt/2)
    assert err_mid.max() <= A * w**3 * dt**2 / 24
    # and exactly the discrete law of the docstring
    exact = A * w * np.sinc(w * dt / 2 / np.pi) * np.cos(w * (tt - dt / 2))
    assert np.allclose(est, exact, rtol=0, atol=1e-10)


def _run_sensor(sensor, xs, dt=0.1):
    xdot = np.zeros(12)
    sensor.reset(0.0, xs[0], xdot)
    return [sensor.measure(k * dt, x, xdot) for k, x in enumerate(xs)]


def test_noise_free_sensor_at_rest_reports_the_true_pose():
    x = PLAT.initial_state([3.0, -4.0, 0.5], J=[100.0, 200.0, 300.0], phi=[0.1, 0.2, 0.3])
    s = GPSCompassSensor(PLAT, GPSCompassConfig(position_std=0.0, heading_std=0.0))
    ms = _run_sensor(s, [x] * 50)
    for m in ms:
        assert np.allclose(m.eta, x[0:3], atol=1e-12)
        assert np.allclose(m.eta_dot, 0.0, atol=1e-9) and np.allclose(m.nu, 0.0, atol=1e-9)
        assert np.allclose(m.eta_ddot, 0.0, atol=1e-8)
        assert np.array_equal(m.J, x[6:9]) and np.array_equal(m.phi, x[9:12])   # jets report


def test_noise_through_filter_and_differencing_has_the_predicted_size():
    cfg = GPSCompassConfig(position_std=0.1, heading_std=math.radians(0.2))
    s = GPSCompassSensor(PLAT, cfg, seed=1)
    x = PLAT.initial_state([0.0, 0.0, 0.0])
    ms = _run_sensor(s, [x] * 20000)[200:]
    eta = np.array([m.eta for m in ms])
    vel = np.array([m.eta_dot for m in ms])
    acc = np.array([m.eta_ddot for m in ms])
    # predicted from the filter's impulse response h: std(y) = sigma |h|, and of its differences
    imp = np.zeros(4000)
    imp[0] = 1.0
    h = scipy.signal.sosfilt(s.filter.sos, imp)
    dh = np.diff(h, prepend=0.0) / 0.1
    ddh = np.diff(dh, prepend=0.0) / 0.1
    for ch, sigma in ((0, cfg.position_std), (1, cfg.position_std), (2, cfg.heading_std)):
        assert eta[:, ch].std() == pytest.approx(sigma * np.linalg.norm(h), rel=0.15)
        assert vel[:, ch].std() == pytest.approx(sigma * np.linalg.norm(dh), rel=0.15)
        assert acc[:, ch].std() == pytest.approx(sigma * np.linalg.norm(ddh), rel=0.15)
    # the documented sizes for the defaults: ~6 mm/s and ~4 mm/s^2 for 0.1 m of GPS noise
    assert 0.003 < vel[:, 0].std() < 0.009 and 0.002 < acc[:, 0].std() < 0.006


def test_velocity_of_a_platform_moving_steadily_is_exact_after_the_transient():
    dt = 0.1
    v = np.array([0.2, -0.1, 0.004])                           # inertial velocity
    s = GPSCompassSensor(PLAT, GPSCompassConfig(position_std=0.0, heading_std=0.0))
    xs = []
    for k in range(1500):
        eta = np.array([1.0, 2.0, 3.0]) + v * k * dt           # heading passes through pi
        c, sn = math.cos(eta[2]), math.sin(eta[2])
        nu = [c * v[0] + sn * v[1], -sn * v[0] + c * v[1], v[2]]
        xs.append(PLAT.initial_state(eta, nu))
    ms = _run_sensor(s, xs)
    m = ms[-1]
    assert np.allclose(m.eta_dot, v, atol=1e-9)
    c, sn = math.cos(m.eta[2]), math.sin(m.eta[2])   # nu = R(psi)^T eta_dot, the filtered psi
    assert np.allclose(m.nu, [c * v[0] + sn * v[1], -sn * v[0] + c * v[1], v[2]], atol=1e-9)
    assert np.allclose(m.eta_ddot, 0.0, atol=1e-8)
    # the filter lags a ramp by its group delay at f -> 0
    lag = s.filter.group_delay(0.0)
    assert np.allclose(m.eta, xs[-1][0:3] - v * lag, atol=1e-6)
    # the heading is continuous (no 2 pi jumps) while crossing pi
    psi = np.array([mm.eta[2] for mm in ms])
    assert np.max(np.abs(np.diff(psi))) < 1e-3


def test_same_seed_same_noise_different_seed_different_noise():
    x = PLAT.initial_state([0.0, 0.0, 0.0])

    def series(seed, reseed=None):
        s = GPSCompassSensor(PLAT, seed=seed)
        if reseed is not None:
            s.reseed(reseed)
        return np.array([m.eta for m in _run_sensor(s, [x] * 300)])

    a = series(5)
    assert np.array_equal(a, series(5))
    assert np.array_equal(a, series(0, reseed=5))
    assert not np.allclose(a, series(6))


def test_simulate_seeds_the_sensor():
    def run(seed):
        s = GPSCompassSensor(PLAT, seed=123)
        return simulate("B", "mbpid", sensor=s, t_final=20.0, seed=seed).x

    assert np.array_equal(run(1), run(1))
    assert not np.allclose(run(1), run(2))


def test_sensor_rejects_an_irregular_sample_interval():
    s = GPSCompassSensor(PLAT)
    x = PLAT.initial_state([0.0, 0.0, 0.0])
    s.reset(0.0, x, np.zeros(12))
    s.measure(0.1, x, np.zeros(12))
    m = s.measure(0.1, x, np.zeros(12))                        # same time: the same measurement
    assert m is s.measure(0.1, x, np.zeros(12))
    with pytest.raises(ValueError, match="sampled every 0.1 s"):
        s.measure(0.35, x, np.zeros(12))


@pytest.mark.parametrize("kw,name", [(dict(position_std=-0.1), "position_std"),
                                     (dict(heading_std=1.0), "heading_std"),
                                     (dict(filter_order=0), "filter_order"),
                                     (dict(cutoff_hz=0.0), "cutoff_hz"),
                                     (dict(cutoff_hz=6.0, sample_time=0.1), "cutoff_hz"),
                                     (dict(sample_time=-1.0), "sample_time")])
def test_bad_sensor_settings_raise_value_error_naming_the_field(kw, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        GPSCompassConfig(**kw)


def test_make_sensor_by_name():
    assert isinstance(make_sensor("ideal", PLAT), IdealSensor)
    s = make_sensor("gps", PLAT, cutoff_hz=0.2)
    assert isinstance(s, GPSCompassSensor) and s.config.cutoff_hz == 0.2
    assert available_sensors() == ("ideal", "gps") and default_sensor() == "gps"
    with pytest.raises(ValueError, match="seed"):
        make_sensor("gps", PLAT, seed=3)        # the seed is given once, to simulate()
    with pytest.raises(ValueError, match="sensor"):
        make_sensor("lidar", PLAT)
    with pytest.raises(ValueError, match="cutof"):
        make_sensor("gps", PLAT, cutof=0.2)
