"""A run's figures, like the paper's Figs. 9-20, for ``vereniki run``, a campaign's report and the
notebooks alike: the path in the plane with the target circle and the heading against time
(:func:`plot_paths`, one run or several), and the jets' commanded and achieved thrust, angle and
angle rate with their bounds (:func:`plot_jets`).

Figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``: they do
not depend on the backend and are freed when dropped. A ``path`` saves them through
:func:`sim.io.save_figure` (atomic, with the user's umask).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from model import JETS
from ocp.registry import available_controllers, color, label

from ..io import save_figure
from ..tasks import get_task
from .jet_demand import BOUND_RTOL, jet_demand

BOUND_STYLE = {"color": "k", "ls": "--", "lw": 1.0}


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


def plot_paths(results, path: str | Path | None = None, labels=None) -> Figure:
    """Plane paths of every run with the target circle, and the heading vs time with the heading
    tolerance.

    Parameters
    ----------
    results : SimulationResult, list of them, or dict controller name -> SimulationResult
    path : path, optional
        Where to save the figure (PNG).
    labels : list of str, optional
        Legend entries of a list of runs (default controller and task of each run).
    """
    runs = _named(results, labels)
    task = _task_of(next(iter(runs.values())))
    fig = Figure(figsize=(12, 4.8))
    ax, axh = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.5]})
    tgt = np.asarray(task["eta_target"], float)
    radius = task["target_radius_m"]
    c = np.linspace(0, 2 * np.pi, 200)
    ax.plot(tgt[0] + radius * np.cos(c), tgt[1] + radius * np.sin(c), **BOUND_STYLE,
            label=f"{radius:g} m target circle")
    for k, (name, r) in enumerate(runs.items()):
        col, lab = _style(name, k)
        ax.plot(r.x[:, 0], r.x[:, 1], color=col, lw=1.3, label=lab)
        ax.plot(r.x[-1, 0], r.x[-1, 1], "o", color=col, ms=5)
        axh.plot(r.t, np.degrees(r.x[:, 2]), color=col, lw=1.2, label=lab)
    ax.plot(*np.asarray(task["eta_start"], float)[:2], "ks", ms=5, label="start")
    tol = np.degrees(task["heading_tolerance_rad"])
    axh.axhspan(np.degrees(tgt[2]) - tol, np.degrees(tgt[2]) + tol, color="g", alpha=0.1,
                label=f"±{tol:g}° tolerance")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"Task {task['name']}: path in the plane")
    ax.set_aspect("equal", adjustable="datalim")
    axh.set(xlabel="t [s]", ylabel="heading ψ [deg]", title="heading")
    for a in (ax, axh):
        a.grid(True, alpha=0.4)
        a.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_jets(result, path: str | Path | None = None, name: str | None = None) -> Figure:
    """Per jet (columns A, B, C): thrust commanded vs achieved with the thrust bound, angle
    commanded vs achieved, and angle rate asked for (``wrap(φ_des − φ)/τ_φ``) vs achieved with
    the rate bounds. Where a command is beyond a bound the axis is shaded.

    Parameters
    ----------
    result : SimulationResult
    path : path, optional
        Where to save the figure (PNG).
    name : str, optional
        The controller (default the run's own), for the colour and the title.
    """
    d = jet_demand(result)
    name = name or result.config.get("controller", "")
    fig = Figure(figsize=(13, 8))
    axes = fig.subplots(3, 3, sharex=True)
    t = d.t
    col = color(name) if name in available_controllers() else "C0"
    for i, jet in enumerate(JETS):
        a, b, c = axes[0, i], axes[1, i], axes[2, i]
        # commands are held over the control period: drawn as steps
        a.plot(t, d.thrust_command[:, i] / 1e3, color=col, lw=0.9, alpha=0.8, label="commanded",
               drawstyle="steps-post")
        a.plot(t, d.thrust_actual[:, i] / 1e3, color="k", lw=1.0, label="achieved")
        a.axhline(d.J_max / 1e3, **BOUND_STYLE, label=f"{d.J_max / 1e3:g} kN bound")
        _shade(a, t, d.thrust_command[:, i] > d.J_max * (1 + BOUND_RTOL))
        a.set(title=f"jet {jet}", ylabel="thrust [kN]")
        a.set_ylim(bottom=0)
        b.plot(t, np.degrees(d.angle_command[:, i]), color=col, lw=0.9, alpha=0.8,
               label="commanded", drawstyle="steps-post")
        b.plot(t, np.degrees(d.angle_actual[:, i]), color="k", lw=1.0, label="achieved")
        b.set(ylabel="angle [deg]")
        c.plot(t, d.rate_demand[:, i], color=col, lw=0.9, alpha=0.8, label="asked for")
        c.plot(t, d.rate_actual[:, i], color="k", lw=1.0, label="achieved")
        for s in (-1, 1):
            c.axhline(s * d.phi_rate_max, **BOUND_STYLE)
        _shade(c, t, np.abs(d.rate_demand[:, i]) > d.phi_rate_max * (1 + BOUND_RTOL))
        lim = max(1.5 * d.phi_rate_max, min(float(np.abs(d.rate_demand[:, i]).max()) * 1.05,
                                            math.pi / d.tau_phi))
        c.set(ylabel="angle rate [rad/s]", xlabel="t [s]", ylim=(-lim, lim))
        for ax in (a, b, c):
            ax.grid(True, alpha=0.4)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[1, 0].legend(fontsize=8, loc="upper right")
    axes[2, 0].legend(fontsize=8, loc="upper right")
    shown = label(name) if name in available_controllers() else name
    fig.suptitle(f"{shown}: what the jets were asked for and what they gave "
                 "(shaded: command beyond a bound)")
    fig.tight_layout()
    return save_figure(fig, path)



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


__all__ = ["BOUND_STYLE", "plot_jets", "plot_paths"]
