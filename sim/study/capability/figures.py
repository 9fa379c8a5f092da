"""Figures of a capability analysis: the polar capability plot and the jets' utilisation
against direction.

:func:`plot_polar` takes any number of series (:func:`series` makes one from a
:class:`~sim.study.capability.result.CapabilityCurve`), so the dynamic analysis adds its
curves, and the comparison of controllers is the same plot with one series per controller.
The angle is the direction the environment goes towards, drawn as in the project's path plots
(x to the right, y up: 0 deg to the right, counter-clockwise); the radius is the limiting wind
speed [m/s] with the relation's Beaufort numbers as dashed rings.

Figures are built on :class:`matplotlib.figure.Figure` (no ``pyplot``) and written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from model import JETS

from ...io import save_figure
from .relation import IntensityRelation
from .result import CASES, CapabilityCurve

#: Colours and line styles of the static cases (dynamic series pass their own).
CASE_STYLE = {
    "intact": {"color": "black", "linestyle": "-", "linewidth": 2.0},
    "jet_A_failed": {"color": "tab:red", "linestyle": "--"},
    "jet_B_failed": {"color": "tab:blue", "linestyle": "--"},
    "jet_C_failed": {"color": "tab:green", "linestyle": "--"},
    "worst_failure": {"color": "tab:purple", "linestyle": ":", "linewidth": 2.0},
}
CASE_LABEL = {"intact": "intact", "jet_A_failed": "jet A failed", "jet_B_failed": "jet B failed",
              "jet_C_failed": "jet C failed", "worst_failure": "worst single failure"}
JET_COLORS = ("tab:red", "tab:blue", "tab:green")


def series(curve: CapabilityCurve, label: str | None = None, **style) -> dict:
    """A polar-plot series from a curve: ``label``, ``directions_deg``, ``values`` and line
    style (default the case's :data:`CASE_STYLE`)."""
    return {"label": label or CASE_LABEL.get(curve.case, curve.case),
            "directions_deg": list(curve.directions_deg),
            "values": list(curve.limit_wind_speed_m_s),
            "style": {**CASE_STYLE.get(curve.case, {}), **style}}


def _closed(directions_deg, values) -> tuple[np.ndarray, np.ndarray]:
    th = np.radians(np.asarray(directions_deg, float))
    v = np.asarray(values, float)
    if th.size > 2:       # close the loop over a full circle of directions
        th, v = np.r_[th, th[0] + 2 * np.pi], np.r_[v, v[0]]
    return th, v


def plot_polar(items, relation: IntensityRelation, path: str | Path | None = None,
               title: str = "DP capability (static)") -> Figure:
    """The polar capability plot.

    Parameters
    ----------
    items : list of dict
        Series from :func:`series` (or dicts with ``label``, ``directions_deg``, ``values``
        [m/s] and optional ``style``, keyword arguments of ``Axes.plot``).
    relation : IntensityRelation
        For the Beaufort rings.
    path : path, optional
        Where to write the PNG.
    title : str
    """
    fig = Figure(figsize=(7.5, 8.4))
    ax = fig.add_subplot(projection="polar")
    vmax = max([max(it["values"]) for it in items if len(it["values"])] + [1.0])
    rmax = min(relation.max_wind_speed_m_s, vmax) * 1.12
    for it in items:
        th, v = _closed(it["directions_deg"], it["values"])
        ax.plot(th, v, marker="." if len(v) < 40 else None, label=it["label"],
                **it.get("style", {}))
    ring = np.linspace(0, 2 * np.pi, 361)
    for b, w in zip(relation.beaufort_numbers, relation.wind_speed_m_s, strict=True):
        if 0 < w <= rmax:
            ax.plot(ring, np.full_like(ring, w), color="0.55", lw=0.7, ls=":", zorder=0)
            if w >= 0.12 * rmax:         # the innermost rings are too close to label
                ax.text(np.radians(112), w, f"Bf {b}", fontsize=8, color="0.3", ha="center",
                        va="bottom")
    ax.set_rlim(0, rmax)
    ax.set_theta_zero_location("E")
    ax.set_theta_direction(1)
    ax.set_rlabel_position(55)
    ax.set_title(title, fontsize=11, pad=14)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize=8)
    fig.text(0.5, 0.015, "radius: limiting wind speed [m/s] (dotted rings: Beaufort numbers); "
             "angle: direction the\nenvironment goes towards, relative to the heading "
             "(x right, y up)", ha="center", fontsize=8)
    return save_figure(fig, path)


def plot_utilisation(curves: dict, utilisation_limit: float, path: str | Path | None = None,
                     title: str = "Jet utilisation at the static limit") -> Figure:
    """Each jet's thrust at the limit, as a fraction of J_max, against direction; one panel
    per case (``curves``: case -> :class:`CapabilityCurve`)."""
    names = [c for c in CASES if c in curves] or list(curves)
    cols = 2 if len(names) > 1 else 1
    rows = int(np.ceil(len(names) / cols))
    fig = Figure(figsize=(11, 3.4 * rows))
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, sharey=True)).ravel()
    for ax, name in zip(axes, names, strict=False):
        c = curves[name]
        u = np.asarray(c.utilisation)
        for j, jet in enumerate(JETS):
            # widths and styles differ so that jets at the same utilisation stay visible
            ax.plot(c.directions_deg, u[:, j], marker="os^"[j], ms=5 - j, lw=3.0 - j,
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
        ax.set_xlabel("direction the environment goes towards [deg]")
    for ax in axes[::cols]:
        ax.set_ylabel("thrust / J_max [-]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


__all__ = ["CASE_LABEL", "CASE_STYLE", "plot_polar", "plot_utilisation", "series"]
