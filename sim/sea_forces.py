"""The sea's forces on Vereniki at rest, their sizes and a figure like the paper's Fig. 3.

The forces come from the model, never from here: the current drag and the wave force from
:attr:`model.Platform.morison` (eq. 2-3) fed with the environment's water velocity and
acceleration at the cylinders, the wind from :class:`model.wind.WindLoad`.

* current drag: Morison with the current alone;
* wave force: Morison with current plus waves, minus the current drag (so it includes the
  waves' share of the quadratic drag, which has a small mean along the current);
* wind: the wind wrench.

All wrenches are about G in {B} at the task's start pose, the platform at rest.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from model import Platform, VerenikiParams

from .environment import SeaConfig, SeaEnvironment
from .io import save_figure
from .tasks import Task, get_task

SOURCES = ("wind", "waves", "current", "total")


def rest_forces(task: Task | str = "A", config: SeaConfig | None = None, seed: int | None = 0,
                duration: float = 600.0, dt: float = 0.1,
                params: VerenikiParams | None = None) -> dict:
    """Disturbance time series on the platform held at rest at the task's start pose.

    Returns
    -------
    dict
        ``t`` (n,) [s]; ``current_speed``, ``wind_speed`` (n,) [m/s]; ``wave_elevation`` (n,)
        at G [m]; ``tau_wind``, ``tau_waves``, ``tau_current``, ``tau_total`` (3, n) [N, N, N m]
        in {B}; ``environment`` (the :class:`SeaEnvironment`, reset with ``seed``); ``task``
        (name) and ``psi`` (the heading [rad]).
    """
    task = get_task(task) if isinstance(task, str) else task
    params = params if params is not None else VerenikiParams()
    platform = Platform(params)
    env = SeaEnvironment(config, task=task, params=params)
    env.reset(seed)
    x = platform.initial_state(task.eta_start)
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    n = t.size
    W = env.sample(t, x)
    Vc, bc = env.current.at(t)
    c, s = math.cos(x[2]), math.sin(x[2])
    Rt = np.array([[c, s], [-s, c]])                                   # {I} -> {B}

    def body(rows):                                                    # (6, n) -> (2, 3n)
        v = rows.reshape(3, 2, n)                                      # corner, xy, time
        vb = np.einsum("ij,kjt->ikt", Rt, v)                           # xy_b, corner, time
        return vb.transpose(0, 2, 1).reshape(2, 3 * n)                 # columns: t-major

    mor = platform.morison.map(n)
    nu0 = np.zeros((3, 1))
    Wc = np.zeros((6, n))
    Wc[0::2] = Vc * np.cos(bc)
    Wc[1::2] = Vc * np.sin(bc)
    tau_c = np.asarray(mor(nu0, body(Wc), np.zeros((2, 3 * n)))[0])
    tau_h = np.asarray(mor(nu0, body(W[0:6]), body(W[6:12]))[0])
    tau_w = W[12:15]
    return {
        "t": t, "current_speed": Vc, "wind_speed": env.wind_speed(t),
        "wave_elevation": env.waves.elevation(t, x[0:2].reshape(1, 2))[0],
        "tau_wind": tau_w, "tau_waves": tau_h - tau_c, "tau_current": tau_c,
        "tau_total": tau_h + tau_w, "environment": env, "task": task.name, "psi": float(x[2]),
    }


def force_sizes(series: dict) -> dict:
    """Size of each source's wrench: its mean push, RMS and peak of force and moment.

    Returns ``{source: {"F_push_mean_N", "F_rms_N", "F_peak_N", "N_rms_Nm", "N_peak_Nm"}}``
    where ``F = sqrt(X^2 + Y^2)`` and the push is the mean force component along the direction
    the source pushes towards (for ``total``: the current's direction).
    """
    env = series["environment"]
    psi = series["psi"]
    out = {}
    for src in SOURCES:
        tau = series[f"tau_{src}"]
        beta = env.directions["current" if src == "total" else src] - psi     # in {B}
        F = np.hypot(tau[0], tau[1])
        push = tau[0] * math.cos(beta) + tau[1] * math.sin(beta)
        out[src] = {"F_push_mean_N": float(np.mean(push)),
                    "F_rms_N": float(np.sqrt(np.mean(F**2))), "F_peak_N": float(np.max(F)),
                    "N_rms_Nm": float(np.sqrt(np.mean(tau[2] ** 2))),
                    "N_peak_Nm": float(np.max(np.abs(tau[2])))}
    return out


def format_sizes(sizes: dict, params: VerenikiParams | None = None) -> str:
    """A small table of :func:`force_sizes` next to the jets' capacity."""
    params = params if params is not None else VerenikiParams()
    lines = [f"{'source':<8} {'mean push':>10} {'RMS |F|':>9} {'peak |F|':>9} {'RMS |N|':>10} "
             f"{'peak |N|':>10}",
             f"{'':<8} {'[kN]':>10} {'[kN]':>9} {'[kN]':>9} {'[kN m]':>10} {'[kN m]':>10}"]
    for src, s in sizes.items():
        lines.append(f"{src:<8} {s['F_push_mean_N'] / 1e3:10.2f} {s['F_rms_N'] / 1e3:9.2f} "
                     f"{s['F_peak_N'] / 1e3:9.2f} {s['N_rms_Nm'] / 1e3:10.1f} "
                     f"{s['N_peak_Nm'] / 1e3:10.1f}")
    lines.append(f"jet capacity: 3 x {params.J_max / 1e3:g} kN = {params.jet_capacity / 1e3:g} kN")
    return "\n".join(lines)


def plot_disturbances(series: dict, path: str | Path | None = None):
    """Figure like the paper's Fig. 3: wind and wave forces, current drag and speeds vs time.

    A :class:`matplotlib.figure.Figure` built without ``pyplot`` (no backend, no global state),
    written to ``path`` when given.
    """
    t = series["t"]
    fig = Figure(figsize=(11, 10))
    axes = fig.subplots(4, 1, sharex=True)
    ax = axes[0]
    ax.plot(t, series["wind_speed"], label="wind speed [m/s]")
    ax.set_ylabel("wind [m/s]")
    ax2 = ax.twinx()
    ax2.plot(t, series["current_speed"], color="C3", label="current speed [m/s]")
    ax2.set_ylabel("current [m/s]", color="C3")
    ax.set_title(f"sea at rest, task {series['task']} start pose (forces in {{B}})")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="upper right", fontsize=8)
    for ax, key, title in ((axes[1], "tau_wind", "wind"), (axes[2], "tau_waves", "waves"),
                           (axes[3], "tau_current", "current drag")):
        tau = series[key]
        ax.plot(t, tau[0] / 1e3, lw=0.8, label="X [kN]")
        ax.plot(t, tau[1] / 1e3, lw=0.8, label="Y [kN]")
        ax.set_ylabel(f"{title} force [kN]")
        axm = ax.twinx()
        axm.plot(t, tau[2] / 1e3, color="C2", lw=0.6, alpha=0.8, label="N [kN m]")
        axm.set_ylabel("moment [kN m]", color="C2")
        lim = max(1.0, 1.05 * float(np.max(np.abs(tau[2]))) / 1e3)   # no zoom on round-off
        axm.set_ylim(-lim, lim)
        ax.legend(loc="upper left", fontsize=8)
        axm.legend(loc="upper right", fontsize=8)
        ax.grid(True)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return save_figure(fig, path)
