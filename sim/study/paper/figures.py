"""The figures of a campaign's report (:func:`make_figures`): per task and controller the run
figures of :mod:`sim.study.run_figures` (path and heading, jets), like the paper's Figs. 9-20,
rendered from the runs' saved series in parallel.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..engine.campaign import CampaignResult
from ..run_figures import plot_jets, plot_paths

# --------------------------------------------------------------------------------------------
# The figures of a campaign's report
# --------------------------------------------------------------------------------------------

def _load_series(npz_path: str, config: dict):
    with np.load(npz_path) as z:
        x = z["x"].astype(float)
        xdot = np.full_like(x, np.nan)          # only the angle rates are kept (plot_jets)
        xdot[:, 9:12] = z["phi_rate"]
        tau = z["tau_des"].astype(float) if "tau_des" in z else None   # the jets' wrench panel
        return SimpleNamespace(t=z["t"].astype(float), x=x, u=z["u"].astype(float), xdot=xdot,
                               tau_des=tau, config=config)


def _render(job: tuple) -> str:
    """One figure: ``(kind, [(npz, config), ...], controllers, out_path)``; runs in a worker."""
    kind, runs, names, out_path = job
    results = [_load_series(p, c) for p, c in runs]
    if kind == "jets":
        plot_jets(results[0], out_path, name=names[0])
    else:
        plot_paths(dict(zip(names, results, strict=True)), out_path)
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
        together, names = [], []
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
            jobs_list += [("path", [run], [c], str(p_path)), ("jets", [run], [c], str(p_jets))]
            figures.setdefault(task, {})[c] = {"path": str(p_path.relative_to(out_dir)),
                                               "jets": str(p_jets.relative_to(out_dir))}
            together.append(run)
            names.append(c)
        if len(together) > 1:
            p = fig_dir / f"task{task}_all_paths.png"
            jobs_list.append(("path", together, names, str(p)))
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

__all__ = ["make_figures"]
