"""The closed loop's faster paths give the numbers of the paths they replace, on random
inputs: buffered CasADi evaluation, the plant's one call per period, the sub-step grid, the
blocked wind speed, the guard's vector test of a measurement, a measurement built from its values,
the sensor's float steps, and (to rounding) the waves' split phase and the phasors by angle
addition against the direct sums."""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest

from model import Platform, VerenikiParams
from model.numeric import NumericFunction
from ocp.guard import PlausibilityEnvelope, _first_bad_entry, check_measurement
from ocp.interface import Measurement
from sim.harmonics import FINE, Phasors, on_grid, phasors
from sim.plant import Plant
from sim.sea import GustyWind, IrregularWaves, SeaConfig
from sim.sensors import ButterworthFilter, FiniteDifference

PLAT = Platform()
RNG = np.random.default_rng(17)


def random_states(n: int) -> np.ndarray:
    scale = [20, 20, 3, 1, 1, 0.05, 2e4, 2e4, 2e4, 6, 6, 6]
    return RNG.normal(size=(n, 12)) * scale


def test_numeric_function_is_bit_identical_to_calling_the_function():
    x = ca.SX.sym("x", 3)
    M = ca.SX.sym("M", 3, 2)
    s = ca.SX.sym("s")
    f = ca.Function("f", [x, M, s], [ca.sin(x) * s + M[:, 0] ** 2, M.T @ ca.exp(x), s * ca.pi])
    fast = NumericFunction(f)
    for _ in range(50):
        args = (RNG.normal(size=3), RNG.normal(size=(3, 2)), float(RNG.normal()))
        ref = [np.asarray(r) for r in f(*args)]
        got = fast(*args)
        assert got[0].shape == (3,) and got[1].shape == (2,) and got[2].shape == (1,)
        for g, r in zip(got, ref, strict=True):
            np.testing.assert_array_equal(np.reshape(g, -1), r.reshape(-1))
    # a column given as (n, 1), results are copies, and the object pickles
    a = fast(RNG.normal(size=(3, 1)), np.ones((3, 2)), 2.0)
    b = fast(np.zeros(3), np.ones((3, 2)), 2.0)
    assert not np.array_equal(a[0], b[0])
    again = pickle.loads(pickle.dumps(fast))
    np.testing.assert_array_equal(again(np.zeros(3), np.ones((3, 2)), 2.0)[0], b[0])


def test_numeric_function_rejects_sparse_functions_and_wrong_arity():
    x = ca.SX.sym("x", 2)
    with pytest.raises(ValueError, match="sparse"):
        NumericFunction(ca.Function("g", [x], [ca.SX(ca.Sparsity.diag(2))]))
    with pytest.raises(ValueError, match="takes 1 inputs"):
        NumericFunction(ca.Function("h", [x], [2 * x]))(np.zeros(2), np.zeros(2))


@pytest.mark.parametrize("control_dt,plant_dt", [(0.1, 0.05), (0.2, 0.05), (0.1, 0.1)])
def test_plant_period_equals_xdot_and_advance(control_dt, plant_dt):
    plant = Plant(PLAT, control_dt, plant_dt)
    for x in random_states(20):
        u = np.concatenate([RNG.uniform(0, 2.5e4, 3), RNG.normal(size=3) * 4])
        W = RNG.normal(size=(15, plant.n_sub)) * 0.5
        W[12:15] *= 1e4
        xdot, x_next = plant.period(x, u, W)
        np.testing.assert_array_equal(xdot, np.asarray(PLAT.ode(x, u, W[:, 0])).reshape(12))
        np.testing.assert_array_equal(x_next, np.asarray(plant.advance_fn(x, u, W)).reshape(12))
        np.testing.assert_array_equal(plant.xdot(x, u, W[:, 0]), xdot)
        np.testing.assert_array_equal(plant.advance(x, u, W), x_next)


def test_substep_grid_rows_are_substep_times():
    plant = Plant(PLAT, 0.3, 0.1)
    starts = 0.3 * np.arange(4001)
    grid = plant.substep_grid(starts)
    for k in RNG.integers(0, len(starts), 300):
        np.testing.assert_array_equal(grid[k], plant.substep_times(0.3 * int(k)))


@pytest.mark.parametrize("kw", [{}, {"wind_spectrum": "harris", "n_wind": 11}, {"frozen": True}])
def test_wind_speed_of_many_periods_equals_one_period_at_a_time(kw):
    wind = GustyWind(SeaConfig(**kw), 0.3)
    wind.reset(np.random.default_rng(3))
    times = RNG.uniform(0, 5000, (257, 3))
    blocked = wind.speed_periods(times)
    for row, ref in zip(times, blocked, strict=True):
        np.testing.assert_array_equal(wind.speed(row), ref)


def _measurement(v: np.ndarray, t: float = 1.0) -> Measurement:
    return Measurement(t, v[0:3], v[3:6], v[6:9], v[9:12], v[12:15], v[15:18])


def test_guard_vector_test_decides_as_the_entry_wise_search():
    params = VerenikiParams()
    limits = PlausibilityEnvelope().limits(params.J_max)
    scale = np.array([300, 300, 3, 2, 2, 0.2, 2, 2, 0.2, 2, 2, 0.4, 2e4, 2e4, 2e4, 3, 3, 3])
    specials = [np.nan, np.inf, -np.inf, 1e4, -1e4, 0.0, -0.0, 5.0, -5.0, 2.5e4, 1e300]
    for _ in range(3000):
        v = RNG.normal(size=18) * scale * RNG.choice([0.1, 1.0, 3.0])
        for i in RNG.integers(0, 18, RNG.integers(0, 3)):
            v[i] = RNG.choice(specials)
        m = _measurement(v, float(RNG.choice([1.0, 1.0, 1.0, np.nan, np.inf])))
        got = check_measurement(m, params.J_max, [5.0, -3.0, 0.0])
        entry = _first_bad_entry(m, limits)
        if entry is not None:
            assert got == entry
        else:                   # only the distance from the target can still reject it
            assert got is None or "from the target" in got[1]


@pytest.mark.parametrize("kw", [{}, {"n_waves": 7, "hs": 0.2, "tp": 2.5}, {"spectrum": "pm"}])
def test_split_wave_kinematics_equal_the_direct_phase_sums(kw):
    # cos(A - B) = cos A cos B + sin A sin B: the same sums as the harmonics at their full phase
    waves = IrregularWaves(SeaConfig(**kw), float(RNG.uniform(-3, 3)), VerenikiParams())
    waves.reset(np.random.default_rng(int(RNG.integers(1 << 30))))
    for n_t in (1, 2, 5, 1500):                        # 1500: more than one chunk of times
        t = np.sort(RNG.uniform(0.0, 600.0, n_t))
        xy = RNG.normal(size=(3, 2)) * 30.0
        theta = waves._phase(t, xy).transpose(0, 2, 1)            # (P, n_t, N), one phase each
        v_ref, a_ref = np.cos(theta) @ waves._av, -(np.sin(theta) @ waves._aa)
        v, a = waves.kinematics(t, xy)
        # the phase reaches ~4000 rad at 600 s: both sides round it to ~5e-13 rad
        np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-11 * np.abs(waves._av).sum())
        np.testing.assert_allclose(a, a_ref, rtol=0, atol=1e-11 * np.abs(waves._aa).sum())
        # a planned period's time factors give the very numbers of the call without them
        factors = waves.time_factors_periods(np.stack([t, t]))[1].T
        for got, ref in zip(waves.kinematics(t, xy, factors), (v, a), strict=True):
            np.testing.assert_array_equal(got, ref)
    assert not np.allclose(v, waves.kinematics(t + 0.3, xy)[0])   # the check can fail


def test_phasors_by_angle_addition_equal_the_direct_ones_on_the_loops_grid():
    omega, eps = RNG.uniform(0.3, 7.0, 60), RNG.uniform(0.0, 2 * np.pi, 60)
    for control_dt, plant_dt, start, n in ((0.1, 0.05, 0, 512), (0.2, 0.05, 3000, 100),
                                           (0.1, 0.1, 5000, 64), (1.0, 0.05, 80, 300)):
        times = Plant(PLAT, control_dt, plant_dt).substep_grid(control_dt * np.arange(start,
                                                                                      start + n))
        assert on_grid(times)
        c, s = phasors(omega, eps, times)
        A = omega[None, None, :] * times[:, :, None] + eps[None, None, :]
        # the direct phase rounds to ~ulp(omega t) (1e-12 rad at 600 s), the additions to ~ulp(1)
        np.testing.assert_allclose(c, np.cos(A), rtol=0, atol=5e-12 * max(1.0, times.max() / 600))
        np.testing.assert_allclose(s, np.sin(A), rtol=0, atol=5e-12 * max(1.0, times.max() / 600))
        assert not np.array_equal(c, np.cos(A))                 # the angles were added
        # a row at a time (as a planned sea takes them): the very numbers of the whole block
        rows = Phasors(omega, eps, times)
        for i in (0, 1, FINE - 1, FINE, n - 1):
            c_i, s_i = rows.row(i)
            np.testing.assert_array_equal(c_i, c[i])
            np.testing.assert_array_equal(s_i, s[i])
            np.testing.assert_array_equal(rows.cos_row(i), c[i])
    # irregular or too few periods: the direct numbers, bit for bit
    jittered = times + RNG.uniform(0.0, 1e-6, times.shape)
    short = times[:2 * FINE - 1]
    for t in (jittered, short):
        assert not on_grid(t)
        A = omega[None, None, :] * t[:, :, None] + eps[None, None, :]
        c, s = phasors(omega, eps, t)
        np.testing.assert_array_equal(c, np.cos(A))
        np.testing.assert_array_equal(s, np.sin(A))
        np.testing.assert_array_equal(Phasors(omega, eps, t).row(3)[1], s[3])


def test_measurement_from_values_is_the_measurement_of_its_entries():
    for _ in range(20):
        v, t = RNG.normal(size=18) * 10.0, float(RNG.uniform(0, 600))
        fast, ref = Measurement.from_values(t, v.tolist()), _measurement(v, t)
        assert fast.t == ref.t
        for name in ("eta", "nu", "eta_dot", "eta_ddot", "J", "phi"):
            got = getattr(fast, name)
            np.testing.assert_array_equal(got, getattr(ref, name))
            assert got.shape == (3,) and not got.flags.writeable
        np.testing.assert_array_equal(fast.stacked(), ref.stacked())
        np.testing.assert_array_equal(fast.x, ref.x)
        assert fast.finite and ref.finite
    v[7] = np.nan                                       # eta_dot[1]: the one array sees it
    assert not Measurement.from_values(0.0, v).finite and not _measurement(v).finite
    with pytest.raises(ValueError, match="18 entries"):
        Measurement.from_values(0.0, np.zeros(17))


def test_float_steps_of_the_filter_and_differences_equal_their_array_steps():
    fast, ref = (ButterworthFilter(4, 0.1, 0.1, 3) for _ in range(2))
    d_fast, d_ref = FiniteDifference(3), FiniteDifference(3)
    y0 = RNG.normal(size=3)
    for f in (fast, ref):
        f.reset(y0)
    d_fast.reset(y0, [0.1, 0.2, 0.3])
    d_ref.reset(y0, [0.1, 0.2, 0.3])
    for _ in range(300):
        x = RNG.normal(size=3)
        y = ref.step(x)
        np.testing.assert_array_equal(fast.step_values(x.tolist()), y)
        np.testing.assert_array_equal(d_fast.step_values(y.tolist(), 0.1), d_ref.step(y, 0.1))
        np.testing.assert_array_equal(d_fast.values, d_ref.value)
