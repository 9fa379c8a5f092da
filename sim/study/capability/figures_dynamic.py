"""Figures of the dynamic capability: static against dynamic on the polar plot, the footprints
at the limit, and the controllers compared on one polar plot.

The polar plots are :func:`~sim.study.capability.figures.plot_polar` with more series (the same
axes, rings and convention as the static plot); the footprint figure reads the time series of
each direction's run at the limit from the study's store.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from model import wrap_to_pi
from ocp.registry import color as controller_color
from ocp.registry import label as controller_label

from ...io import save_figure
from .figures import CASE_LABEL, CASE_STYLE, plot_polar, series
from .relation import IntensityRelation
from .result import CASES


def plot_static_dynamic(static: dict, dynamic: dict, relation: IntensityRelation,
                        controller: str, path: str | Path | None = None) -> Figure:
    """Static (thin dashed) against ``controller``'s dynamic (solid) limits, one colour
    per case (``static``, ``dynamic``: case -> :class:`CapabilityCurve`)."""
    items = []
    for case in CASES:
        colour = CASE_STYLE[case]["color"]
        if case in static:
            items.append(series(static[case], f"{CASE_LABEL[case]} (static)", color=colour,
                                linestyle="--", linewidth=1.0, alpha=0.8))
        if case in dynamic:
            items.append(series(dynamic[case], f"{CASE_LABEL[case]} ({controller_label(controller)})",
                                color=colour, linestyle="-", linewidth=2.0))
    return plot_polar(items, relation, path,
                      title=f"DP capability: static against dynamic ({controller_label(controller)})")


def plot_comparison(static: dict, dynamic: dict, relation: IntensityRelation,
                    case: str = "intact", path: str | Path | None = None) -> Figure:
    """The controllers on one polar plot: each controller's dynamic limit of ``case`` in its
    registry colour, with the static limit (``dynamic``: controller -> case -> curve)."""
    items = []
    if case in static:
        items.append(series(static[case], f"static ({CASE_LABEL[case]})", color="black",
                            linestyle="--", linewidth=1.2))
    for name, curves in dynamic.items():
        if case in curves:
            items.append(series(curves[case], controller_label(name),
                                color=controller_color(name), linestyle="-", linewidth=2.0))
    return plot_polar(items, relation, path,
                      title=f"Which controller holds the most weather ({CASE_LABEL[case]})")


def plot_footprints(limit_series: dict, footprint, controller: str, case: str = "intact",
                    path: str | Path | None = None) -> Figure:
    """Position clouds and heading range per direction at the limit.

    Parameters
    ----------
    limit_series : dict
        Direction [deg] -> ``(t, x)`` of the run at that direction's limit (``None`` where no
        run passed).
    footprint : sim.study.capability.footprint.Footprint
        The circle, the heading tolerance and the settling time (only later samples are drawn).
    controller, case : str
        For the title.
    path : path, optional
        Where to write the PNG.
    """
    fig = Figure(figsize=(12.5, 5.4))
    ax_xy, ax_psi = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    dirs = sorted(limit_series)
    cmap = _cmap()
    ring = np.linspace(0, 2 * np.pi, 241)
    ax_xy.plot(footprint.radius_m * np.cos(ring), footprint.radius_m * np.sin(ring), "k--",
               lw=1.2, label=f"footprint {footprint.radius_m:g} m")
    lo, hi = [], []
    for d in dirs:
        run = limit_series[d]
        if run is None:
            lo.append(np.nan)
            hi.append(np.nan)
            continue
        t, x = run
        m = np.asarray(t) >= footprint.settling_time_s
        c = cmap(d / 360.0)
        ax_xy.plot(x[m, 0], x[m, 1], ".", ms=1.0, color=c, alpha=0.35)
        psi = np.degrees(wrap_to_pi(np.asarray(x[m, 2], float)))
        lo.append(psi.min())
        hi.append(psi.max())
    ax_xy.set_aspect("equal")
    lim = 1.15 * footprint.radius_m
    ax_xy.set_xlim(-lim, lim)
    ax_xy.set_ylim(-lim, lim)
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.grid(alpha=0.3)
    ax_xy.legend(loc="upper right", fontsize=8)
    ax_xy.set_title("positions after settling, at each direction's limit\n(colour: direction)",
                    fontsize=10)
    lo, hi = np.asarray(lo), np.asarray(hi)
    ax_psi.vlines(dirs, lo, hi, colors=[cmap(d / 360.0) for d in dirs], lw=4)
    ax_psi.axhline(footprint.heading_tolerance_deg, color="k", ls="--", lw=1)
    ax_psi.axhline(-footprint.heading_tolerance_deg, color="k", ls="--", lw=1,
                   label=f"+-{footprint.heading_tolerance_deg:g} deg")
    ax_psi.set_xlim(-5, 365)
    ax_psi.set_xticks(np.arange(0, 361, 45))
    ax_psi.set_xlabel("direction the environment goes towards [deg]")
    ax_psi.set_ylabel("heading range after settling [deg]")
    ax_psi.grid(alpha=0.3)
    ax_psi.legend(fontsize=8)
    ax_psi.set_title("heading range at each direction's limit", fontsize=10)
    fig.suptitle(f"Footprints at the dynamic limit: {controller_label(controller)}, "
                 f"{CASE_LABEL.get(case, case)}")
    fig.tight_layout()
    return save_figure(fig, path)


def _cmap():
    return colormaps["hsv"]         # cyclic, like the directions
