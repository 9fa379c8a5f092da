"""The capability figures read as an engineer reads them: the marine convention by default (bow
up, clockwise, where the environment comes from), the math one on request; no line across
directions that were not computed; the worst failure visible above jet A's; the conditions in
the title; the platform at the centre; colour bars where colour encodes a value; radial tick
labels away from the curves."""

from __future__ import annotations

import argparse
import contextlib
import io
import math

import numpy as np
import pytest

from sim.cli import main
from sim.cli.capability import capability_config, capability_options
from sim.platform_sketch import GID_JETS
from sim.study.capability import CASES, DEFAULT_DIRECTIONS, QUICK_DIRECTIONS, CapabilityConfig
from sim.study.capability.figures import (
    GID_SKETCH,
    plot_direction,
    plot_polar,
    plot_utilisation,
    series,
)
from sim.study.capability.figures_dynamic import plot_comparison, plot_footprints
from sim.study.capability.footprint import Footprint
from sim.study.capability.relation import IntensityRelation
from sim.study.capability.result import CapabilityCurve, worst_failure

RELATION = IntensityRelation.default(0.3)


def _curves(directions, base=(12.0, 9.0, 9.5, 10.0)):
    d = np.asarray(directions, float)
    out = {}
    for k, case in enumerate(CASES):
        v = base[k] + 1.5 * np.cos(np.radians(d) * (k + 1))
        out[case] = CapabilityCurve(case, tuple(d), tuple(v), tuple(5 for _ in d),
                                    tuple((0.5, 0.6, 0.7) for _ in d))
    return out


def _items(curves):
    worst, _ = worst_failure(curves)
    return [series(curves[c]) for c in CASES] + [series(worst)]


def _line(ax, label):
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return line


def _max_step_deg(line) -> float:
    """The largest angle a drawn segment spans (between two finite consecutive points)."""
    th = np.degrees(np.asarray(line.get_xdata(), float))
    both = np.isfinite(th[:-1]) & np.isfinite(th[1:])
    return float(np.abs(np.diff(th))[both].max()) if both.any() else 0.0


def test_marine_is_the_default_bow_up_clockwise_coming_from():
    fig = plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION, utilisation_limit=0.8)
    ax = fig.axes[0]
    assert ax.get_theta_offset() == pytest.approx(math.pi / 2)        # zero location "N"
    assert ax.get_theta_direction() == -1
    intact = _line(ax, "intact")
    th = np.degrees(np.asarray(intact.get_xdata(), float))
    # the analysis' 0 deg ("goes towards +x") is drawn at 180 deg: it comes from astern
    i0 = DEFAULT_DIRECTIONS.index(0.0)
    v0 = _curves(DEFAULT_DIRECTIONS)["intact"].limit_wind_speed_m_s[i0]
    at = np.flatnonzero(np.isclose(np.asarray(intact.get_ydata(), float), v0))
    assert np.any(np.isclose(np.mod(th[at], 360.0), 180.0))
    assert "comes from" in " ".join(t.get_text() for t in fig.texts)


def test_math_convention_on_request():
    fig = plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION, convention="math")
    ax = fig.axes[0]
    assert ax.get_theta_offset() == pytest.approx(0.0) and ax.get_theta_direction() == 1
    assert "goes towards" in " ".join(t.get_text() for t in fig.texts)
    np.testing.assert_allclose(plot_direction([0.0, 90.0, 270.0], "math"), [0.0, 90.0, 270.0])
    np.testing.assert_allclose(plot_direction([0.0, 90.0, 270.0], "marine"), [180.0, 270.0, 90.0])
    with pytest.raises(ValueError, match="convention='compass' is not known"):
        plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION, convention="compass")


@pytest.mark.parametrize("convention", ["marine", "math"])
def test_no_line_across_directions_not_computed(convention):
    fig = plot_polar(_items(_curves((0.0, 90.0))), RELATION, convention=convention)
    for case in CASES:
        line = _line(fig.axes[0], series(_curves((0.0, 90.0))[case])["label"])
        assert _max_step_deg(line) == 0.0                 # two points, no segment
        assert line.get_marker() == "o"                   # drawn as markers
    half = tuple(d for d in DEFAULT_DIRECTIONS if d <= 180.0)
    fig = plot_polar(_items(_curves(half)), RELATION, convention=convention)
    line = _line(fig.axes[0], "intact")
    assert 0.0 < _max_step_deg(line) <= 10.0 + 1e-9       # joined within the half, not across


def test_a_full_circle_is_closed_and_an_even_coarse_grid_joined_at_its_step():
    line = _line(plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION).axes[0], "intact")
    assert np.isfinite(line.get_xdata()).sum() == len(DEFAULT_DIRECTIONS) + 1   # closed
    line = _line(plot_polar(_items(_curves(QUICK_DIRECTIONS)), RELATION).axes[0], "intact")
    assert _max_step_deg(line) == pytest.approx(30.0)


def test_worst_failure_is_drawn_above_jet_a_in_its_own_style():
    ax = plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION).axes[0]
    worst, jet_a = _line(ax, "worst single failure"), _line(ax, "jet A failed")
    assert worst.get_zorder() > jet_a.get_zorder()
    assert worst.get_linewidth() > 2 * jet_a.get_linewidth()
    assert worst.get_linestyle() != jet_a.get_linestyle() and worst.get_alpha() < 1.0


def test_title_gives_the_conditions():
    ax = plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION, utilisation_limit=0.7).axes[0]
    title = ax.get_title()
    assert "current 0.3 m/s" in title and "utilisation ≤ 0.7" in title
    assert RELATION.path.rsplit("/", 1)[-1] in title


@pytest.mark.parametrize(("convention", "bow"), [("marine", (0, 1)), ("math", (1, 0))])
def test_platform_sketch_at_the_centre_turned_with_the_convention(convention, bow):
    fig = plot_polar(_items(_curves(DEFAULT_DIRECTIONS)), RELATION, convention=convention)
    (inset,) = [a for a in fig.axes if a.get_gid() == GID_SKETCH]
    (jets,) = [ln for ln in inset.get_lines() if ln.get_gid() == GID_JETS]
    a_xy = np.column_stack(jets.get_data())[0]            # jet A: the bow corner
    assert np.dot(a_xy, bow) > 0.9 * np.linalg.norm(a_xy)
    assert bool(inset.xaxis_inverted()) is (convention == "marine")   # y to the right: clockwise
    texts = {t.get_text() for t in inset.texts}
    assert {"A", "B", "C"} <= texts
    box, polar = inset.get_position(), fig.axes[0].get_position()
    assert abs((box.x0 + box.x1) / 2 - (polar.x0 + polar.x1) / 2) < 1e-6
    assert abs((box.y0 + box.y1) / 2 - (polar.y0 + polar.y1) / 2) < 1e-6


def test_radial_tick_labels_sit_where_no_curve_crosses_them():
    dirs = DEFAULT_DIRECTIONS
    shown = plot_direction(dirs)
    flat = [series(CapabilityCurve("intact", dirs, tuple(10.0 for _ in dirs), tuple(5 for _ in dirs),
                                   tuple((0.5, 0.5, 0.5) for _ in dirs)))]
    ticks = [t for t in plot_polar(flat, RELATION).axes[0].get_yticks() if 0 < t < 10.0]
    mid = 0.5 * (ticks[-2] + ticks[-1])                   # between two tick radii
    # the curve lies on a tick radius everywhere but in one sector (drawn 200-260 deg)
    clear = (shown >= 200.0) & (shown <= 260.0)
    values = np.where(clear, mid, ticks[-1])
    values[np.argmin(np.abs(shown - 20.0))] = 10.0        # the same largest value: the same ticks
    values = tuple(values)
    item = [series(CapabilityCurve("intact", dirs, values, tuple(5 for _ in dirs),
                                   tuple((0.5, 0.5, 0.5) for _ in dirs)))]
    ax = plot_polar(item, RELATION).axes[0]
    assert 200.0 <= ax.get_rlabel_position() <= 260.0


def test_utilisation_has_no_line_across_a_gap_and_the_convention_on_its_axis():
    fig = plot_utilisation(_curves((0.0, 90.0)), 0.8)
    ax = fig.axes[0]
    line = _line(ax, "jet A")
    x = np.asarray(line.get_xdata(), float)
    assert np.isnan(x).any() and sorted(x[np.isfinite(x)]) == [180.0, 270.0]
    assert "comes from" in ax.get_xlabel() or "comes from" in fig.axes[2].get_xlabel()


def _footprint():
    return Footprint(radius_m=5.0, heading_tolerance_deg=10.0, settling_time_s=10.0)


def _limit_series(dirs):
    t = np.linspace(0.0, 100.0, 201)
    out = {}
    for d in dirs:
        x = np.zeros((t.size, 12))
        x[:, 0] = 2.0 * np.cos(np.radians(d)) + 0.3 * np.sin(t / 7)
        x[:, 1] = 2.0 * np.sin(np.radians(d))
        x[:, 2] = np.radians(3.0) * np.sin(t / 11)
        out[d] = (t, x)
    return out


@pytest.mark.parametrize("convention", ["marine", "math"])
def test_footprints_have_a_colour_bar_of_the_direction(convention):
    dirs = (0.0, 90.0, 180.0, 270.0)
    fig = plot_footprints(_limit_series(dirs), _footprint(), "lmpc", convention=convention)
    assert len(fig.axes) == 3
    bars = [a for a in fig.axes if "direction" in a.get_ylabel()
            and a not in fig.axes[:2]]
    assert len(bars) == 1
    lo, hi = sorted(bars[0].get_ylim())
    assert lo == pytest.approx(0.0) and hi == pytest.approx(360.0)
    ranges = fig.axes[1].collections[0]
    xs = sorted(float(seg[0][0]) for seg in ranges.get_segments())
    assert xs == sorted(plot_direction(dirs, convention).tolist())


def test_comparison_title_asks_which_controller_only_when_there_are_several():
    static = _curves(DEFAULT_DIRECTIONS)
    one = plot_comparison(static, {"lmpc": static}, RELATION).axes[0].get_title()
    two = plot_comparison(static, {"lmpc": static, "nmpc": static}, RELATION).axes[0].get_title()
    assert "Which controller" not in one and "against static" in one
    assert "Which controller holds the most weather" in two


def test_config_takes_the_convention_and_refuses_another():
    assert CapabilityConfig().convention == "marine"
    assert CapabilityConfig(convention="math").convention == "math"
    with pytest.raises(ValueError, match="convention='north' is not known; choose one of marine, math"):
        CapabilityConfig(convention="north")


def test_cli_option_reaches_the_config_and_a_bad_one_exits_2(tmp_path):
    p = argparse.ArgumentParser()
    capability_options(p)
    assert capability_config(p.parse_args([])).convention == "marine"
    assert capability_config(p.parse_args(["--convention", "math"])).convention == "math"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["capability", "--convention", "north", "--out", str(tmp_path / "c")])
    assert code == 2
    assert err.getvalue().strip().splitlines() == [
        "vereniki: error: convention='north' is not known; choose one of marine, math"]
