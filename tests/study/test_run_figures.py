"""A run's figures carry what an engineer reads off them: the station-keeping trace zoomed in
with its errors and d_max against time, Task A's reference, one thrust scale for the three jets,
commanded and achieved told apart, angle rates in deg/s with the 0.84 rad/s bound, the demanded
against the produced wrench and the jets' power."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from model import PowerCurve
from sim.study import run_figures

PARAMS = {"J_min": 10.0, "J_max": 20e3, "phi_rate_max": 0.84, "tau_phi": 1.0}


def _run(task, x_of_t, n=601, T=600.0, J=(3e3, 5e3, 8e3), phi=0.3, name="mbpid", tau_des=None):
    t = np.linspace(0.0, T, n)
    x = np.zeros((n, 12))
    x[:, 0:3] = x_of_t(t)
    x[:, 6:9] = J
    x[:, 9:12] = phi
    u = np.zeros((n, 6))
    u[:, 0:3] = np.asarray(J) * 1.1
    u[:, 3:6] = phi + 0.05
    xdot = np.zeros((n, 12))
    xdot[:, 9:12] = 0.2 * np.sin(t / 5)[:, None]
    cfg = {"params": dict(PARAMS), "controller": name, "task": {"name": task},
           "control_dt_s": T / (n - 1)}
    return SimpleNamespace(t=t, x=x, u=u, xdot=xdot, config=cfg, metrics={},
                           tau_des=tau_des)


def _station(t):
    """Task B-like: a 2 m excursion along -x and back, a little y and heading."""
    return np.column_stack([-2.0 * np.sin(np.pi * t / t[-1]) ** 2, 0.2 * np.sin(t / 30),
                            np.radians(5.0) * np.exp(-t / 40)])


def _lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


def test_station_keeping_path_is_zoomed_to_the_trace():
    r = _run("B", _station)
    fig = run_figures.plot_paths(r)
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= r.x[:, 0].min() and r.x[:, 0].max() <= x1
    assert y0 <= r.x[:, 1].min() and r.x[:, 1].max() <= y1
    frame = 2 * 5.0                                       # the 5 m target circle's diameter
    assert max(x1 - x0, y1 - y0) < 0.4 * frame
    labels = set(_lines(ax))
    assert {"start", "end", "target"} <= labels
    assert any(lab.startswith("5 m target circle") for lab in labels)
    start, end = _lines(ax)["start"], [ln for ln in ax.get_lines() if ln.get_marker() == "o"][0]
    assert end.get_zorder() > start.get_zorder() and start.get_markerfacecolor() == "none"


def test_errors_against_time_and_d_max_marked():
    r = _run("B", _station)
    fig = run_figures.plot_paths(r)
    assert len(fig.axes) == 5
    ex, ey, epsi, dist = fig.axes[1:]
    assert "x error" in ex.get_ylabel() and "y error" in ey.get_ylabel()
    assert "deg" in epsi.get_ylabel() and "distance" in dist.get_ylabel()
    d = np.hypot(r.x[:, 0], r.x[:, 1])
    np.testing.assert_allclose(_lines(dist)["mbpid - task B"].get_ydata(), d)
    np.testing.assert_allclose(_lines(epsi)["mbpid - task B"].get_ydata(), np.degrees(r.x[:, 2]))
    (mark,) = [lab for lab in _lines(dist) if lab.startswith("d_max")]
    assert mark == f"d_max = {d.max():.2f} m"
    assert _lines(dist)[mark].get_xdata()[0] == pytest.approx(r.t[np.argmax(d)])
    assert dist.get_ylim()[1] >= d.max()


def test_task_a_shows_its_reference_from_start_to_target():
    def approach(t):
        s = np.clip(t / 200.0, 0, 1)
        return np.column_stack([-20 + 19 * s, -20 + 19 * s, np.radians(-20) * (1 - s)])

    r = _run("A", approach)
    r.config["controller_config"] = {"reference": "auto", "reference_duration": 120.0}
    ax = run_figures.plot_paths(r).axes[0]
    (ref,) = [ln for lab, ln in _lines(ax).items() if lab.startswith("reference")]
    assert "120 s" in ref.get_label()
    xs, ys = ref.get_xdata(), ref.get_ydata()
    assert (xs[0], ys[0]) == pytest.approx((-20.0, -20.0))
    assert (xs[-1], ys[-1]) == pytest.approx((0.0, 0.0))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= -20 and x1 >= 5 and y0 <= -20 and y1 >= 5     # the whole circle framed


def _jets(**kw):
    return run_figures.plot_jets(_run("B", _station, **kw))


def test_thrust_axes_share_one_scale():
    fig = _jets(J=(3e3, 5e3, 18e3))
    thrust = fig.axes[0:3]
    lims = {a.get_ylim() for a in thrust}
    assert len(lims) == 1 and lims.pop()[1] >= 18e3 * 1.1 / 1e3
    thrust[2].set_ylim(0, 50)
    assert thrust[0].get_ylim() == (0, 50)                # shared, not merely equal


def test_commanded_and_achieved_are_told_apart_and_rates_are_in_deg_per_s():
    fig = _jets()
    for row in (0, 1, 2):
        lines = _lines(fig.axes[3 * row])
        cmd = lines["commanded" if row < 2 else "asked for"]
        ach = lines["achieved"]
        assert cmd.get_linestyle() != ach.get_linestyle()
        assert cmd.get_zorder() > ach.get_zorder()
        legend = [t.get_text() for t in fig.axes[3 * row].get_legend().get_texts()]
        assert cmd.get_label() in legend and "achieved" in legend
    rate = fig.axes[6]
    assert "deg/s" in rate.get_ylabel()
    r = _run("B", _station)
    np.testing.assert_allclose(_lines(rate)["achieved"].get_ydata(), np.degrees(r.xdot[:, 9]))
    legend = [t.get_text() for t in rate.get_legend().get_texts()]
    (bound,) = [t for t in legend if "bound" in t]
    assert "0.84 rad/s" in bound and f"{math.degrees(0.84):.1f}°/s" in bound
    ys = sorted(ln.get_ydata()[0] for ln in rate.get_lines() if ln.get_linestyle() == "--"
                and ln.get_color() == "k")
    assert ys == pytest.approx([-math.degrees(0.84), math.degrees(0.84)])


def test_wrench_panel_demanded_against_produced_and_power_panel():
    J, phi = (3e3, 5e3, 8e3), 0.3
    n = 601
    tau = np.tile([1.0e4, -2.0e3, 5.0e4], (n, 1))
    fig = _jets(J=J, phi=phi, tau_des=tau)
    assert len(fig.axes) == 12
    forces, moment, power = fig.axes[9:12]
    lf = _lines(forces)
    # eq. (8): jet i pushes with (J sin phi, -J cos phi)
    np.testing.assert_allclose(lf["$F_x$ produced"].get_ydata(), sum(J) * math.sin(phi) / 1e3)
    np.testing.assert_allclose(lf["$F_y$ produced"].get_ydata(), -sum(J) * math.cos(phi) / 1e3)
    np.testing.assert_allclose(lf["$F_x$ demanded"].get_ydata(), 10.0)
    np.testing.assert_allclose(_lines(moment)["$M_z$ demanded"].get_ydata(), 50.0)
    assert lf["$F_x$ demanded"].get_linestyle() != lf["$F_x$ produced"].get_linestyle()
    total = _lines(power)["total"].get_ydata()
    np.testing.assert_allclose(total, PowerCurve().power(np.array(J)).sum() / 1e3)
    assert "power [kW]" in power.get_ylabel()


def test_a_controller_without_a_demanded_wrench_says_so():
    fig = _jets(tau_des=None)
    forces = fig.axes[9]
    assert not any("demanded" in lab for lab in _lines(forces))
    assert "no demanded wrench" in forces.get_title()


def test_a_controller_without_a_reference_gets_none_drawn():
    def approach(t):
        s = np.clip(t / 200.0, 0, 1)
        return np.column_stack([-20 + 19 * s, -20 + 19 * s, np.radians(-20) * (1 - s)])

    r = _run("A", approach)
    r.config["controller_config"] = {"kp": [1.0, 1.0, 1.0]}      # steers to the target
    ax = run_figures.plot_paths(r).axes[0]
    assert not [lab for lab in _lines(ax) if lab.startswith("reference")]
