"""Plant-mass and seed sweeps for the notebooks: every (task, controller, mass increase, seed)
run through the evaluation campaign (:func:`sim.study.engine.campaign.run_campaign`, its ``robustness``
study), one row of metrics per run (:class:`Sweep`), statistics over the seeds
(:func:`sweep_stats`) and their table (:func:`sweep_table`).
"""

from __future__ import annotations

import math
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model.validation import check_int
from ocp.registry import label

from ..engine.campaign import CampaignConfig, run_campaign
from ..tables import markdown_table

SWEEP_KEYS = ("E_J", "G", "PI", "d_max_m", "final_error_m", "in_target_at_end")


@dataclass
class Sweep:
    """Per-run metrics of a mass/seed sweep (see :func:`mass_seed_sweep`).

    Attributes
    ----------
    rows : list of dict
        One per finished run: ``task``, ``controller``, ``mass_increase``, ``seed``,
        ``status`` and the metrics :data:`SWEEP_KEYS` (``None`` for a run that failed).
    unavailable : dict
        Controller -> why it did not run.
    wall_time_s : float
    backend : str
        How the runs were executed.
    """

    rows: list
    unavailable: dict
    wall_time_s: float
    backend: str

    def select(self, task: str, controller: str, mass_increase: float | None = None) -> list:
        """The rows of one task and controller (and mass increase)."""
        return [r for r in self.rows if r["task"] == task and r["controller"] == controller
                and (mass_increase is None or math.isclose(r["mass_increase"], mass_increase))]

    @property
    def controllers(self) -> list:
        return list(dict.fromkeys(r["controller"] for r in self.rows))

    @property
    def tasks(self) -> list:
        return list(dict.fromkeys(r["task"] for r in self.rows))


def _row(task, controller, mass_increase, seed, status, metrics) -> dict:
    row = {"task": task, "controller": controller, "mass_increase": float(mass_increase),
           "seed": int(seed), "status": status}
    for k in SWEEP_KEYS:
        row[k] = None if metrics is None else metrics.get(k)
    return row


def mass_seed_sweep(tasks=("A",), controllers=("lmpc", "nmpc"), mass_increases=(0.0, 0.9),
                    seeds: int = 2, t_final: float | None = None, *, out_dir=None,
                    jobs: int | None = None, environment: str | None = None,
                    sensor: str | None = None, settings: dict | None = None) -> Sweep:
    """Every (task, controller, plant mass increase, seed) run, on the campaign's default sea.

    The runs go through :func:`sim.study.engine.campaign.run_campaign` (its ``robustness`` study: process
    pool, each run persisted as it finishes, failed runs recorded).

    Parameters
    ----------
    tasks, controllers : sequence of str
    mass_increases : sequence of float
        Plant mass increases [-] (0.3 is +30 %); the controllers keep the nominal model.
    seeds : int
        Seeds ``0 .. seeds-1`` per mass increase.
    t_final : float, optional
        Duration [s] (default the tasks' T).
    out_dir : path, optional
        Where the campaign keeps its runs (default a fresh temporary directory); runs already
        there are reused.
    jobs : int, optional
        Worker processes (default every core).
    environment, sensor : str, optional
        Kinds (default the campaign's: the realistic sea and the GPS sensor).
    settings : dict, optional
        Controller name -> settings overrides, on every run of that controller.
    """
    seeds = check_int("seeds", seeds, low=1)
    settings = {c: dict(v) for c, v in (settings or {}).items() if v}
    incs = tuple(float(m) for m in mass_increases)
    wall = time.perf_counter()
    cfg = CampaignConfig(studies=("robustness",), tasks=tuple(tasks),
                         controllers=tuple(controllers), seeds=seeds, t_final=t_final,
                         mass_increases=incs, environment=environment, sensor=sensor,
                         settings=settings)
    out = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="sweep-"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # unavailable controllers are reported below
        res = run_campaign(cfg, out, jobs=jobs, resume=True, progress=False)
    rows = []
    for key, spec in res.specs.items():
        rec = res.records.get(key)
        if rec is None:
            continue
        rows.append(_row(spec.task, spec.controller, round(spec.mass_factor - 1.0, 9),
                         spec.seed, rec.get("status"), rec.get("metrics")))
    rows.sort(key=lambda r: (r["task"], r["controller"], r["mass_increase"], r["seed"]))
    return Sweep(rows, dict(res.unavailable), time.perf_counter() - wall,
                 f"sim.study ({res.backend})")


def sweep_stats(sweep: Sweep, task: str, controller: str, key: str) -> dict:
    """Per mass increase of one task and controller: mean, std (ddof 1), min, max of ``key``
    over the seeds, and the number of runs with a value.

    Returns
    -------
    dict
        ``mass_increase``, ``mean``, ``std``, ``min``, ``max`` (arrays, sorted by mass),
        ``n`` (int array), ``values`` (list of per-seed arrays).
    """
    incs = sorted({r["mass_increase"] for r in sweep.select(task, controller)})
    out = {"mass_increase": np.array(incs), "mean": [], "std": [], "min": [], "max": [], "n": [],
           "values": []}
    for inc in incs:
        v = np.array([float(r[key]) for r in sweep.select(task, controller, inc)
                      if r[key] is not None], float)
        out["values"].append(v)
        out["n"].append(v.size)
        out["mean"].append(v.mean() if v.size else math.nan)
        out["std"].append(v.std(ddof=1) if v.size > 1 else (0.0 if v.size else math.nan))
        out["min"].append(v.min() if v.size else math.nan)
        out["max"].append(v.max() if v.size else math.nan)
    for k in ("mean", "std", "min", "max"):
        out[k] = np.array(out[k], float)
    out["n"] = np.array(out["n"], int)
    return out


def sweep_table(sweep: Sweep, task: str, key: str = "PI", scale: float = 1.0,
                digits: str = ".3g") -> str:
    """Markdown table: one row per controller, one column per mass increase, ``mean ± std``."""
    incs = sorted({r["mass_increase"] for r in sweep.rows if r["task"] == task})
    header = ["controller"] + [f"+{100 * m:.0f} %" for m in incs]
    body = []
    for c in sweep.controllers:
        st = sweep_stats(sweep, task, c, key)
        cells = []
        for inc in incs:
            idx = np.flatnonzero(np.isclose(st["mass_increase"], inc))
            if not idx.size or not st["n"][idx[0]]:
                cells.append("–")
                continue
            i = idx[0]
            cells.append(f"{st['mean'][i] * scale:{digits}} ± {st['std'][i] * scale:{digits}}")
        body.append([label(c)] + cells)
    return markdown_table(header, body)


__all__ = ["SWEEP_KEYS", "Sweep", "mass_seed_sweep", "sweep_stats", "sweep_table"]
