"""Figures of the dynamic capability: static against dynamic on the polar plot, the footprints
at the limit, and the controllers compared on one polar plot.

The polar plots are :func:`~sim.study.capability.figures.plot_polar` with more series (the same
axes, rings and angle conventions as the static plot); the footprint figure reads the time series
of each direction's run at the limit from the study's store, its colour the direction (with a
colour bar).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from model import wrap_to_pi
from ocp.registry import color as controller_color
from ocp.registry import label as controller_label

from ...io import save_figure
from .figures import (
    CASE_LABEL,
    CASE_STYLE,
    DEFAULT_CONVENTION,
    direction_label,
    plot_direction,
    plot_polar,
    series,
)
from .relation import IntensityRelation
from .result import CASES

if TYPE_CHECKING:
    from .dynamic import DynamicCapability, DynamicRun


def plot_static_dynamic(static: dict, dynamic: dict, relation: IntensityRelation,
                        controller: str, path: str | Path | None = None, *,
                        convention: str = DEFAULT_CONVENTION,
                        utilisation_limit: float | None = None) -> Figure:
    """Static (thin dashed) against ``controller``'s dynamic (solid) limits, one colour
    per case (``static``, ``dynamic``: case -> :class:`CapabilityCurve`); ``convention`` and
    ``utilisation_limit`` as :func:`~sim.study.capability.figures.plot_polar` takes them."""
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
                      title=f"DP capability: static against dynamic ({controller_label(controller)})",
                      convention=convention, utilisation_limit=utilisation_limit)


def plot_comparison(static: dict, dynamic: dict, relation: IntensityRelation,
                    case: str = "intact", path: str | Path | None = None, *,
                    convention: str = DEFAULT_CONVENTION,
                    utilisation_limit: float | None = None) -> Figure:
    """The controllers on one polar plot: each controller's dynamic limit of ``case`` in its
    registry colour, with the static limit (``dynamic``: controller -> case -> curve). The title
    asks which controller holds the most weather only where there are several to compare."""
    items = []
    if case in static:
        items.append(series(static[case], f"static ({CASE_LABEL[case]})", color="black",
                            linestyle="--", linewidth=1.2, alpha=1.0))
    for name, curves in dynamic.items():
        if case in curves:
            items.append(series(curves[case], controller_label(name),
                                color=controller_color(name), linestyle="-", linewidth=2.0,
                                alpha=1.0))
    shown = [n for n, curves in dynamic.items() if case in curves]
    title = (f"Which controller holds the most weather ({CASE_LABEL[case]})" if len(shown) > 1
             else f"DP capability of {controller_label(shown[0])} against static ({CASE_LABEL[case]})"
             if shown else f"DP capability, static ({CASE_LABEL[case]})")
    return plot_polar(items, relation, path, title=title, convention=convention,
                      utilisation_limit=utilisation_limit)


def plot_footprints(limit_series: dict, footprint, controller: str, case: str = "intact",
                    path: str | Path | None = None, *,
                    convention: str = DEFAULT_CONVENTION) -> Figure:
    """Position clouds and heading range per direction at the limit, coloured by direction
    (as ``convention`` draws it, with a colour bar).

    Parameters
    ----------
    limit_series : dict
        Direction [deg, towards] -> ``(t, x)`` of the run at that direction's limit (``None``
        where no run passed).
    footprint : sim.study.capability.footprint.Footprint
        The circle, the heading tolerance and the settling time (only later samples are drawn).
    controller, case : str
        For the title.
    path : path, optional
        Where to write the PNG.
    convention : {"marine", "math"}
        ``"marine"``: the directions the environment comes from and the positions with the bow
        (x) up, y to the right; ``"math"``: towards, x to the right, y up.

    Returns
    -------
    matplotlib.figure.Figure
        Axes: the positions, the heading ranges, the colour bar.
    """
    fig = Figure(figsize=(13.5, 5.6), layout="constrained")
    ax_xy, ax_psi = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    dirs = sorted(limit_series)
    shown = dict(zip(dirs, plot_direction(dirs, convention), strict=True))
    cmap = _cmap()
    marine = convention == "marine"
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
        c = cmap(shown[d] / 360.0)
        px, py = (x[m, 1], x[m, 0]) if marine else (x[m, 0], x[m, 1])
        ax_xy.plot(px, py, ".", ms=1.0, color=c, alpha=0.35)
        psi = np.degrees(wrap_to_pi(np.asarray(x[m, 2], float)))
        lo.append(psi.min())
        hi.append(psi.max())
    ax_xy.set_aspect("equal")
    lim = 1.15 * footprint.radius_m
    ax_xy.set_xlim(-lim, lim)
    ax_xy.set_ylim(-lim, lim)
    ax_xy.set_xlabel("y [m]" if marine else "x [m]")
    ax_xy.set_ylabel("x [m] (bow up)" if marine else "y [m]")
    ax_xy.grid(alpha=0.3)
    ax_xy.legend(loc="upper right", fontsize=8)
    ax_xy.set_title("positions after settling, at each direction's limit", fontsize=10)
    lo, hi = np.asarray(lo), np.asarray(hi)
    xs = [shown[d] for d in dirs]
    ax_psi.vlines(xs, lo, hi, colors=[cmap(a / 360.0) for a in xs], lw=4)
    ax_psi.axhline(footprint.heading_tolerance_deg, color="k", ls="--", lw=1)
    ax_psi.axhline(-footprint.heading_tolerance_deg, color="k", ls="--", lw=1,
                   label=f"+-{footprint.heading_tolerance_deg:g} deg")
    ax_psi.set_xlim(-5, 365)
    ax_psi.set_xticks(np.arange(0, 361, 45))
    ax_psi.set_xlabel(direction_label(convention), fontsize=9)
    ax_psi.set_ylabel("heading range after settling [deg]")
    ax_psi.grid(alpha=0.3)
    ax_psi.legend(fontsize=8)
    ax_psi.set_title("heading range at each direction's limit", fontsize=10)
    bar = fig.colorbar(ScalarMappable(Normalize(0.0, 360.0), cmap), ax=[ax_xy, ax_psi],
                       fraction=0.03, pad=0.02, ticks=np.arange(0, 361, 45))
    bar.set_label(direction_label(convention), fontsize=9)
    fig.suptitle(f"Footprints at the dynamic limit: {controller_label(controller)}, "
                 f"{CASE_LABEL.get(case, case)}")
    return save_figure(fig, path)


def _cmap():
    return colormaps["hsv"]         # cyclic, like the directions


def limit_series(run: DynamicRun, result: DynamicCapability, case: str = "intact") -> dict:
    """Direction -> ``(t, x)`` of the run at that direction's limit in the sea of its first seed
    that held (``None`` where none)."""
    out = {}
    for d in result.directions_deg:
        search = result.searches.get((case, d))
        limit = search.limit_run if search is not None else None
        seed = (limit.get("held_seeds") or [None])[0] if limit is not None else None
        series = (run.store.load_series(run.spec(result.controller, case, d, search.limit, seed))
                  if limit is not None else None)
        out[d] = (series["t"], series["x"]) if series is not None else None
    return out


def write_figures(run: DynamicRun, static: dict, out_dir: str | Path, *,
                  convention: str = DEFAULT_CONVENTION, utilisation_limit: float | None = None
                  ) -> dict:
    """The dynamic figures under ``out_dir/figures``, their angles drawn as ``convention``
    (:mod:`sim.study.capability.figures`); controller -> {name: relative path}."""
    style = {"convention": convention}
    out = Path(out_dir)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    curves = {c: r.curves(run.relation) for c, r in run.results.items()}
    paths: dict = {}
    for name, res in run.results.items():
        safe = "".join(ch if ch.isalnum() else "_" for ch in name)
        p_polar = figs / f"capability_dynamic_{safe}.png"
        p_fp = figs / f"capability_footprint_{safe}.png"
        plot_static_dynamic(static, curves[name], run.relation, name, p_polar, **style,
                            utilisation_limit=utilisation_limit)
        files = {f"dynamic_{name}": str(p_polar.relative_to(out))}
        if "intact" in res.settings:
            plot_footprints(limit_series(run, res), res.footprint, name, "intact", p_fp, **style)
            files[f"footprint_{name}"] = str(p_fp.relative_to(out))
        paths[name] = files
    if any("intact" in c for c in curves.values()):      # nothing to compare without it
        p_cmp = figs / "capability_controllers.png"
        plot_comparison(static, curves, run.relation, "intact", p_cmp, **style,
                        utilisation_limit=utilisation_limit)
        first = next(iter(paths))
        paths[first]["controllers"] = str(p_cmp.relative_to(out))
    return paths
