"""A sketch of Vereniki drawn from the model's own geometry: the triangular deck ABC, the double
cylinder at each corner (upper and lower radius), the centroid G, the body axes x and y, and the
three water jets A, B, C at :attr:`model.Platform.jet_positions`.

With ``annotate=True`` every jet gets an arrow of the thrust it puts on the body at an example
angle, the dashed direction of phi = 0 (which pushes -y) and an arc from it towards positive phi:
jet i pushes the body with (J_i sin phi_i, -J_i cos phi_i) (eq. 8, ``docs/architecture.md``),
so phi grows from -y towards +x.

The drawing is in the body frame with y 90 degrees counterclockwise from x (x to the right, y
up at ``rotate_deg=0``); ``scale`` and ``rotate_deg`` map it into the data coordinates of any
cartesian axes, e.g. at the centre of a polar capability plot. Figures are built on
:class:`matplotlib.figure.Figure` (no ``pyplot``) and saved through :func:`sim.io.save_figure`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch, Polygon

from model import JETS, Platform

from .io import save_figure

#: The example jet angle of the annotated arrows [rad]; any positive angle shows the sign.
EXAMPLE_ANGLE = math.radians(40.0)
#: Gids of the artists, for tests and for callers restyling a sketch.
GID_JETS, GID_DECK, GID_AXES = "platform-jets", "platform-deck", "platform-axes"
_JET_COLOR, _AXIS_COLOR = "C3", "0.25"


def thrust_direction(phi: float) -> np.ndarray:
    """Unit direction in {B} of the thrust a jet at angle ``phi`` [rad] puts on the body (eq. 8)."""
    return np.array([math.sin(phi), -math.cos(phi)])


def _mapper(scale: float, rotate_deg: float):
    """Body coordinates [m] -> data coordinates: scaled by ``scale``, turned by ``rotate_deg``
    counterclockwise."""
    a = math.radians(rotate_deg)
    rot = scale * np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return lambda pts: np.asarray(pts, dtype=float) @ rot.T


def draw_platform(ax, platform=None, *, scale=1.0, rotate_deg=0.0, annotate=True):
    """Draw Vereniki's outline and its three jets on the cartesian axes ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Cartesian axes to draw on (their aspect is not changed: use ``ax.set_aspect("equal")``
        for true proportions).
    platform : model.Platform, optional
        Whose geometry to draw; default the paper's (``Platform.shared()``).
    scale : float
        Data units per metre (> 0): 1 draws in metres; a small value puts the sketch inside
        another plot's data range.
    rotate_deg : float
        Counterclockwise turn of the drawing [deg]. At 0 body x points right and y up. Bow up
        (+x up) is ``rotate_deg=90`` (y then points left); for the marine view with y to the
        right as well (angles clockwise from the bow), follow it with ``ax.invert_xaxis()``.
    annotate : bool
        Also draw, per jet, the thrust at an example angle (:data:`EXAMPLE_ANGLE`), the
        direction phi = 0 and the sign of phi, the body-axis labels and the centroid's name.
        Without it: the outline, the axes, the jet markers and their letters.

    Returns
    -------
    dict
        ``{"jets": (3, 2) array of the jet markers in data coordinates, "corners": the same for
        the deck's corners}``.

    Raises
    ------
    ValueError
        For a ``scale`` that is not a finite positive number or a non-finite ``rotate_deg``.
    """
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale={scale!r} is not allowed; it must be a finite number > 0 "
                         "(data units per metre)")
    if not (isinstance(rotate_deg, (int, float)) and math.isfinite(rotate_deg)):
        raise ValueError(f"rotate_deg={rotate_deg!r} is not allowed; it must be a finite angle in degrees")
    platform = platform if platform is not None else Platform.shared()
    p = platform.params
    to_data = _mapper(float(scale), float(rotate_deg))
    pos = np.asarray(platform.jet_positions, dtype=float)
    corners = to_data(pos)
    size = float(np.max(np.linalg.norm(pos, axis=1)))        # G to the farthest corner [m]

    ax.add_patch(Polygon(corners, closed=True, facecolor="0.92", edgecolor="0.3", lw=1.2,
                         gid=GID_DECK, zorder=1))
    for c in corners:
        ax.add_patch(Circle(c, p.R_lc * scale, facecolor="none", edgecolor="0.45", lw=0.8,
                            ls="--", zorder=2))
        ax.add_patch(Circle(c, p.R_uc * scale, facecolor="0.75", edgecolor="0.3", lw=0.8, zorder=2))
    (jets,) = ax.plot(corners[:, 0], corners[:, 1], ls="none", marker="o", ms=5, color=_JET_COLOR,
                      gid=GID_JETS, zorder=4)
    _axes_arrows(ax, to_data, 0.45 * size, scale, annotate)
    for name, xy in zip(JETS, pos, strict=True):
        away = xy / max(float(np.linalg.norm(xy)), 1e-9)            # unit vector from G
        ax.text(*to_data(xy + 0.22 * size * away), name,
                ha="center", va="center", fontsize=11, fontweight="bold", color=_JET_COLOR,
                gid=f"jet-label-{name}", zorder=5)
    if annotate:
        ax.text(*(to_data([0.0, 0.0]) + to_data([-0.06 * size, -0.06 * size])), "G",
                ha="center", va="center", fontsize=9, color=_AXIS_COLOR)
        for name, (x, y) in zip(JETS, pos, strict=True):
            _jet_annotation(ax, to_data, np.array([x, y]), 0.32 * size, name)
    ax.update_datalim(np.vstack([corners - 0.35 * size * scale, corners + 0.35 * size * scale]))
    ax.autoscale_view()
    jets.set_label("_jets")
    return {"jets": corners, "corners": corners.copy()}


def _axes_arrows(ax, to_data, length, scale, annotate):
    """The body axes x and y from G, labelled."""
    origin = to_data([0.0, 0.0])
    for name, tip in (("x", [length, 0.0]), ("y", [0.0, length])):
        end = to_data(tip)
        ax.add_patch(FancyArrowPatch(origin, end, arrowstyle="-|>", mutation_scale=10,
                                     color=_AXIS_COLOR, lw=1.0, gid=GID_AXES, zorder=3))
        ax.text(*(origin + (end - origin) * 1.15), name, ha="center", va="center",
                fontsize=9 if annotate else 7, style="italic", color=_AXIS_COLOR,
                gid=f"axis-label-{name}", zorder=5)


def _jet_annotation(ax, to_data, at, length, name):
    """At jet ``name`` (body position ``at``): the direction of phi = 0, the thrust at
    :data:`EXAMPLE_ANGLE` and the arc from the one to the other, labelled "+phi"."""
    start = to_data(at)
    zero = to_data(at + length * thrust_direction(0.0))
    ax.plot([start[0], zero[0]], [start[1], zero[1]], ls=":", lw=1.0, color=_JET_COLOR, zorder=3)
    tip = to_data(at + length * thrust_direction(EXAMPLE_ANGLE))
    ax.add_patch(FancyArrowPatch(start, tip, arrowstyle="-|>", mutation_scale=12, color=_JET_COLOR,
                                 lw=1.6, gid=f"thrust-{name}", zorder=4))
    arc = np.array([at + 0.6 * length * thrust_direction(a)
                    for a in np.linspace(0.0, EXAMPLE_ANGLE, 16)])
    pts = to_data(arc)
    ax.add_patch(FancyArrowPatch(pts[-3], pts[-1], arrowstyle="-|>", mutation_scale=8,
                                 color=_JET_COLOR, lw=0.8, zorder=4))
    ax.plot(pts[:, 0], pts[:, 1], lw=0.8, color=_JET_COLOR, zorder=4)
    mid = to_data(at + 0.78 * length * thrust_direction(EXAMPLE_ANGLE / 2))
    ax.text(*mid, rf"$+\varphi_{name}$", ha="center", va="center", fontsize=8, color=_JET_COLOR,
            gid=f"phi-label-{name}", zorder=5)


def plot_platform_sketch(path: str | Path | None = None, platform=None) -> Figure:
    """The annotated sketch (:func:`draw_platform`) as a figure with a legend of the convention;
    saved to ``path`` (format from its suffix) through :func:`sim.io.save_figure` when given."""
    fig = Figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot()
    draw_platform(ax, platform)
    ax.set_aspect("equal")
    ax.set_xlabel("body x [m]")
    ax.set_ylabel("body y [m]")
    ax.set_title("Vereniki: body frame {B} and jets", fontsize=11)
    ax.grid(alpha=0.3)
    fig.text(0.5, 0.015, "jet i pushes the body with (J sin φ, −J cos φ): φ = 0 (dotted) pushes −y,\n"
             f"φ > 0 turns the thrust towards +x; arrows: the thrust on the body at "
             f"φ = {math.degrees(EXAMPLE_ANGLE):.0f}°", ha="center", va="bottom", fontsize=8.5)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    return save_figure(fig, path)
