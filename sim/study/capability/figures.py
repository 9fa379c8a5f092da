"""Figures of a capability analysis: the polar capability plot and the jets' utilisation
against direction.

:func:`plot_polar` takes any number of series (:func:`series` makes one from a
:class:`~sim.study.capability.result.CapabilityCurve`), so the dynamic analysis adds its
curves, and the comparison of controllers is the same plot with one series per controller.
The radius is the limiting wind speed [m/s] with the relation's Beaufort numbers as dotted
rings; the platform's outline and jets sit at the centre, turned as the angles are.

Two conventions draw the angle (a plotting choice: the analysis' directions are always where the
environment goes *towards*, relative to the heading, from body x towards y; no number changes):

* ``"marine"`` (default): as DP capability plots are drawn (IMCA M 140, DNV-ST-0111): the bow
  (+x) up, angles clockwise (from x towards y, Fossen's body frame: y to starboard), the
  direction the environment comes *from* = towards + 180 deg;
* ``"math"``: 0 deg to the right, counter-clockwise, the direction it goes towards (x right,
  y up, as the path plots).

A series is drawn as lines only between computed directions at most one step apart
(:func:`connect_gap`); an uncomputed sector stays empty, isolated directions are markers.

Figures are built on :class:`matplotlib.figure.Figure` (no ``pyplot``) and written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from model import JETS
from model.validation import check_choice

from ...io import save_figure
from ...platform_sketch import draw_platform
from .relation import IntensityRelation
from .result import CASES, DEFAULT_STEP_DEG, PLOT_CONVENTIONS, CapabilityCurve, directions_from_step

#: The angle conventions of the capability figures (module docstring); the first is the default.
CONVENTIONS = PLOT_CONVENTIONS
DEFAULT_CONVENTION = CONVENTIONS[0]
#: Colours and line styles of the static cases (dynamic series pass their own). The worst
#: single failure is a wide translucent band above the failures: where it is jet A's (or B's,
#: C's) curve, that curve stays visible inside it.
CASE_STYLE = {
    "intact": {"color": "black", "linestyle": "-", "linewidth": 2.0, "zorder": 5},
    "jet_A_failed": {"color": "tab:red", "linestyle": "--", "zorder": 3},
    "jet_B_failed": {"color": "tab:blue", "linestyle": "--", "zorder": 3},
    "jet_C_failed": {"color": "tab:green", "linestyle": "--", "zorder": 3},
    "worst_failure": {"color": "tab:purple", "linestyle": "-", "linewidth": 6.0, "alpha": 0.35,
                      "zorder": 4, "solid_capstyle": "round"},
}
CASE_LABEL = {"intact": "intact", "jet_A_failed": "jet A failed", "jet_B_failed": "jet B failed",
              "jet_C_failed": "jet C failed", "worst_failure": "worst single failure"}
JET_COLORS = ("tab:red", "tab:blue", "tab:green")
#: Gid of the platform sketch's inset axes at the centre of a polar plot.
GID_SKETCH = "capability-platform"


def series(curve: CapabilityCurve, label: str | None = None, **style) -> dict:
    """A polar-plot series from a curve: ``label``, ``directions_deg``, ``values`` and line
    style (default the case's :data:`CASE_STYLE`)."""
    return {"label": label or CASE_LABEL.get(curve.case, curve.case),
            "directions_deg": list(curve.directions_deg),
            "values": list(curve.limit_wind_speed_m_s),
            "style": {**CASE_STYLE.get(curve.case, {}), **style}}


def plot_direction(directions_deg, convention: str = DEFAULT_CONVENTION) -> np.ndarray:
    """The analysis' directions (towards, relative to the heading) [deg] as the figure's angle
    [deg, in [0, 360)]: ``"marine"`` the direction the environment comes from (+180 deg),
    ``"math"`` unchanged."""
    check_choice("convention", convention, CONVENTIONS)
    d = np.asarray(directions_deg, float)
    return np.mod(d + 180.0, 360.0) if convention == "marine" else np.mod(d, 360.0)


def direction_label(convention: str = DEFAULT_CONVENTION) -> str:
    """What the angle of a capability figure is, for an axis label."""
    check_choice("convention", convention, CONVENTIONS)
    return ("direction the environment comes from, clockwise from the bow [deg]"
            if convention == "marine" else
            "direction the environment goes towards, from body x towards y [deg]")


def connect_gap(directions_deg) -> float:
    """Largest gap [deg] across which two computed directions are joined by a line: the
    default step (10 deg), or the step of a full circle of evenly spaced directions
    (``--direction-step``, ``--quick``) if that is coarser."""
    d = sorted(float(v) for v in directions_deg)
    if len(d) > 2:
        step = d[1] - d[0]
        grid = directions_from_step(step) if step > 0 else ()
        if len(grid) == len(d) and np.allclose(d, grid, atol=1e-6):
            return max(DEFAULT_STEP_DEG, step)
    return DEFAULT_STEP_DEG


def segments(angles_deg, values, max_gap_deg: float, wrap: bool = True
             ) -> tuple[np.ndarray, np.ndarray]:
    """Angles [deg] and values sorted, with NaN between neighbours more than ``max_gap_deg``
    apart (no line across an uncomputed sector); with ``wrap`` the last direction is joined
    to the first (+360) where that gap is small enough."""
    a = np.asarray(angles_deg, float)
    v = np.asarray(values, float)
    order = np.argsort(a)
    a, v = a[order], v[order]
    if a.size > 1 and wrap and a[0] + 360.0 - a[-1] <= max_gap_deg + 1e-9:
        a, v = np.r_[a, a[0] + 360.0], np.concatenate([v, v[:1]])
    cut = np.flatnonzero(np.diff(a) > max_gap_deg + 1e-9) + 1
    nan = np.full((1, *v.shape[1:]), np.nan)
    parts_a = np.split(a, cut)
    parts_v = np.split(v, cut)
    out_a = np.concatenate([np.r_[p, np.nan] for p in parts_a])[:-1]
    out_v = np.concatenate([np.concatenate([p, nan]) for p in parts_v])[:-1]
    return out_a, out_v


def setup_polar(ax, convention: str = DEFAULT_CONVENTION) -> None:
    """Zero and sense of the angle: marine bow up and clockwise, math right and counter-clockwise."""
    check_choice("convention", convention, CONVENTIONS)
    ax.set_theta_zero_location("N" if convention == "marine" else "E")
    ax.set_theta_direction(-1 if convention == "marine" else 1)


def conditions(relation: IntensityRelation, utilisation_limit: float | None = None) -> str:
    """The conditions of a capability plot for its title: current, utilisation, relation."""
    parts = [relation.current_label()]
    if utilisation_limit is not None:
        parts.append(f"thrust utilisation ≤ {utilisation_limit:g}")
    return ", ".join(parts) + f"\nrelation {Path(relation.path).name or 'given'}"


def _clearest_angle(curves: list, radii, rmax: float, avoid: float | None = None) -> float:
    """The plot angle [deg] where labels at ``radii`` are farthest from every curve (interpolated
    between computed directions); ``avoid``: an angle to keep 40 deg away from."""
    radii = [r for r in radii if 0 < r <= rmax]
    best, best_score = 0.0, -1.0
    for cand in np.arange(2.5, 360.0, 5.0):
        if avoid is not None and abs((cand - avoid + 180.0) % 360.0 - 180.0) < 40.0:
            continue
        score = 1.0
        for a, v in curves:
            ok = np.isfinite(a)
            if ok.sum() == 0:
                continue
            at = np.interp(cand, a[ok], v[ok], period=360.0)
            score = min([score] + [abs(r - at) / rmax for r in radii])
        if score > best_score + 1e-9:
            best, best_score = float(cand), score
    return best


def _sketch(fig, ax, convention: str) -> None:
    """The platform's outline and jets at the centre, turned as the angles are."""
    box = ax.get_position()
    w = 0.24 * box.width
    inset = fig.add_axes([box.x0 + 0.5 * box.width - 0.5 * w,
                          box.y0 + 0.5 * box.height - 0.5 * w * fig.get_figwidth()
                          / fig.get_figheight(), w, w * fig.get_figwidth() / fig.get_figheight()])
    inset.set_gid(GID_SKETCH)
    draw_platform(inset, scale=1.0, rotate_deg=90.0 if convention == "marine" else 0.0,
                  annotate=False)
    inset.set_aspect("equal", adjustable="datalim")
    if convention == "marine":
        inset.invert_xaxis()             # y to the right: clockwise from the bow
    for patch in inset.patches:           # a curve passing under the sketch stays visible
        patch.set_alpha(0.75)
    inset.set_axis_off()
    inset.patch.set_alpha(0.0)
    inset.set_zorder(ax.get_zorder() + 1)


def plot_polar(items, relation: IntensityRelation, path: str | Path | None = None,
               title: str = "DP capability (static)", *, convention: str = DEFAULT_CONVENTION,
               utilisation_limit: float | None = None, max_gap_deg: float | None = None
               ) -> Figure:
    """The polar capability plot.

    Parameters
    ----------
    items : list of dict
        Series from :func:`series` (or dicts with ``label``, ``directions_deg``, ``values``
        [m/s] and optional ``style``, keyword arguments of ``Axes.plot``).
    relation : IntensityRelation
        For the Beaufort rings and the title's conditions (current, relation file).
    path : path, optional
        Where to write the PNG.
    title : str
        First line of the title; the second gives the conditions (:func:`conditions`).
    convention : {"marine", "math"}
        How the angle is drawn (module docstring).
    utilisation_limit : float, optional
        The thrust utilisation limit of the static analysis, for the title.
    max_gap_deg : float, optional
        Largest gap between computed directions joined by a line (default
        :func:`connect_gap` of each series' directions).

    Returns
    -------
    matplotlib.figure.Figure
        Its first axes the polar plot; an inset axes (gid :data:`GID_SKETCH`) the platform.
    """
    check_choice("convention", convention, CONVENTIONS)
    fig = Figure(figsize=(7.5, 8.6))
    ax = fig.add_axes([0.1, 0.2, 0.8, 0.66], projection="polar")
    vmax = max([max(it["values"]) for it in items if len(it["values"])] + [1.0])
    rmax = min(relation.max_wind_speed_m_s, vmax) * 1.12
    drawn = []
    for it in items:
        gap = max_gap_deg if max_gap_deg is not None else connect_gap(it["directions_deg"])
        a, v = segments(plot_direction(it["directions_deg"], convention), it["values"], gap)
        alone = np.isfinite(a) & ~(np.isfinite(np.r_[np.nan, a[:-1]])
                                   | np.isfinite(np.r_[a[1:], np.nan]))
        style = dict(it.get("style", {}))
        # a direction with no computed neighbour is a marker only; a sparse series shows its points
        marker = "o" if alone.any() else "." if len(it["values"]) < 40 else None
        ax.plot(np.radians(a), v, marker=marker, ms=5 if alone.any() else None,
                label=it["label"], **style)
        drawn.append((a, v))
    ring = np.linspace(0, 2 * np.pi, 361)
    rings = [(b, w) for b, w in zip(relation.beaufort_numbers, relation.wind_speed_m_s,
                                    strict=True) if 0 < w <= rmax]
    ax.set_rlim(0, rmax)
    setup_polar(ax, convention)
    ticks = [t for t in ax.get_yticks() if 0 < t <= rmax]
    r_at = _clearest_angle(drawn, ticks, rmax)
    ax.set_rlabel_position(r_at)
    for lab in ax.get_yticklabels():
        lab.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.6})
        lab.set_fontsize(8)
    bf_at = np.radians(_clearest_angle(drawn, [w for _, w in rings], rmax, avoid=r_at))
    for b, w in rings:
        ax.plot(ring, np.full_like(ring, w), color="0.55", lw=0.7, ls=":", zorder=0)
        if w >= 0.27 * rmax:         # the innermost rings lie under the platform sketch
            ax.text(bf_at, w, f"Bf {b}", fontsize=7.5, color="0.3", ha="center", va="center",
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 0.4},
                    zorder=6)
    ax.set_title(f"{title}\n{conditions(relation, utilisation_limit)}", fontsize=10, pad=16)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=3, fontsize=8)
    how = ("angle: direction the environment (wind, waves, current) comes from, relative to\n"
           "the bow, clockwise (IMCA M 140, DNV-ST-0111): bow (x) up, y to the right"
           if convention == "marine" else
           "angle: direction the environment (wind, waves, current) goes towards, relative to\n"
           "the heading, counter-clockwise: x to the right, y up")
    fig.text(0.5, 0.012, "radius: limiting wind speed [m/s] (dotted rings: Beaufort numbers)\n"
             + how, ha="center", fontsize=8)
    _sketch(fig, ax, convention)
    return save_figure(fig, path)


def plot_utilisation(curves: dict, utilisation_limit: float, path: str | Path | None = None,
                     title: str = "Jet utilisation at the static limit", *,
                     convention: str = DEFAULT_CONVENTION) -> Figure:
    """Each jet's thrust at the limit, as a fraction of J_max, against direction (as
    ``convention`` draws it); one panel per case (``curves``: case -> :class:`CapabilityCurve`);
    no line across directions that were not computed."""
    names = [c for c in CASES if c in curves] or list(curves)
    cols = 2 if len(names) > 1 else 1
    rows = int(np.ceil(len(names) / cols))
    fig = Figure(figsize=(11, 3.4 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True)).ravel()
    for ax, name in zip(axes, names, strict=False):
        c = curves[name]
        a, u = segments(plot_direction(c.directions_deg, convention), np.asarray(c.utilisation),
                        connect_gap(c.directions_deg), wrap=False)
        for j, jet in enumerate(JETS):
            # widths and styles differ so that jets at the same utilisation stay visible
            ax.plot(a, u[:, j], marker="os^"[j], ms=5 - j, lw=3.0 - j,
                    ls=("-", "--", ":")[j], color=JET_COLORS[j], label=f"jet {jet}")
        ax.axhline(utilisation_limit, color="k", ls="--", lw=1, label="utilisation limit")
        ax.set_title(CASE_LABEL.get(name, name), fontsize=10)
        ax.set_ylim(0, 1.05)
        ax.set_xlim(0, 360)
        ax.set_xticks(np.arange(0, 361, 45))
        ax.grid(alpha=0.3)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    for ax in axes[-cols:]:
        ax.set_xlabel(direction_label(convention), fontsize=9)
    for ax in axes[::cols]:
        ax.set_ylabel("thrust / J_max [-]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


__all__ = ["CASE_LABEL", "CASE_STYLE", "CONVENTIONS", "DEFAULT_CONVENTION", "GID_SKETCH",
           "conditions", "connect_gap", "direction_label", "plot_direction", "plot_polar",
           "plot_utilisation", "segments", "series", "setup_polar"]
