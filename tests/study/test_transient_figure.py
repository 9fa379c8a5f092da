"""The failure-transient figure: per controller the distance and heading error from before the
failure to the end, the failure and the detection marked, the footprint drawn."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from sim.study.transient_figure import failure_times, plot_transient


def _run(name, peak, at=100.0, after=1.0):
    t = np.arange(0.0, 300.0 + 1e-9, 0.5)
    x = np.zeros((t.size, 12))
    bump = peak * np.clip(t - at, 0, None) / 20.0 * np.exp(1 - np.clip(t - at, 0, None) / 20.0)
    x[:, 0] = bump                                      # out along x and back, peak at t_f + 20
    x[:, 2] = math.radians(2.0) * (bump / max(peak, 1e-9))
    cfg = {"controller": name, "task": {"name": "B"},
           "fault": {"kind": "jet_failure", "jet": "A", "at": at, "detected_after": after}}
    return SimpleNamespace(t=t, x=x, config=cfg, metrics={})


def test_the_transient_figure_draws_each_run_the_failure_and_the_footprint():
    fig = plot_transient({"lmpc": _run("lmpc", 3.0), "nmpc": _run("nmpc", 6.0)}, before_s=30.0)
    ax_r, ax_h = fig.axes
    lines = {ln.get_label(): ln for ln in ax_r.get_lines()}
    assert {"jet fails, 100 s", "controller told, 101 s", "footprint 5 m"} <= set(lines)
    assert lines["jet fails, 100 s"].get_xdata()[0] == 100.0
    assert lines["controller told, 101 s"].get_xdata()[0] == 101.0
    assert lines["footprint 5 m"].get_ydata()[0] == 5.0
    runs = [ln for ln in ax_r.get_lines() if len(ln.get_xdata()) > 2]
    assert len(runs) == 2 and runs[0].get_color() != runs[1].get_color()
    # from 30 s before the failure to the end, the peaks where the series put them
    assert runs[0].get_xdata()[0] == pytest.approx(70.0) and runs[0].get_xdata()[-1] == 300.0
    assert max(r.get_ydata().max() for r in runs) == pytest.approx(6.0, rel=1e-3)
    tol = [ln.get_ydata()[0] for ln in ax_h.get_lines() if len(ln.get_xdata()) == 2
           and ln.get_ydata()[0] == ln.get_ydata()[1]]
    assert sorted(tol) == pytest.approx([-10.0, 10.0])
    heading = [ln for ln in ax_h.get_lines() if len(ln.get_xdata()) > 2]
    assert max(h.get_ydata().max() for h in heading) == pytest.approx(2.0, rel=1e-3)


def test_a_footprint_of_its_own_and_a_run_without_a_transient():
    fig = plot_transient(_run("lmpc", 3.0), radius_m=2.5, heading_tolerance_deg=4.0)
    assert "footprint 2.5 m" in {ln.get_label() for ln in fig.axes[0].get_lines()}
    assert failure_times(_run("x", 1.0, at=50.0, after=2.0)) == (50.0, 52.0)
    with pytest.raises(ValueError, match="no jet failing"):
        plot_transient(_run("lmpc", 3.0, at=0.0))
