"""Figures like the paper's Figs. 9-20: the path in the plane with the target circle and the
heading against time; the jets' thrusts and angles against time with their bounds."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from model import JETS  # noqa: E402


def _label(result) -> str:
    return f"{result.config['controller']} - task {result.config['task']['name']}"


def plot_path(results, path: str | Path | None = None, labels=None):
    """Path in the plane (with the 5 m target circle) and heading vs time, for one or more runs."""
    results = results if isinstance(results, (list, tuple)) else [results]
    labels = labels or [_label(r) for r in results]
    fig, (ax, axh) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [1, 1.4]})
    task = results[0].config["task"]
    tgt = task["eta_target"]
    circ = np.linspace(0, 2 * np.pi, 200)
    ax.plot(tgt[0] + task["target_radius_m"] * np.cos(circ),
            tgt[1] + task["target_radius_m"] * np.sin(circ), "k--", lw=1, label="target circle")
    for r, lab in zip(results, labels, strict=True):
        ax.plot(r.x[:, 0], r.x[:, 1], label=lab)
        ax.plot(r.x[0, 0], r.x[0, 1], "o", color=ax.lines[-1].get_color())
        axh.plot(r.t, np.degrees(r.x[:, 2]), label=lab)
    tol = np.degrees(task["heading_tolerance_rad"])
    axh.axhspan(np.degrees(tgt[2]) - tol, np.degrees(tgt[2]) + tol, color="g", alpha=0.1,
                label="heading tolerance")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="path in the plane", aspect="equal")
    axh.set(xlabel="t [s]", ylabel="heading psi [deg]", title="heading")
    ax.grid(True)
    axh.grid(True)
    ax.legend(fontsize=8)
    axh.legend(fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def plot_jets(result, path: str | Path | None = None):
    """Commanded and actual thrust and angle of each jet vs time, with the bounds."""
    p = result.config["params"]
    fig, axes = plt.subplots(3, 3, figsize=(13, 8), sharex=True)
    t = result.t
    for i, jet in enumerate(JETS):
        a = axes[0, i]
        a.plot(t, result.u[:, i] / 1e3, lw=0.8, alpha=0.7, label="commanded")
        a.plot(t, result.x[:, 6 + i] / 1e3, lw=1.2, label="actual")
        a.axhline(p["J_max"] / 1e3, color="r", ls="--", lw=1, label="20 kN bound")
        a.set(title=f"jet {jet}", ylabel="thrust [kN]")
        a.set_ylim(bottom=0)
        b = axes[1, i]
        b.plot(t, np.degrees(np.mod(result.u[:, 3 + i], 2 * np.pi)), lw=0.8, alpha=0.7,
               label="commanded")
        b.plot(t, np.degrees(np.mod(result.x[:, 9 + i], 2 * np.pi)), lw=1.2, label="actual")
        b.set(ylabel="angle [deg]")
        c = axes[2, i]
        c.plot(t, result.xdot[:, 9 + i], lw=1)
        for s in (-1, 1):
            c.axhline(s * p["phi_rate_max"], color="r", ls="--", lw=1)
        c.set(ylabel="angle rate [rad/s]", xlabel="t [s]")
        for ax in (a, b, c):
            ax.grid(True)
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle(f"jets - {_label(result)}")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
