"""The realistic sea: statistics against the spectra, bounds, seeds, Morison in closed
form, the wind load, closed-loop pushes, validation and the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from model import Platform, VerenikiParams
from model.wind import WindageParams, WindLoad
from sim import simulate
from sim.cli import main
from sim.environment import (
    CURRENT_MAX,
    WIND_MAX,
    CalmWater,
    ConstantCurrent,
    SeaConfig,
    SeaEnvironment,
    available_environments,
    default_environment,
    make_environment,
)
from sim.metrics import inside_target
from sim.sensors import GPSCompassSensor, IdealSensor
from sim.spectra import harris_wind_spectrum, jonswap_spectrum, norsok_wind_spectrum
from sim.tasks import TASKS

P = VerenikiParams()


def sea(**kw) -> SeaEnvironment:
    kw.setdefault("direction", 0.0)
    return SeaEnvironment(SeaConfig(**kw))


# --- waves -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kw", [dict(hs=0.5, tp=3.4, spectrum="jonswap"),
                                dict(hs=0.3, tp=2.8, spectrum="pm"),
                                dict(hs=1.2, tp=5.0, spectrum="jonswap", gamma=2.0)])
def test_wave_record_has_the_spectrum_significant_height(kw):
    env = sea(**kw)
    env.reset(11)
    t = np.arange(0.0, 3 * 3600.0, 0.25)                       # three hours
    zeta = env.waves.elevation(t, [[3.0, -7.0]])[0]
    hs_record = 4.0 * np.std(zeta)
    assert abs(hs_record - kw["hs"]) <= 0.05 * kw["hs"], (hs_record, kw)


def test_jonswap_shape_peaks_at_tp_and_has_the_dnv_normalisation():
    w = np.linspace(0.2, 8.0, 20001)
    for gamma in (1.0, 3.3):
        S = jonswap_spectrum(w, 1.0, 6.0, gamma)
        assert abs(w[np.argmax(S)] - 2 * math.pi / 6.0) < 2e-3
        m0 = integrate.trapezoid(S, w)
        assert abs(4 * math.sqrt(m0) - 1.0) < 0.03             # A_gamma is accurate to ~ 1-3 %


def test_wave_kinematics_differ_between_cylinders_and_acceleration_is_in_phase_with_dv_dt():
    x = Platform().initial_state([5.0, -3.0, 0.3])
    env = sea(hs=0.5, tp=3.4, current_speed=0.0, wind_speed=0.0, frozen=True)
    env.reset(2)
    W = env.sample(np.arange(0.0, 60.0, 0.1), x)
    assert np.max(np.abs(W[1:6:2])) < 1e-12                     # long-crested along x
    vx = W[0:6:2]                                               # (3, n)
    assert np.min([np.max(np.abs(vx[i] - vx[j])) for i, j in ((0, 1), (0, 2), (1, 2))]) > 0.01
    # one harmonic: d/dt of the drag-weighted velocity is the inertia-weighted acceleration
    # times the ratio of the two draft averages (same sign and phase)
    env = sea(hs=0.5, tp=3.4, current_speed=0.0, wind_speed=0.0, frozen=True, n_waves=1)
    env.reset(2)
    dt = 0.001
    W = env.sample(np.arange(0.0, 20.0, dt), x)
    fv, fa = env.waves.depth_factors(env.waves.k)
    dv = (W[0:6:2, 2:] - W[0:6:2, :-2]) / (2 * dt)
    ax = W[6:12:2, 1:-1] * fv[0] / fa[0]
    assert np.max(np.abs(dv - ax)) < 1e-5 * np.max(np.abs(ax))


def test_depth_average_matches_quadrature_of_the_draft():
    env = sea()
    d1 = P.H_uc - P.h
    d = d1 + P.H_lc
    def radius(z):                                             # depth z below the surface
        return P.R_uc if z < d1 else P.R_lc

    for k in (0.05, 0.4, 2.0):
        num_v = integrate.quad(lambda z, k=k: radius(z) * math.exp(-k * z), 0, d, points=[d1])[0]
        num_a = integrate.quad(lambda z, k=k: radius(z) ** 2 * math.exp(-k * z), 0, d,
                               points=[d1])[0]
        fv, fa = env.waves.depth_factors(np.array([k]))
        assert fv[0] == pytest.approx(num_v / (P.R_uc * d1 + P.R_lc * P.H_lc), rel=1e-9)
        assert fa[0] == pytest.approx(num_a / (P.R_uc**2 * d1 + P.R_lc**2 * P.H_lc), rel=1e-9)


# --- wind ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,spectrum", [("norsok", norsok_wind_spectrum),
                                           ("harris", harris_wind_spectrum)])
def test_wind_mean_and_gust_variance_match_the_spectrum(name, spectrum):
    U = 5.0
    env = sea(wind_speed=U, wind_spectrum=name)
    env.reset(5)
    t = np.arange(0.0, 20 * 3600.0, 1.0)                       # 20 hours
    V = env.wind_speed(t)
    assert V.max() < WIND_MAX                                   # no clipping in this record
    lo, hi = env.config.wind_band_hz
    expected = integrate.quad(lambda f: spectrum(f, U), lo, hi, limit=500, points=[1e-3, 1e-2])[0]
    assert abs(V.mean() - U) < 0.01 * U
    assert V.var() == pytest.approx(expected, rel=0.05)


def test_norsok_spectrum_formula():
    # S(0) = 320 (U/10)^2 (z/10)^0.45 and S halves where x^n ... checked at one known point
    U, z, f = 10.0, 10.0, 0.01
    x = 172 * f
    expected = 320.0 / (1 + x**0.468) ** (5 / (3 * 0.468))
    assert norsok_wind_spectrum(f, U, z) == pytest.approx(expected, rel=1e-12)
    assert norsok_wind_spectrum(0.0, 8.0, 20.0) == pytest.approx(320 * 0.64 * 2**0.45)


def test_wind_load_closed_form_along_and_across_the_platform():
    wd = WindageParams()
    wl = WindLoad(P, wd)
    V = 7.0
    q = 0.5 * wd.rho_air * V**2
    cyl = 3 * wd.C_d_cylinder * 2 * P.R_uc * P.h
    # wind towards +x at heading 0: the deck's width across it is 2 d_BD, no moment
    X, Y, N = wl(0.0, [0, 0, 0], V, 0.0)
    assert X == pytest.approx(q * (cyl + wd.C_d_deck * wd.deck_height * 2 * P.d_BD), rel=1e-9)
    assert abs(Y) < 1e-9 and abs(N) < 1e-6
    # towards +y: width d_AG + d_DG, centred (d_AG - d_DG)/2 ahead of G -> moment
    X, Y, N = wl(0.0, [0, 0, 0], V, math.pi / 2)
    F_deck = q * wd.C_d_deck * wd.deck_height * (P.d_AG + P.d_DG)
    assert Y == pytest.approx(q * cyl + F_deck, rel=1e-9)
    assert N == pytest.approx(F_deck * (P.d_AG - P.d_DG) / 2, rel=1e-9)
    # the same wind seen from a platform turned by psi: the wrench turns with it
    psi = 0.7
    tau_b = wl(psi, [0, 0, 0], V, 0.0 + psi)
    assert np.allclose(tau_b, wl(0.0, [0, 0, 0], V, 0.0), rtol=1e-9, atol=1e-9)
    # relative wind: moving with the wind lowers the force
    assert wl(0.0, [0.5, 0, 0], V, 0.0)[0] < wl(0.0, [0, 0, 0], V, 0.0)[0]


# --- current ---------------------------------------------------------------------------------
def test_current_and_wind_never_exceed_their_bounds():
    env = sea(current_speed=0.5, current_std=0.2, current_time_constant=60.0,
              wind_speed=7.5, hs=0.0)
    env.reset(9)
    t = np.arange(0.0, 4 * 3600.0, 0.5)
    Vc = env.current_speed(t)
    Vw = env.wind_speed(t)
    assert Vc.min() >= 0.0 and Vc.max() <= CURRENT_MAX
    assert Vw.min() >= 0.0 and Vw.max() <= WIND_MAX
    # the bounds are active (without the clamp these processes would cross them)
    assert np.isclose(Vc.max(), CURRENT_MAX) and np.isclose(Vw.max(), WIND_MAX)
    W = env.sample(t[:2000], np.zeros(12))
    assert np.all(np.hypot(W[0], W[1]) <= CURRENT_MAX + 1e-12)


def test_current_max_raises_the_paper_bound_and_holds_the_process():
    with pytest.raises(ValueError, match="current_speed"):
        SeaConfig(current_speed=0.6)                    # the paper's 1 kn stays the default bound
    with pytest.raises(ValueError, match="current_max"):
        SeaConfig(current_max=1.01)
    env = sea(current_speed=0.9, current_std=0.3, current_max=1.0, current_time_constant=60.0,
              wind_speed=0.0, hs=0.0)
    env.reset(3)
    Vc = env.current_speed(np.arange(0.0, 4 * 3600.0, 1.0))
    assert Vc.max() <= 1.0 and np.isclose(Vc.max(), 1.0) and Vc.mean() > CURRENT_MAX


def test_current_gauss_markov_statistics():
    env = sea(current_speed=0.25, current_std=0.04, current_time_constant=200.0, hs=0.0)
    env.reset(4)
    t = np.arange(0.0, 200 * 3600.0, 10.0)
    Vc = env.current_speed(t)
    assert Vc.mean() == pytest.approx(0.25, abs=0.004)
    assert Vc.std() == pytest.approx(0.04, rel=0.1)
    # lag-one correlation over 200 s is exp(-1)
    k = 20
    r = np.corrcoef(Vc[:-k], Vc[k:])[0, 1]
    assert r == pytest.approx(math.exp(-1), abs=0.05)


def test_same_seed_identical_different_seeds_differ_and_query_pattern_does_not_matter():
    x = Platform().initial_state([1.0, 2.0, 0.2])
    t = np.arange(0.0, 3000.0, 0.5)

    def series(seed, pieces=1):
        env = SeaEnvironment(SeaConfig(current_direction_std=0.1), task="A")
        env.reset(seed)
        return np.concatenate([env.sample(c, x) for c in np.array_split(t, pieces)], axis=1)

    a = series(3)
    assert np.array_equal(a, series(3))
    # asked in 97 pieces: the same draws; only BLAS round-off of the sums may differ
    assert np.allclose(a, series(3, pieces=97), rtol=1e-12, atol=1e-9)
    b = series(4)
    for rows in (slice(0, 2), slice(6, 8), slice(12, 15)):   # current, waves, wind each differ
        assert not np.allclose(a[rows], b[rows])


@pytest.mark.parametrize("config", [
    {}, {"current_direction_std": 0.2, "current_dt": 0.7, "wind_spectrum": "harris"},
    {"frozen": True}, {"wind_speed": 0.0, "hs": 0.0}, {"n_wind": 7, "n_waves": 3}])
@pytest.mark.parametrize("regular", [True, False])
def test_planned_sea_gives_the_numbers_of_one_period_at_a_time(config, regular):
    # plan() computes the time-only parts per block: on the loop's regular grid the waves' and
    # gusts' phasors by angle addition (equal to rounding), on other times the very bits
    rng = np.random.default_rng(len(config))
    n_sub = int(rng.integers(1, 5))
    dt = float(rng.uniform(0.05, 0.5))
    starts = dt * np.arange(1300)                      # crosses two block boundaries
    if not regular:
        starts = starts + rng.uniform(0.0, 1e-3, starts.size)
    grid = starts[:, None] + float(rng.uniform(0.01, dt / n_sub)) * np.arange(n_sub)
    states = rng.normal(size=(len(starts), 12)) * [5, 5, 1, 0.5, 0.5, 0.05, 1e4, 1e4, 1e4, 1, 1, 1]
    planned, plain = (SeaEnvironment(SeaConfig(**config), task="B") for _ in range(2))
    for env in (planned, plain):
        env.reset(11)
    planned.plan(grid)

    order = rng.permutation(len(starts))[:60].tolist() + list(range(len(starts)))
    got = np.array([planned.sample(grid[k], states[k]) for k in order])
    ref = np.array([plain.sample(grid[k], states[k]) for k in order])
    if regular:     # per row of w, relative to its size over the run (m/s, m/s^2, N)
        scale = np.maximum(np.abs(ref).max(axis=(0, 2)), 1e-3)[None, :, None]
        assert (np.abs(got - ref) <= 1e-12 * scale).all()
        assert not np.array_equal(got, ref) or config.get("hs") == 0.0   # angles were added
    else:
        np.testing.assert_array_equal(got, ref)
    # times that were not announced are computed as without a plan
    off = grid[3] + 1e-3
    np.testing.assert_array_equal(planned.sample(off, states[3]), plain.sample(off, states[3]))
    planned.reset(11)                                  # a reset forgets the plan
    np.testing.assert_array_equal(planned.sample(grid[5], states[5]),
                                  plain.sample(grid[5], states[5]))


def test_plan_takes_rows_of_sub_step_times():
    with pytest.raises(ValueError, match="times has shape"):
        sea().plan(np.arange(5.0))


@pytest.mark.parametrize("V", [0.45, 1.0])          # 1.0: the current_max a capability study uses
def test_current_only_morison_at_rest_is_the_closed_form_drag_per_cylinder(V):
    beta, psi = 0.7, -0.4
    env = sea(current_speed=V, current_max=max(V, CURRENT_MAX), hs=0.0, wind_speed=0.0,
              frozen=True, direction=beta)
    env.reset(0)
    plat = Platform(P)
    x = plat.initial_state([3.0, -2.0, psi])
    W = env.sample(np.array([0.0]), x)[:, 0]
    Rt = np.array([[math.cos(psi), math.sin(psi)], [-math.sin(psi), math.cos(psi)]])
    vb = np.column_stack([Rt @ W[2 * i:2 * i + 2] for i in range(3)])
    tau, f = (np.asarray(v) for v in plat.morison(np.zeros(3), vb, np.zeros((2, 3))))
    # closed form, from the paper's eq. (2) with the platform at rest
    C = P.C_d * P.rho * (P.R_uc * (P.H_uc - P.h) + P.R_lc * P.H_lc)
    v_b = V * (Rt @ [math.cos(beta), math.sin(beta)])
    expected = C * V * v_b
    for i in range(3):
        assert np.allclose(f[:, i], expected, rtol=1e-9)
    assert np.allclose(tau.ravel(), [3 * expected[0], 3 * expected[1], 0.0], rtol=1e-9, atol=1e-6)


# --- closed loop -----------------------------------------------------------------------------
class IdleJets:
    """Uncontrolled platform: jets idle at J_min, pointing along +y of {B} at 0 deg."""

    name = "idle"
    dt = 0.1

    def reset(self, t0, measurement):
        pass

    def step(self, t, measurement):
        return np.array([P.J_min] * 3 + [0.0] * 3), {"status": "ok"}


@pytest.mark.parametrize("direction", [math.pi, 2.0])
def test_frozen_current_and_wind_push_an_uncontrolled_platform_downstream(direction):
    env = sea(frozen=True, hs=0.0, direction=direction)
    r = simulate("B", IdleJets(), environment=env, t_final=200.0, seed=0)
    d = r.x[-1, 0:2] - r.x[0, 0:2]
    e = np.array([math.cos(direction), math.sin(direction)])
    along = d @ e
    across = d @ np.array([-e[1], e[0]])
    assert along > 5.0, along                                  # measured 91 m and 95 m
    # within 5 deg of the push (the wind's yaw moment turns the platform a little, and the drag
    # of a turning platform is not exactly along the flow): measured 0.6 deg and 3.5 deg
    assert abs(math.atan2(across, along)) < math.radians(5.0), (along, across)
    # and it keeps drifting: the speed along the push is positive at the end (measured 0.64 m/s)
    assert (r.xdot[-1, 0:2] @ e) > 0.01


def test_mbpid_keeps_the_platform_in_the_target_circle_in_task_b_with_the_sea():
    task = TASKS["B"]
    r = simulate("B", "mbpid", environment=SeaEnvironment(task="B"),
                 sensor=GPSCompassSensor(Platform()), seed=0)
    # the task's target circle and heading tolerance; measured at most 3.6 m and 5.1 deg
    inside = inside_target(r.x, task.eta_target, task.target_radius, task.heading_tolerance)
    assert inside.all(), float(np.hypot(r.x[:, 0], r.x[:, 1]).max())
    assert r.config["environment"]["kind"] == "sea" and r.config["sensor"]["kind"] == "gps"


def test_calm_and_constant_current_still_work():
    assert np.array_equal(CalmWater().sample(np.arange(3), np.zeros(12)), np.zeros((15, 3)))
    W = ConstantCurrent(0.3, math.pi / 2).sample(np.arange(2), np.zeros(12))
    assert np.allclose(W[1:6:2], 0.3) and np.allclose(W[0:6:2], 0.0, atol=1e-15)
    assert np.allclose(W[6:], 0.0)
    env = make_environment("sea", task="A", hs=0.2)
    assert env.directions["waves"] == TASKS["A"].disturbance_direction
    assert isinstance(make_environment("calm"), CalmWater)


# --- validation and the CLI ------------------------------------------------------------------
@pytest.mark.parametrize("kw,name", [
    (dict(hs=-0.1), "hs"), (dict(tp=0.0), "tp"), (dict(tp=-3.0), "tp"),
    (dict(hs=0.5, tp=1.0), "tp"),                                    # breaking sea
    (dict(current_speed=-0.1), "current_speed"), (dict(current_speed=0.6), "current_speed"),
    (dict(wind_speed=-1.0), "wind_speed"), (dict(wind_speed=8.0), "wind_speed"),
    (dict(current_std=-0.01), "current_std"), (dict(gamma=0.5), "gamma"),
    (dict(n_waves=0), "n_waves"), (dict(wave_band=(1.2, 3.0)), "wave_band"),
    (dict(spectrum="bretschneider"), "spectrum"), (dict(direction=float("nan")), "direction"),
])
def test_bad_sea_settings_raise_value_error_naming_the_parameter(kw, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        SeaConfig(**kw)


def test_other_bad_inputs():
    with pytest.raises(ValueError, match="current"):
        ConstantCurrent(0.6, 0.0)
    with pytest.raises(ValueError, match="deck_height"):
        WindageParams(deck_height=-1.0)
    with pytest.raises(ValueError, match="direction"):
        SeaEnvironment(SeaConfig())                                  # no direction, no task
    with pytest.raises(ValueError, match="seed"):
        sea().reset(-1)
    with pytest.raises(ValueError, match="environment"):
        make_environment("storm")


@pytest.mark.parametrize("argv,word", [
    (["disturbances", "--hs", "-1"], "hs"),
    (["disturbances", "--tp", "0"], "tp"),
    (["disturbances", "--wind", "9"], "--wind"),
    (["run", "--current", "0.6", "--t-final", "1"], "current"),
    (["run", "--calm", "--hs", "0.3", "--t-final", "1"], "--hs"),
    (["run", "--sensor", "radar", "--t-final", "1"], "sensor"),
    (["disturbances", "--calm"], "--calm"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, word, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vereniki: error:") and word in err


def test_cli_disturbances_writes_the_figure(tmp_path, capsys):
    assert main(["disturbances", "--task", "B", "--seed", "1", "--duration", "60",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "wind" in out and "60 kN" in out
    assert (tmp_path / "disturbances_taskB_seed1.png").stat().st_size > 10_000
    assert (tmp_path / "disturbances_taskB_seed1.json").exists()


def test_ideal_sensor_still_default_of_simulate():
    r = simulate("B", "mbpid", t_final=1.0)
    assert r.config["environment"]["kind"] == "calm" and r.config["sensor"]["kind"] == "ideal"
    assert isinstance(IdealSensor(Platform()).measure(0.0, np.zeros(12), np.zeros(12)).eta,
                      np.ndarray)


def test_environment_factory_knows_its_kinds_and_takes_no_seed():
    assert set(available_environments()) == {"calm", "current", "sea"}
    assert default_environment() == "sea"
    assert isinstance(make_environment("sea", TASKS["A"]), SeaEnvironment)
    cur = make_environment("current", TASKS["A"], speed=0.3)
    assert cur.speed == 0.3 and cur.direction == TASKS["A"].disturbance_direction
    with pytest.raises(ValueError, match="seed"):
        make_environment("sea", TASKS["A"], seed=1)      # the seed goes to simulate() only
    with pytest.raises(ValueError, match="environment"):
        make_environment("storm")
