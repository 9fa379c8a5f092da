"""The platform sketch is drawn from the model's geometry: jet markers where the model puts the
jets, the letters A, B, C, the body axes, the thrust arrows along eq. (8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch

from model import JETS, Platform, VerenikiParams
from sim.platform_sketch import GID_JETS, draw_platform, plot_platform_sketch, thrust_direction


def _jet_markers(ax):
    (line,) = [ln for ln in ax.lines if ln.get_gid() == GID_JETS]
    return np.column_stack(line.get_data())


def _texts(ax):
    return {t.get_text() for t in ax.texts}


@pytest.mark.parametrize("scale, rotate_deg", [(1.0, 0.0), (0.05, 90.0), (2.0, -30.0)])
def test_jet_markers_are_the_models_jet_positions(scale, rotate_deg):
    platform = Platform(VerenikiParams(d_AG=30.0, d_BD=12.0))   # not the paper's: read, not assumed
    ax = Figure().add_subplot()
    draw_platform(ax, platform, scale=scale, rotate_deg=rotate_deg, annotate=False)
    a = math.radians(rotate_deg)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    expected = scale * platform.jet_positions @ rot.T
    np.testing.assert_allclose(_jet_markers(ax), expected, rtol=0, atol=1e-12)
    assert set(JETS) <= _texts(ax)
    assert {"x", "y"} <= _texts(ax)


def test_bow_up_puts_jet_a_on_top():
    ax = Figure().add_subplot()
    draw_platform(ax, scale=0.1, rotate_deg=90.0, annotate=False)
    jets = _jet_markers(ax)
    assert np.argmax(jets[:, 1]) == JETS.index("A")
    assert abs(jets[0, 0]) < 1e-12


def test_annotated_thrust_arrows_follow_eq_8():
    ax = Figure().add_subplot()
    draw_platform(ax, annotate=True)
    platform = Platform.shared()
    # the model's jet wrench at phi = pi/2 on jet A alone: pure +x force, so the sketch's
    # direction function agrees with the model's B matrix
    tau = np.asarray(platform.jet_wrench([1.0, 0.0, 0.0], [math.pi / 2, 0.0, 0.0])).ravel()
    np.testing.assert_allclose(tau[:2], thrust_direction(math.pi / 2), atol=1e-12)
    tau0 = np.asarray(platform.jet_wrench([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])).ravel()
    np.testing.assert_allclose(tau0[:2], thrust_direction(0.0), atol=1e-12)
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)
              and (p.get_gid() or "").startswith("thrust-")]
    assert sorted(p.get_gid() for p in arrows) == [f"thrust-{k}" for k in JETS]
    assert {f"$+\\varphi_{k}$" for k in JETS} <= _texts(ax)


def test_plain_outline_has_no_thrust_arrows():
    ax = Figure().add_subplot()
    draw_platform(ax, annotate=False)
    assert not [p for p in ax.patches if (p.get_gid() or "").startswith("thrust-")]


@pytest.mark.parametrize("kwargs", [{"scale": 0.0}, {"scale": -1.0}, {"scale": float("nan")},
                                    {"rotate_deg": float("inf")}])
def test_bad_geometry_arguments_are_refused(kwargs):
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        draw_platform(Figure().add_subplot(), **kwargs)


def test_plot_platform_sketch_writes_a_png(tmp_path):
    out = tmp_path / "platform.png"
    fig = plot_platform_sketch(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(JETS) <= _texts(fig.axes[0])
