"""A run's figures, like the paper's Figs. 9-20, for ``vereniki run``, a campaign's report and the
notebooks alike:

* :func:`plot_paths` (one run or several): the path in the plane, zoomed to the trace, with the
  target circle and the task's reference trajectory (Task A's quintic), and against time the
  x, y and heading errors and the distance from the target with its maximum d_max marked (the
  paper's d_max, ``d_max_m`` of :mod:`sim.metrics`);
* :func:`plot_jets`: per jet the commanded and achieved thrust (one thrust scale for the three),
  angle and angle rate [deg/s] with their bounds; the wrench the controller demanded against
  the one the jets produced (eq. 8) and the jets' power.

Figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``: they do
not depend on the backend and are freed when dropped. A ``path`` saves them through
:func:`sim.io.save_figure` (atomic, with the user's umask).
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from model import JETS, wrap_to_pi
from ocp.classical.reference import DEFAULT_DURATION, QuinticReference, make_reference
from ocp.registry import available_controllers, color, label

from ..io import save_figure
from ..tasks import get_task
from .jet_demand import BOUND_RTOL, jet_demand, wrench_and_power

BOUND_STYLE = {"color": "k", "ls": "--", "lw": 1.0}
#: The reference trajectory's style (Task A's quintic).
REFERENCE_STYLE = {"color": "0.45", "ls": "-.", "lw": 1.2}
#: Commanded against achieved: the command dashed on top, what the jet gave solid beneath.
COMMAND_STYLE = {"ls": "--", "lw": 1.1, "zorder": 3, "drawstyle": "steps-post"}
ACHIEVED_STYLE = {"color": "0.35", "ls": "-", "lw": 2.4, "alpha": 0.55, "zorder": 2}


def _named(results, labels=None) -> dict:
    """``results`` (a run, a list of runs, or a dict name -> run) as a dict label -> run."""
    if isinstance(results, dict):
        return dict(results)
    results = results if isinstance(results, (list, tuple)) else [results]
    labels = labels or [f"{r.config['controller']} - task {r.config['task']['name']}"
                        for r in results]
    return dict(zip(labels, results, strict=True))


def _task_of(result) -> dict:
    """The run's task as its record gives it, completed from :mod:`sim.tasks` by name."""
    given = dict(result.config["task"])
    if {"eta_start", "eta_target", "target_radius_m", "heading_tolerance_rad"} <= set(given):
        return given
    t = get_task(given["name"])
    full = {"name": t.name, "eta_start": list(t.eta_start), "eta_target": list(t.eta_target),
            "target_radius_m": t.target_radius, "heading_tolerance_rad": t.heading_tolerance}
    return {**full, **given}


def _style(name: str, k: int) -> tuple[str, str]:
    """Colour and legend label: the controller's own where ``name`` is a registered one."""
    if name in available_controllers():
        return color(name), label(name)
    return f"C{k}", name


def reference_of(result, task: dict | None = None):
    """The task's reference trajectory of a run: the controller's own where it tracks one (its
    ``reference`` and ``reference_duration``), else the task's default
    (:func:`ocp.classical.reference.make_reference`: Task A's quintic, a constant target for a
    task that starts on it)."""
    task = task or _task_of(result)
    cc = result.config.get("controller_config") or {}
    problem = SimpleNamespace(eta_start=np.asarray(task["eta_start"], float),
                              eta_target=np.asarray(task["eta_target"], float))
    return make_reference(problem, cc.get("reference", "auto"),
                          float(cc.get("reference_duration", DEFAULT_DURATION)))


def _errors(r, tgt) -> np.ndarray:
    """(N, 4): x and y error [m], heading error [deg] and distance from the target [m]."""
    x = np.asarray(r.x, float)
    ex, ey = x[:, 0] - tgt[0], x[:, 1] - tgt[1]
    return np.column_stack([ex, ey, np.degrees(wrap_to_pi(x[:, 2] - tgt[2])), np.hypot(ex, ey)])


def _zoom(ax, points: np.ndarray, min_span: float = 1.0) -> None:
    """Square limits around ``points`` (rows x, y) with a margin: the trace fills the frame."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    half = 0.5 * max(float(np.max(hi - lo)) * 1.12, min_span)
    mid = 0.5 * (lo + hi)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal", adjustable="box")


def plot_paths(results, path: str | Path | None = None, labels=None) -> Figure:
    """The path in the plane and the errors against time of every run.

    Left: the paths, zoomed to the traces (start, end and reference included), with the target
    circle (its label says when it lies beyond the frame), the reference trajectory where the
    task moves (Task A's quintic), the start (hollow square) and each run's end (filled dot on
    top). Right, against time: the x and y errors [m], the heading error [deg] with the heading
    tolerance, and the distance from the target [m] with the target radius and each run's
    d_max (its maximum, :mod:`sim.metrics`) marked where it happens.

    Parameters
    ----------
    results : SimulationResult, list of them, or dict controller name -> SimulationResult
    path : path, optional
        Where to save the figure (PNG).
    labels : list of str, optional
        Legend entries of a list of runs (default controller and task of each run).

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0 the plane, 1-4 the x, y, heading errors and the distance (shared time axis).
    """
    runs = _named(results, labels)
    first = next(iter(runs.values()))
    task = _task_of(first)
    fig = Figure(figsize=(13.5, 7.6))
    gs = fig.add_gridspec(4, 2, width_ratios=[1, 1.2], hspace=0.12)
    ax = fig.add_subplot(gs[:, 0])
    axt = [fig.add_subplot(gs[0, 1])]
    axt += [fig.add_subplot(gs[k, 1], sharex=axt[0]) for k in (1, 2, 3)]
    tgt = np.asarray(task["eta_target"], float)
    start = np.asarray(task["eta_start"], float)
    radius = task["target_radius_m"]
    # only a controller that tracks a trajectory (its settings name one) gets it drawn; the
    # others steer to the target, which is drawn for every run
    tracks = "reference" in (first.config.get("controller_config") or {})
    ref = reference_of(first, task) if tracks else None
    points = [start[None, :2], tgt[None, :2]]
    if isinstance(ref, QuinticReference):
        tr = np.asarray(first.t, float)
        eta_r = np.array([ref.jet(tk)[:, 0] for tk in tr])
        ax.plot(eta_r[:, 0], eta_r[:, 1], **REFERENCE_STYLE,
                label=f"reference (quintic, {ref.duration:g} s)")
        e_r = _errors(SimpleNamespace(x=np.c_[eta_r, np.zeros((tr.size, 9))]), tgt)
        for k, a in enumerate(axt):
            a.plot(tr, e_r[:, k], **REFERENCE_STYLE, label="reference")
        points.append(eta_r[:, :2])
    d_max = []
    for k, (name, r) in enumerate(runs.items()):
        col, lab = _style(name, k)
        x = np.asarray(r.x, float)
        ax.plot(x[:, 0], x[:, 1], color=col, lw=1.3, label=lab, zorder=3)
        ax.plot(x[-1, 0], x[-1, 1], "o", color=col, mec="w", mew=0.8, ms=7, zorder=6)
        points.append(x[:, :2])
        e = _errors(r, tgt)
        for j, a in enumerate(axt):
            a.plot(r.t, e[:, j], color=col, lw=1.1, label=lab)
        kmax = int(np.argmax(e[:, 3]))
        d = float((getattr(r, "metrics", None) or {}).get("d_max_m", e[kmax, 3]))
        d_max.append(d)
        axt[3].axhline(d, color=col, ls=":", lw=1.0)
        axt[3].plot(r.t[kmax], e[kmax, 3], "v", color=col, ms=7,
                    label=(f"{lab}: " if len(runs) > 1 else "") + f"d_max = {d:.2f} m")
    ax.plot(*start[:2], "s", mfc="none", mec="k", mew=1.4, ms=10, zorder=5, label="start")
    ax.plot([], [], "o", color="0.3", mec="w", ms=7, label="end")
    pts = np.vstack(points)
    if float(np.max(pts.max(axis=0) - pts.min(axis=0))) >= 1.6 * radius:
        # a trace longer than the circle frames it whole; a shorter one is zoomed in on
        pts = np.vstack([pts, tgt[:2] - radius, tgt[:2] + radius])
    _zoom(ax, pts)
    c = np.linspace(0, 2 * np.pi, 400)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]]) - tgt[:2]
    beyond = bool(np.all(np.hypot(corners[:, 0], corners[:, 1]) < radius))
    ax.plot(tgt[0] + radius * np.cos(c), tgt[1] + radius * np.sin(c), **BOUND_STYLE,
            label=f"{radius:g} m target circle" + (" (beyond the frame)" if beyond else ""))
    ax.plot(*tgt[:2], "+", color="k", ms=12, mew=1.2, zorder=4, label="target")
    ax.set(xlabel="x [m]", ylabel="y [m]",
           title=f"Task {task['name']}: path in the plane" + (" (zoomed)" if beyond else ""))
    tol = np.degrees(task["heading_tolerance_rad"])
    axt[2].axhspan(-tol, tol, color="g", alpha=0.08, label=f"±{tol:g}° tolerance")
    top = max(d_max + [1e-3])
    shown = radius <= 2.0 * top        # else the circle would squash the trace
    axt[3].axhline(radius, **BOUND_STYLE,
                   label=f"target radius {radius:g} m" + ("" if shown else " (above)"))
    axt[3].set_ylim(0, max(1.12 * top, 1.08 * radius if shown else 0.0))
    names = ("x error [m]", "y error [m]", "ψ error [deg]", "distance [m]")
    for a, n in zip(axt, names, strict=True):
        a.set_ylabel(n)
        a.grid(True, alpha=0.4)
    for a in axt[:3]:
        a.tick_params(labelbottom=False)
    axt[0].set_title("errors from the target against time")
    axt[2].legend(fontsize=7, loc="best")
    # the runs are named in the heading panel's legend; this one names the marks
    marks = [ln for ln in axt[3].get_lines() if "d_max" in ln.get_label()
             or ln.get_label().startswith("target radius")]
    axt[3].legend(handles=marks, fontsize=7, loc="center right")
    axt[3].set_xlabel("t [s]")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8, loc="best")
    fig.subplots_adjust(left=0.06, right=0.98, top=0.94, bottom=0.08, wspace=0.22)
    return save_figure(fig, path)


def plot_jets(result, path: str | Path | None = None, name: str | None = None) -> Figure:
    """What the jets were asked for and what they gave.

    Rows 1-3, per jet (columns A, B, C): thrust commanded (dashed steps) vs achieved (solid) with
    the thrust bound, on one thrust scale for the three jets; angle commanded vs achieved; angle
    rate asked for (``wrap(φ_des − φ)/τ_φ``) vs achieved [deg/s] with the rate bound. Where a
    command is beyond a bound the axis is shaded. Row 4: the wrench the controller demanded
    (``tau_des``, in {B}) against the one the jets produced (eq. 8): forces, then moment; and
    each jet's power and their sum.

    Parameters
    ----------
    result : SimulationResult
    path : path, optional
        Where to save the figure (PNG).
    name : str, optional
        The controller (default the run's own), for the colour and the title.

    Returns
    -------
    matplotlib.figure.Figure
        Axes in rows: thrust A, B, C; angle A, B, C; rate A, B, C; forces, moment, power.
    """
    d = jet_demand(result)
    wp = wrench_and_power(result)
    name = name or result.config.get("controller", "")
    fig = Figure(figsize=(14, 11))
    axes = fig.subplots(4, 3, sharex=True)
    t = d.t
    col = color(name) if name in available_controllers() else "C0"
    rate_max = math.degrees(d.phi_rate_max)
    rate_lim = math.degrees(max(1.5 * d.phi_rate_max,
                                min(float(np.abs(d.rate_demand).max()) * 1.05, math.pi / d.tau_phi)))
    for i, jet in enumerate(JETS):
        a, b, c = axes[0, i], axes[1, i], axes[2, i]
        if i:
            a.sharey(axes[0, 0])
            c.sharey(axes[2, 0])
        a.plot(t, d.thrust_actual[:, i] / 1e3, **ACHIEVED_STYLE, label="achieved")
        a.plot(t, d.thrust_command[:, i] / 1e3, color=col, **COMMAND_STYLE, label="commanded")
        a.axhline(d.J_max / 1e3, **BOUND_STYLE, label=f"{d.J_max / 1e3:g} kN bound")
        _shade(a, t, d.thrust_command[:, i] > d.J_max * (1 + BOUND_RTOL))
        a.set(title=f"jet {jet}", ylabel="thrust [kN]")
        b.plot(t, np.degrees(d.angle_actual[:, i]), **ACHIEVED_STYLE, label="achieved")
        b.plot(t, np.degrees(d.angle_command[:, i]), color=col, **COMMAND_STYLE,
               label="commanded")
        b.set(ylabel="angle [deg]")
        c.plot(t, np.degrees(d.rate_actual[:, i]), **ACHIEVED_STYLE, label="achieved")
        c.plot(t, np.degrees(d.rate_demand[:, i]), color=col, **{**COMMAND_STYLE, "drawstyle": "default"},
               label="asked for")
        c.axhline(rate_max, **BOUND_STYLE,
                  label=f"±{d.phi_rate_max:g} rad/s = ±{rate_max:.1f}°/s bound")
        c.axhline(-rate_max, **BOUND_STYLE)
        _shade(c, t, np.abs(d.rate_demand[:, i]) > d.phi_rate_max * (1 + BOUND_RTOL))
        c.set(ylabel="angle rate [deg/s]")
    thrust_top = max(float(np.nanmax(d.thrust_command)), float(d.thrust_actual.max()), d.J_max)
    axes[0, 0].set_ylim(0, min(thrust_top, 3 * d.J_max) / 1e3 * 1.06)
    axes[2, 0].set_ylim(-rate_lim, rate_lim)
    _wrench_row(axes[3], wp, col)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.4)
    for ax in axes[3]:
        ax.set_xlabel("t [s]")
    for row in range(3):
        axes[row, 0].legend(fontsize=7, loc="upper right")
    shown = label(name) if name in available_controllers() else name
    fig.suptitle(f"{shown}: what the jets were asked for and what they gave "
                 "(shaded: command beyond a bound)")
    fig.tight_layout()
    return save_figure(fig, path)


def _wrench_row(axes, wp, col) -> None:
    """Demanded (dashed, the controller's colour shades) against produced (solid) forces and
    moment, and the power per jet with the sum."""
    af, am, ap = axes
    t = wp.t
    has_demand = bool(np.isfinite(wp.demanded).any())
    for k, (comp, c) in enumerate((("F_x", "C0"), ("F_y", "C1"))):
        af.plot(t, wp.achieved[:, k] / 1e3, color=c, lw=1.6, alpha=0.6, label=f"${comp}$ produced")
        if has_demand:
            af.plot(t, wp.demanded[:, k] / 1e3, color=c, ls="--", lw=1.0, zorder=3,
                    label=f"${comp}$ demanded")
    am.plot(t, wp.achieved[:, 2] / 1e3, color="C2", lw=1.6, alpha=0.6, label="$M_z$ produced")
    if has_demand:
        am.plot(t, wp.demanded[:, 2] / 1e3, color="C2", ls="--", lw=1.0, zorder=3,
                label="$M_z$ demanded")
    why = "" if has_demand else " (no demanded wrench reported)"
    af.set(ylabel="force in {B} [kN]", title="generalized force: demanded vs produced" + why)
    am.set(ylabel="moment [kN m]", title="moment: demanded vs produced" + why)
    for i, jet in enumerate(JETS):
        ap.plot(t, wp.power[:, i] / 1e3, lw=0.9, color=f"C{i + 3}", label=f"jet {jet}")
    ap.plot(t, wp.power.sum(axis=1) / 1e3, color="k", lw=1.4, label="total")
    ap.set(ylabel="power [kW]", title=f"jets' power ({Path(wp.power_curve).name})")
    ap.set_ylim(bottom=0)
    for a in axes:
        a.legend(fontsize=7, loc="upper right", ncol=2)


def _shade(ax, t, mask) -> None:
    """Shade the time spans where ``mask`` holds."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    for k0, k1 in zip(edges[0::2], edges[1::2], strict=True):
        t0 = t[k0]
        t1 = t[min(k1, t.size - 1)]
        ax.axvspan(t0, max(t1, t0 + 1e-9), color="orange", alpha=0.25, lw=0)


__all__ = ["ACHIEVED_STYLE", "BOUND_STYLE", "COMMAND_STYLE", "REFERENCE_STYLE", "plot_jets",
           "plot_paths", "reference_of"]
