"""Figures of the notebooks (``notebooks/``), from the comparisons (:mod:`sim.study.notebooks.controller_runs`),
jet demands (:mod:`sim.study.jet_demand`) and sweeps (:mod:`sim.study.notebooks.sweep`) of the studies.

Figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``: they
do not depend on the backend (the tests run with ``MPLBACKEND=Agg``), are never shown twice, and
are freed when dropped. :func:`show` renders one to a PNG image that a notebook displays.
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.figure import Figure
from scipy.integrate import cumulative_trapezoid

from model import JETS
from ocp.registry import color, label

from ...tasks import get_task
from .controller_runs import Comparison
from ..jet_demand import jet_demand
from ..run_figures import BOUND_STYLE
from .nmpc_bench import BENCH_LABELS, BENCH_SECTIONS, BENCH_VARIANTS
from .sweep import Sweep, sweep_stats



def png_bytes(fig: Figure, dpi: int = 90) -> bytes:
    """``fig`` as PNG bytes (for saving or tests)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def show(fig: Figure, dpi: int = 90):
    """Render ``fig`` to a PNG :class:`IPython.display.Image` (what a notebook cell returns)."""
    from IPython.display import Image  # optional: only where a notebook kernel runs

    return Image(data=png_bytes(fig, dpi), format="png")


def plot_parasitic(comp: Comparison) -> Figure:
    """Parasitic thrust ``J |sin(φ − φ_des)|`` of every jet vs time for every run of ``comp``,
    and its running integral (the impulse spent off the commanded direction)."""
    fig = Figure(figsize=(14, 3.8))
    axes = fig.subplots(1, 4)
    for name, r in comp.results.items():
        d = jet_demand(r)
        for i, jet in enumerate(JETS):
            axes[i].plot(d.t, d.parasitic[:, i] / 1e3, color=color(name), lw=0.8,
                         label=label(name))
            axes[i].set(title=f"jet {jet}", xlabel="t [s]", ylabel="parasitic thrust [kN]")
        cum = cumulative_trapezoid(d.parasitic.sum(axis=1), d.t, initial=0.0)
        axes[3].plot(d.t, cum / 1e3, color=color(name), lw=1.2, label=label(name))
    axes[3].set(title="running integral, all jets", xlabel="t [s]", ylabel="impulse [kN s]")
    for a in axes:
        a.grid(True, alpha=0.4)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Task {comp.task}: thrust normal to the commanded direction (Sec. III)")
    fig.tight_layout()
    return fig


def plot_step_times(times: dict, period_s: float, title: str = "NMPC compute time per step"
                    ) -> Figure:
    """Histogram (log time axis) of controller step times per variant, with the control period.

    Parameters
    ----------
    times : dict
        Variant name -> step times [s] (array).
    period_s : float
        Control period [s], drawn as a vertical line.
    """
    fig = Figure(figsize=(9, 4.2))
    ax = fig.subplots()
    allv = np.concatenate([np.asarray(v, float)[np.isfinite(v)] for v in times.values()]
                          + [np.array([period_s])])
    lo = max(float(allv[allv > 0].min()) / 1.5, 1e-5)
    hi = max(float(allv.max()) * 1.5, period_s * 1.5)
    bins = np.logspace(math.log10(lo), math.log10(hi), 60)
    palette = ["tab:red", "tab:gray", "tab:blue", "tab:orange", "tab:green"]
    for k, (name, v) in enumerate(times.items()):
        v = np.asarray(v, float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=bins, alpha=0.55, color=palette[k % len(palette)],
                label=f"{name} (median {1e3 * np.median(v):.3g} ms)" if v.size else name)
    ax.axvline(period_s, **BOUND_STYLE, label=f"control period {period_s:g} s")
    ax.set_xscale("log")
    ax.set(xlabel="compute time per step [s]", ylabel="steps", title=title)
    ax.grid(True, alpha=0.4, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


SWEEP_LABELS = {"E_J": ("energy E [MJ]", 1e-6), "G": ("accuracy G [m s]", 1.0),
                "PI": ("PI = (E/T)(G/T) [W m]", 1.0), "d_max_m": ("d_max [m]", 1.0),
                "final_error_m": ("final error [m]", 1.0)}


def plot_mass_sweep(sweep: Sweep, task: str, keys=("E_J", "G", "PI")) -> Figure:
    """``keys`` against the plant's mass increase for every controller of ``sweep``: the mean
    over seeds with ± one standard deviation, and each seed's run as a dot."""
    fig = Figure(figsize=(4.6 * len(keys), 4.0))
    axes = np.atleast_1d(fig.subplots(1, len(keys)))
    ctrls = [c for c in sweep.controllers if sweep.select(task, c)]
    for k, key in enumerate(keys):
        ax = axes[k]
        ylabel, scale = SWEEP_LABELS.get(key, (key, 1.0))
        for j, c in enumerate(ctrls):
            st = sweep_stats(sweep, task, c, key)
            x = 100 * st["mass_increase"] + (j - (len(ctrls) - 1) / 2) * 0.8   # side by side
            ax.errorbar(x, st["mean"] * scale, yerr=st["std"] * scale, color=color(c),
                        marker="o", ms=4, capsize=3, lw=1.2, label=label(c))
            for xi, vals in zip(x, st["values"], strict=True):
                ax.plot(np.full(vals.size, xi), vals * scale, ".", color=color(c), alpha=0.35,
                        ms=4)
        ax.set(xlabel="plant mass increase [%]", ylabel=ylabel)
        ax.grid(True, alpha=0.4)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Task {task}: robustness to the plant's mass (controllers keep the nominal "
                 "model); mean ± std over seeds, dots: single seeds")
    fig.tight_layout()
    return fig


def plot_seed_sweep(sweep: Sweep, task: str, mass_increase: float = 0.0,
                    keys=("E_J", "G", "PI")) -> Figure:
    """Per-seed ``keys`` of every controller at one plant mass: the spread of the sea's seed."""
    fig = Figure(figsize=(4.6 * len(keys), 4.0))
    axes = np.atleast_1d(fig.subplots(1, len(keys)))
    ctrls = [c for c in sweep.controllers if sweep.select(task, c, mass_increase)]
    for k, key in enumerate(keys):
        ax = axes[k]
        ylabel, scale = SWEEP_LABELS.get(key, (key, 1.0))
        for j, c in enumerate(ctrls):
            rows = [r for r in sweep.select(task, c, mass_increase) if r[key] is not None]
            v = np.array([float(r[key]) for r in rows]) * scale
            jitter = np.linspace(-0.15, 0.15, v.size) if v.size > 1 else np.zeros(v.size)
            ax.plot(j + jitter, v, "o", color=color(c), alpha=0.7, ms=5)
            if v.size:
                ax.hlines(v.mean(), j - 0.3, j + 0.3, color=color(c), lw=2)
        ax.set_xticks(range(len(ctrls)), [label(c) for c in ctrls], rotation=15, fontsize=8)
        ax.set(ylabel=ylabel)
        ax.grid(True, alpha=0.4, axis="y")
    fig.suptitle(f"Task {task}, plant mass +{100 * mass_increase:.0f} %: one dot per sea seed, "
                 "bar: mean")
    fig.tight_layout()
    return fig


def plot_solver_bench(data: dict, period_s: float = 1.0) -> Figure:
    """Per-step solve time of every variant of the solver benchmark (median bar, p90 and max
    markers, log axis) for the benchmark OCP and the project's NMPC, with the control period."""
    sections = [s for s in BENCH_SECTIONS if isinstance(data.get(s), dict)]
    n_rows = sum(len(data[s]) for s in sections)
    fig = Figure(figsize=(11, 1.5 + 0.4 * n_rows + 0.6 * len(sections)))
    axes = np.atleast_1d(fig.subplots(max(len(sections), 1), 1, sharex=True))
    for ax, sec in zip(axes, sections, strict=False):
        order = list(BENCH_VARIANTS) + [v for v in data[sec] if v not in BENCH_VARIANTS]
        entries = [(v, data[sec][v]) for v in order
                   if isinstance(data[sec].get(v), dict) and data[sec][v].get("median_ms")]
        y = np.arange(len(entries))
        med = np.array([e["median_ms"] for _, e in entries]) / 1e3
        ax.barh(y, med, color="tab:blue", alpha=0.6, label="median")
        ax.plot([e.get("p90_ms", np.nan) / 1e3 for _, e in entries], y, "k|", ms=14, label="p90")
        ax.plot([e.get("max_ms", np.nan) / 1e3 for _, e in entries], y, "rx", ms=7, label="max")
        ax.set_yticks(y, [BENCH_LABELS.get(v, v) for v, _ in entries], fontsize=8)
        ax.axvline(period_s, **BOUND_STYLE, label=f"control period {period_s:g} s")
        ax.set_xscale("log")
        ax.set_title(BENCH_SECTIONS[sec], fontsize=10)
        ax.grid(True, alpha=0.4, which="both", axis="x")
    axes[0].legend(fontsize=8, loc="lower right")
    axes[-1].set_xlabel("solve time per closed-loop step [s]")
    fig.tight_layout()
    return fig


def plot_solve_calls(rows: list) -> Figure:
    """Time of one solve, in memory against generated C, per solver and start.

    Parameters
    ----------
    rows : list of dict
        Each with ``label`` (e.g. ``"sqp, warm"``), ``reference_ms`` (in memory) and
        ``other_ms`` (generated), as :func:`sim.study.notebooks.nmpc_solvers.compare_functions` gives them.
    """
    fig = Figure(figsize=(9, 1.2 + 0.55 * max(len(rows), 1)))
    ax = fig.subplots()
    y = np.arange(len(rows))
    ax.barh(y + 0.2, [r["reference_ms"] for r in rows], height=0.4, color="tab:gray",
            label="in-memory CasADi")
    ax.barh(y - 0.2, [r["other_ms"] for r in rows], height=0.4, color="tab:red",
            label="generated C (casadi.external)")
    ax.set_yticks(y, [r["label"] for r in rows], fontsize=8)
    ax.set_xscale("log")
    ax.set(xlabel="time of one solve [ms]", title="the NMPC's OCP: one solve on the same inputs")
    ax.grid(True, alpha=0.4, which="both", axis="x")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


__all__ = ["png_bytes", "plot_mass_sweep", "plot_parasitic",
           "plot_seed_sweep", "plot_solve_calls", "plot_solver_bench", "plot_step_times", "show"]
