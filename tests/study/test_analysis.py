"""The notebooks' back-ends in sim.study (notebook_plan, compare, jets, sweep, sentences, tables,
plots): what the notebooks compute, on crafted trajectories with known answers and on short
closed loops; the generated sentences follow the numbers both ways."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

from model import Platform
from ocp.registry import color, label
from sim import simulate
from sim.environment import make_environment
from sim.sensors import make_sensor
from sim.study import jet_demand as jets
from sim.study import run_figures, tables
from sim.study.notebooks import controller_runs as compare
from sim.study.notebooks import plan, sentences, sweep
from sim.study.notebooks import plots as nbp

PARAMS = {"J_min": 10.0, "J_max": 20e3, "phi_rate_max": 0.84, "tau_phi": 1.0}


def fake_result(n=101, T=10.0, J=1000.0, phi=0.0, phi_des=0.0, J_des=None, name="fake",
                metrics=None, dt=None):
    t = np.linspace(0.0, T, n)
    x = np.zeros((n, 12))
    u = np.zeros((n, 6))
    xdot = np.zeros((n, 12))
    x[:, 6:9] = J
    x[:, 9:12] = phi
    u[:, 0:3] = J if J_des is None else J_des
    u[:, 3:6] = phi_des
    cfg = {"params": dict(PARAMS), "controller": name, "control_dt_s": dt or T / (n - 1),
           "task": {"name": "A"}}
    return SimpleNamespace(t=t, x=x, u=u, xdot=xdot, config=cfg, metrics=metrics or {},
                           solve_time_s=np.full(n, 1e-3))


# --- quick mode and plan -------------------------------------------------------------------

@pytest.mark.parametrize(("value", "quick"), [("", False), ("0", False), ("no", False),
                                              ("1", True), ("TRUE", True), (" yes ", True)])
def test_quick_mode_reads_the_variable(value, quick):
    assert plan.quick_mode({plan.QUICK_ENV: value}) is quick
    assert plan.quick_mode({}) is False


def test_quick_mode_rejects_other_values():
    with pytest.raises(ValueError, match="VERENIKI_QUICK='maybe'"):
        plan.quick_mode({plan.QUICK_ENV: "maybe"})


def test_quick_plan_is_shorter_than_the_full_plan(monkeypatch):
    full, quick = plan.notebook_plan(False), plan.notebook_plan(True)
    assert full.duration(full.compare_t_final) == 600.0          # the task's T
    assert full.mass_increases == (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)  # the paper's sweep
    assert quick.duration(quick.compare_t_final) < full.duration(full.compare_t_final)
    assert quick.duration(quick.sweep_t_final) < full.duration(full.sweep_t_final)
    assert len(quick.mass_increases) < len(full.mass_increases)
    assert quick.seed_sweep_seeds < full.seed_sweep_seeds
    assert "QUICK" in quick.describe() and "QUICK" not in full.describe()
    monkeypatch.setenv(plan.QUICK_ENV, "1")
    assert plan.notebook_plan().quick is True
    monkeypatch.setenv(plan.QUICK_ENV, "0")
    assert plan.notebook_plan().quick is False


# --- jet demand and parasitic thrust on crafted trajectories --------------------------------

def test_parasitic_thrust_is_the_component_normal_to_the_commanded_direction():
    J = 1000.0
    r = fake_result(J=J, phi=0.0, phi_des=math.pi / 2)
    d = jets.jet_demand(r)
    np.testing.assert_allclose(d.parasitic, J, rtol=1e-12)
    np.testing.assert_allclose(d.along, 0.0, atol=1e-9)
    r = fake_result(J=J, phi=0.0, phi_des=math.pi / 6)
    d = jets.jet_demand(r)
    np.testing.assert_allclose(d.parasitic, J * 0.5, rtol=1e-12)
    np.testing.assert_allclose(d.along, J * math.cos(math.pi / 6), rtol=1e-12)
    r = fake_result(J=J, phi=1.0, phi_des=1.0)
    assert np.all(jets.jet_demand(r).parasitic == 0.0)
    # a constant parasitic thrust P on three jets over T: impulse 3 P T, share P/J
    s = jets.jet_summary(fake_result(J=J, phi=0.0, phi_des=math.pi / 6, T=10.0))
    assert s["parasitic_impulse_Ns"] == pytest.approx(3 * 500.0 * 10.0, rel=1e-12)
    assert s["parasitic_share_pct"] == pytest.approx(50.0, rel=1e-12)
    assert s["parasitic_mean_N"] == pytest.approx(1500.0, rel=1e-12)


def test_rate_demand_takes_the_shortest_way_and_is_compared_with_the_bound():
    # 3.0 rad to -3.0 rad is 2 pi - 6 = 0.283 rad the short way (positive)
    r = fake_result(phi=3.0, phi_des=-3.0)
    d = jets.jet_demand(r)
    np.testing.assert_allclose(d.rate_demand, 2 * math.pi - 6.0, rtol=1e-12)
    np.testing.assert_allclose(np.abs(d.angle_command - d.angle_actual), 2 * math.pi - 6.0,
                               rtol=1e-12)
    assert jets.jet_summary(r)["rate_over_bound_pct"] == 0.0
    r = fake_result(phi=0.0, phi_des=-1.0)           # asks for 1 rad/s through the 1 s lag
    s = jets.jet_summary(r)
    assert s["rate_over_bound_pct"] == 100.0
    assert s["peak_rate_demand_rad_s"] == pytest.approx(1.0)
    r = fake_result(phi=0.0, phi_des=0.84)           # exactly on the bound is not beyond it
    assert jets.jet_summary(r)["rate_over_bound_pct"] == 0.0


def test_thrust_over_bound_share_and_excess():
    n = 100
    J_des = np.full((n, 3), 5e3)
    J_des[:25, 1] = 30e3                              # jet B asks 10 kN too much for 25 steps
    r = fake_result(n=n, T=9.9, J_des=J_des)          # 0.1 s steps
    s = jets.jet_summary(r)
    assert s["thrust_over_bound_pct"] == pytest.approx(25.0)
    assert s["thrust_over_bound_pct_per_jet"] == pytest.approx([0.0, 25.0, 0.0])
    assert s["peak_thrust_command_N"] == 30e3
    # trapezoid over samples 0..24 at 10 kN, ramp to 0 at sample 25: 24.5 intervals of 0.1 s
    assert s["thrust_excess_impulse_Ns"] == pytest.approx(10e3 * 0.1 * 24.5, rel=1e-12)
    J_des[:, :] = 20e3                                # on the bound is not beyond it
    assert jets.jet_summary(fake_result(n=n, J_des=J_des))["thrust_over_bound_pct"] == 0.0


# --- tables and sentences --------------------------------------------------------------------

def metrics(E, G, PI, inside=True, t_in=100.0, final=1.0):
    return {"E_J": E, "G": G, "PI": PI, "d_max_m": 28.0, "time_to_target_s": t_in if inside else None,
            "in_target_at_end": inside, "final_error_m": final, "solve_time_median_ms": 1.0,
            "solve_time_max_ms": 2.0, "controller_failures": 0}


def crafted_comparison(Ea, Eb, Ga, Gb, t_final=600.0, **kw):
    a = fake_result(name="lmpc", metrics=metrics(Ea, Ga, Ea * Ga), **kw)
    b = fake_result(name="nmpc", metrics=metrics(Eb, Gb, Eb * Gb, inside=False, final=7.5))
    comp = compare.Comparison(task="A", seed=3, t_final=t_final, environment={"kind": "sea"})
    comp.results = {"lmpc": a, "nmpc": b}
    return comp


def test_conclusions_name_the_winner_from_the_numbers_both_ways():
    s = sentences.comparison_conclusions(crafted_comparison(60e6, 50e6, 2000.0, 1000.0))
    text = " ".join(s)
    assert "NMPC uses 16.7 % less energy than MPC (Laguerre)" in text
    assert "NMPC is the more accurate: G = 1000 m s against 2000 m s" in text
    assert "NMPC has the better (lower) PI" in text
    assert "NMPC does not end inside the target (final error 7.50 m)" in text
    assert "MPC (Laguerre) ends inside the target" in text
    assert "quick mode" not in text
    s = sentences.comparison_conclusions(crafted_comparison(40e6, 50e6, 900.0, 1000.0))
    text = " ".join(s)
    assert "MPC (Laguerre) uses 20.0 % less energy than NMPC" in text
    assert "MPC (Laguerre) is the more accurate" in text
    assert "MPC (Laguerre) has the better (lower) PI" in text


def test_conclusions_report_bounds_and_short_runs():
    comp = crafted_comparison(60e6, 50e6, 2000.0, 1000.0, t_final=60.0, J_des=30e3,
                              phi=0.0, phi_des=2.0)
    text = " ".join(sentences.comparison_conclusions(comp))
    assert "last 60 s instead of 600 s (quick mode)" in text
    assert "MPC (Laguerre) commands more than 20 kN in 100.0 % of its steps (peak 30.0 kN" in text
    assert "asks for angle rates above 0.84 rad/s in 100.0 % of its steps (peak 2.00 rad/s)" in text
    assert "NMPC never commands more than 20 kN" in text
    assert "never asks for an angle rate above 0.84 rad/s" in text


def test_conclusions_say_when_a_controller_did_not_run():
    comp = compare.Comparison(task="B", seed=0, t_final=600.0, environment={})
    comp.results = {"lmpc": fake_result(name="lmpc", metrics=metrics(1, 1, 1))}
    comp.unavailable = {"nmpc": "not registered here"}
    s = sentences.comparison_conclusions(comp)
    assert s == ["NMPC did not run: not registered here."]


def test_metrics_table_has_one_row_per_run():
    table = compare.metrics_table(crafted_comparison(60e6, 50e6, 2000.0, 1000.0))
    lines = table.splitlines()
    assert len(lines) == 4 and lines[2].startswith("| MPC (Laguerre) | 60.00 |")
    assert all(line.count("|") == lines[0].count("|") for line in lines)


def test_one_markdown_table_and_number_formats():
    t = tables.markdown_table(["a", "b"], [[1, "x"], [2.5, None]])
    assert t.splitlines() == ["| a | b |", "|---|---|", "| 1 | x |", "| 2.5 | None |"]
    assert tables.fmt(None, ".2f") == "–" and tables.fmt(math.nan, ".2f") == "–"
    assert tables.fmt(True, ".2f") == "yes" and tables.fmt(1.234, ".2f") == "1.23"
    assert tables.num(None) == "—" and tables.num(1.23456e6) == "1.235e+06"
    assert tables.num(12.345678) == "12.35" and tables.num(2e-4) == "2.000e-04"
    cell = {"E_J": 2.0e6, "std": {"E_J": 1.0e5}, "n_runs": 3}
    assert tables.mean_std(cell, "E_J", 1e-6) == "2 ± 0.1"
    assert tables.mean_std({**cell, "n_runs": 1}, "E_J", 1e-6) == "2"
    assert tables.bullets(["one", "two"]) == "- one\n- two"


def test_legends_and_colours_come_from_the_registry():
    comp = crafted_comparison(60e6, 50e6, 2000.0, 1000.0)
    ax = run_figures.plot_paths(comp.results).axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    for name in ("lmpc", "nmpc"):
        assert lines[label(name)].get_color() == color(name)
    assert label("lmpc") == "MPC (Laguerre)" and label("bs") == "BS"


def test_step_time_stats_and_sentences():
    st = compare.step_time_stats([0.5, 0.01, 0.02, 0.03, np.nan, 1.5], period_s=1.0)
    assert st["n"] == 5 and st["over_period"] == 1
    assert st["median_ms"] == pytest.approx(30.0)
    assert st["first_ms"] == pytest.approx(500.0)
    assert st["max_pct_of_period"] == pytest.approx(150.0)
    fast = compare.step_time_stats([0.01] * 10, period_s=1.0)
    slow = compare.step_time_stats([0.04] * 10, period_s=1.0)
    s = sentences.step_time_conclusions({"generated C": fast, "in-memory CasADi": slow,
                                  "other": "no compiler"}, reference="in-memory CasADi")
    text = " ".join(s)
    assert "generated C is 4.0 × faster than in-memory CasADi" in text
    assert "other: not run — no compiler." in text
    assert "no step took longer than the period" in text
    s = sentences.step_time_conclusions({"a": slow, "b": fast}, reference="b")
    assert any("a is 4.0 × slower than b" in x for x in s)


# --- sweeps -----------------------------------------------------------------------------------

def crafted_sweep(pi_lmpc, pi_nmpc):
    rows = []
    for c, pis in (("lmpc", pi_lmpc), ("nmpc", pi_nmpc)):
        for inc, pi in zip((0.0, 0.9), pis, strict=True):
            for seed, f in enumerate((0.9, 1.1)):
                rows.append({"task": "A", "controller": c, "mass_increase": inc, "seed": seed,
                             "status": "ok", "E_J": 1e6 * f, "G": 100.0, "PI": pi * f,
                             "d_max_m": 1.0, "final_error_m": 1.0, "in_target_at_end": seed == 0})
    return sweep.Sweep(rows, {"bs": "missing here"}, 0.0, "crafted")


def test_sweep_stats_are_mean_and_spread_over_seeds():
    sw = crafted_sweep((10.0, 20.0), (5.0, 40.0))
    st = sweep.sweep_stats(sw, "A", "lmpc", "PI")
    np.testing.assert_allclose(st["mass_increase"], [0.0, 0.9])
    np.testing.assert_allclose(st["mean"], [10.0, 20.0])
    np.testing.assert_allclose(st["std"], [np.std([9, 11], ddof=1), np.std([18, 22], ddof=1)])
    np.testing.assert_array_equal(st["n"], [2, 2])
    table = sweep.sweep_table(sw, "A", "PI")
    assert "| MPC (Laguerre) | 10 ± 1.41 | 20 ± 2.83 |" in table


def test_sweep_conclusions_follow_the_numbers_both_ways():
    text = " ".join(sentences.sweep_conclusions(crafted_sweep((10.0, 20.0), (5.0, 15.0))))
    assert "NMPC has the lowest mean PI at every plant mass tested (+0 % to +90 %" in text
    assert "NMPC has a lower mean PI than MPC (Laguerre) at 2 of 2 mass factor(s)" in text
    assert "MPC (Laguerre): PI changes by +100.0 % from +0 % to +90 % mass" in text
    assert "BS is missing from the sweep: missing here" in text
    assert "MPC (Laguerre): 2 of 4 runs end inside the target" in text
    text = " ".join(sentences.sweep_conclusions(crafted_sweep((10.0, 20.0), (5.0, 40.0))))
    assert "the lowest mean PI changes with the mass (+0 %: NMPC, +90 %: MPC (Laguerre))" in text
    assert "NMPC has a lower mean PI than MPC (Laguerre) at 1 of 2 mass factor(s)" in text


# --- closed loop ------------------------------------------------------------------------------

def test_controllers_run_on_the_same_sea_and_unknown_ones_are_recorded():
    comp = compare.run_controllers("B", ("mbpid", "lmpc", "no-such-controller"), seed=2, t_final=8.0)
    assert list(comp.results) == ["mbpid", "lmpc"]
    assert "no-such-controller" in comp.unavailable
    assert comp.environment["kind"] == "sea"
    for r in comp.results.values():
        assert r.t[-1] == pytest.approx(8.0)
        assert r.config["seed"] == 2
        assert r.config["environment"] == comp.environment        # the same seeded sea
    # what run_controllers gives is what simulate gives on the same seeded sea and sensor
    ref = simulate("B", "mbpid", environment=make_environment("sea", "B"), t_final=8.0, seed=2,
                   sensor=make_sensor("gps", Platform()))
    np.testing.assert_array_equal(ref.x, comp.results["mbpid"].x)


def test_an_aggressive_laguerre_mpc_is_caught_asking_beyond_the_bounds():
    # the README: aggressiveness 1.5 commands ~49 kN in the sea (Task A); the shipped tuning less
    comp = compare.run_controllers("A", ("lmpc",), t_final=20.0,
                              controller_settings={"lmpc": {"aggressiveness": 1.5}})
    s = jets.jet_summary(comp.results["lmpc"])
    assert s["thrust_over_bound_pct"] > 0.0
    assert s["peak_thrust_command_N"] > 20e3
    assert s["peak_thrust_N"] <= 20e3 * (1 + 1e-9)    # the plant clips: achieved within bounds
    assert s["thrust_excess_impulse_Ns"] > 0.0
    text = " ".join(sentences.comparison_conclusions(comp, "lmpc", "nmpc"))
    assert "NMPC did not run: not requested." in text


def test_mass_sweep_rows_equal_direct_runs():
    sw = sweep.mass_seed_sweep(("B",), ("mbpid",), (0.0, 0.5), seeds=2, t_final=5.0, jobs=1)
    assert len(sw.rows) == 4
    assert sorted({(r["mass_increase"], r["seed"]) for r in sw.rows}) == [
        (0.0, 0), (0.0, 1), (0.5, 0), (0.5, 1)]
    row = sw.select("B", "mbpid", 0.5)[1]
    direct = compare.run_controllers("B", ("mbpid",), seed=1, t_final=5.0, mass_factor=1.5)
    assert row["E_J"] == pytest.approx(direct.results["mbpid"].metrics["E_J"], rel=1e-12)
    assert row["G"] == pytest.approx(direct.results["mbpid"].metrics["G"], rel=1e-12)


# --- figures ----------------------------------------------------------------------------------

def test_figures_render_without_pyplot():
    comp = crafted_comparison(60e6, 50e6, 2000.0, 1000.0, J_des=30e3, phi_des=2.0)
    comp.task = "A"
    figs = [run_figures.plot_paths(comp.results), run_figures.plot_jets(comp.results["lmpc"], name="lmpc"),
            nbp.plot_parasitic(comp),
            nbp.plot_step_times({"a": np.full(10, 0.01), "b": np.full(10, 0.2)}, 1.0),
            nbp.plot_mass_sweep(crafted_sweep((10.0, 20.0), (5.0, 40.0)), "A"),
            nbp.plot_seed_sweep(crafted_sweep((10.0, 20.0), (5.0, 40.0)), "A")]
    n_axes = [5, 12, 4, 1, 3, 3]
    for fig, n in zip(figs, n_axes, strict=True):
        assert isinstance(fig, Figure)
        assert len(fig.axes) == n
        assert nbp.png_bytes(fig, dpi=30).startswith(b"\x89PNG")
    fig = nbp.plot_solve_calls([{"label": "sqp, cold", "reference_ms": 10.0, "other_ms": 2.0},
                                {"label": "sqp, warm", "reference_ms": 5.0, "other_ms": 1.0}])
    assert len(fig.axes) == 1 and len(fig.axes[0].patches) == 4
    img = nbp.show(figs[0], dpi=30)
    assert img.format == "png" and img.data.startswith(b"\x89PNG")
