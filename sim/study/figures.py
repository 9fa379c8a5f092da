"""A run's figures, like the paper's Figs. 9-20: the path in the plane with the target circle
and the heading against time; the jets' thrusts and angles against time with their bounds
(``vereniki run --plot`` and the figures of a campaign's report, :func:`make_figures`).

Figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``, so
they do not depend on the backend and are freed when dropped.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure

from model import JETS
from ocp.registry import label

from .plan import CampaignResult


def _label(result) -> str:
    return f"{result.config['controller']} - task {result.config['task']['name']}"


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_path(results, path: str | Path | None = None, labels=None) -> Figure:
    """Path in the plane (with the 5 m target circle) and heading vs time, for one or more runs.

    Parameters
    ----------
    results : SimulationResult or list of them
    path : path, optional
        Where to save the figure (PNG).
    labels : list of str, optional
        Legend entries (default controller and task of each run).
    """
    results = results if isinstance(results, (list, tuple)) else [results]
    labels = labels or [_label(r) for r in results]
    fig = Figure(figsize=(11, 4.5))
    ax, axh = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.4]})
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
    return _save(fig, path)


def plot_jets(result, path: str | Path | None = None) -> Figure:
    """Commanded and actual thrust and angle of each jet vs time, with the bounds.

    Parameters
    ----------
    result : SimulationResult
    path : path, optional
        Where to save the figure (PNG).
    """
    p = result.config["params"]
    fig = Figure(figsize=(13, 8))
    axes = fig.subplots(3, 3, sharex=True)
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
    return _save(fig, path)


# --------------------------------------------------------------------------------------------
# The figures of a campaign's report
# --------------------------------------------------------------------------------------------

def _load_series(npz_path: str, config: dict):
    with np.load(npz_path) as z:
        x = z["x"].astype(float)
        xdot = np.full_like(x, np.nan)          # only the angle rates are kept (plot_jets)
        xdot[:, 9:12] = z["phi_rate"]
        return SimpleNamespace(t=z["t"].astype(float), x=x, u=z["u"].astype(float), xdot=xdot,
                               config=config)


def _render(job: tuple) -> str:
    """One figure: ``(kind, [(npz, config), ...], labels, out_path)``; runs in a worker."""
    kind, runs, labels, out_path = job
    results = [_load_series(p, c) for p, c in runs]
    if kind == "jets":
        plot_jets(results[0], out_path)
    else:
        plot_path(results if len(results) > 1 else results[0], out_path, labels=labels)
    return out_path


def make_figures(result: CampaignResult, metrics: dict, out_dir: Path, jobs: int | None = None
                 ) -> dict:
    """Per task and controller: path (with target circle, heading) and jets, like Figs. 9-20,
    from the first seed's nominal run; and all controllers' paths together per task. Rendered
    by ``jobs`` processes (default every core; about 1 s of CPU per figure)."""
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures: dict = {}
    jobs_list = []
    for task, sec in metrics["performance"].items():
        together, labels = [], []
        for c, cell in sec.items():
            if not cell.get("available") or not cell.get("run_keys"):
                continue
            k = cell["run_keys"][0]
            rec, spec = result.records.get(k), result.specs.get(k)
            if rec is None or spec is None or rec.get("config") is None:
                continue
            npz = result.store.npz_path(spec)
            if not npz.exists():
                continue
            run = (str(npz), rec["config"])
            stem = f"task{task}_{c.replace('+', 'plus')}"
            p_path, p_jets = fig_dir / f"{stem}_path.png", fig_dir / f"{stem}_jets.png"
            jobs_list += [("path", [run], [label(c)], str(p_path)),
                          ("jets", [run], [label(c)], str(p_jets))]
            figures.setdefault(task, {})[c] = {"path": str(p_path.relative_to(out_dir)),
                                               "jets": str(p_jets.relative_to(out_dir))}
            together.append(run)
            labels.append(label(c))
        if len(together) > 1:
            p = fig_dir / f"task{task}_all_paths.png"
            jobs_list.append(("path", together, labels, str(p)))
            figures.setdefault(task, {})["_all"] = {"path": str(p.relative_to(out_dir))}
    n = min(len(jobs_list), jobs or os.cpu_count() or 1)
    if n > 1:
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        with ProcessPoolExecutor(n, mp_context=ctx) as ex:
            list(ex.map(_render, jobs_list))
    else:
        for job in jobs_list:
            _render(job)
    return figures


# --------------------------------------------------------------------------------------------

__all__ = ["make_figures", "plot_jets", "plot_path"]
