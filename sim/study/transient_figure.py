"""The failure transient of runs in which a jet fails (:mod:`sim.transient`): the distance from
the target and the heading error against time around the failure, per controller, with the
failure and the moment the controller was told marked and the footprint drawn."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..io import save_figure
from ..metrics import pose_errors
from .run_figures import _named, _style, _task_of

#: The failure (solid) and the detection (dotted) lines: the same for every controller.
FAILURE_STYLE = {"color": "tab:red", "ls": "-", "lw": 1.2}
DETECTION_STYLE = {"color": "tab:red", "ls": ":", "lw": 1.4}
FOOTPRINT_STYLE = {"color": "0.3", "ls": "--", "lw": 1.2}


def failure_times(result) -> tuple[float, float | None]:
    """``(t_f, t_detect)`` [s] of a run with a jet failing during it (its ``config["fault"]``).

    Raises
    ------
    ValueError
        When the run had no failure during it (none, or one from the start).
    """
    fault = (result.config or {}).get("fault") or {}
    at = float(fault.get("at", 0.0) or 0.0)
    if at <= 0.0:
        raise ValueError(f"result={result.config.get('controller')!r} has no jet failing during "
                         "the run (config['fault']['at'] > 0); run it with "
                         "fault=JetFailure(jet, at=t_f)")
    return at, at + float(fault.get("detected_after", 0.0))


def plot_transient(results, path: str | Path | None = None, labels=None,
                   before_s: float = 30.0, radius_m: float | None = None,
                   heading_tolerance_deg: float | None = None) -> Figure:
    """Distance from the target [m] and heading error [deg] against time from ``before_s``
    seconds before the (first) failure to the end, per run.

    Parameters
    ----------
    results : SimulationResult, list of them, or dict name -> SimulationResult
        Runs with a jet failing during them.
    path : path, optional
        Where to save the figure.
    labels : list of str, optional
        Legend entries of a list of runs.
    before_s : float
        Intact time shown before the failure [s].
    radius_m, heading_tolerance_deg : float, optional
        The footprint drawn (default the task's target circle and heading tolerance).

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0 the distance, 1 the heading error (shared time axis).
    """
    runs = _named(results, labels)
    task = _task_of(next(iter(runs.values())))
    radius = radius_m if radius_m is not None else task["target_radius_m"]
    tol = (heading_tolerance_deg if heading_tolerance_deg is not None
           else math.degrees(task["heading_tolerance_rad"]))
    tgt = np.asarray(task["eta_target"], float)
    fig = Figure(figsize=(10.0, 6.4))
    ax_r, ax_h = fig.subplots(2, 1, sharex=True)
    times = {name: failure_times(r) for name, r in runs.items()}
    t0 = min(tf for tf, _ in times.values()) - before_s
    for k, (name, r) in enumerate(runs.items()):
        c, lab = _style(name, k)
        t = np.asarray(r.t, float)
        keep = t >= t0
        x = np.asarray(r.x, float)[keep]
        d, psi_e = pose_errors(x, tgt)
        ax_r.plot(t[keep], d, color=c, lw=1.4, label=lab)
        ax_h.plot(t[keep], np.degrees(psi_e), color=c, lw=1.4, label=lab)
    for tf, td in sorted(set(times.values())):
        for ax in (ax_r, ax_h):
            ax.axvline(tf, label=f"jet fails, {tf:g} s" if ax is ax_r else None, **FAILURE_STYLE)
            ax.axvline(td, label=f"controller told, {td:g} s" if ax is ax_r else None,
                       **DETECTION_STYLE)
    ax_r.axhline(radius, label=f"footprint {radius:g} m", **FOOTPRINT_STYLE)
    ax_h.axhline(tol, label=f"heading tolerance +-{tol:g} deg", **FOOTPRINT_STYLE)
    ax_h.axhline(-tol, **FOOTPRINT_STYLE)
    ax_r.set_ylim(bottom=0.0)
    ax_r.set_ylabel("distance from the target [m]")
    ax_h.set_ylabel("heading error [deg]")
    ax_h.set_xlabel("time [s]")
    ax_r.set_title("after a single jet failure: the transient")
    ax_r.legend(loc="upper right", fontsize=8)
    ax_h.legend(loc="upper right", fontsize=8)
    for ax in (ax_r, ax_h):
        ax.grid(alpha=0.3)
    if path is not None:
        save_figure(fig, path)
    return fig
