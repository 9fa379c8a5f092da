"""From the finished runs to the studies of ``metrics.json``: mean and std over the seeds of
every scenario, the parasitic on/off comparison, the mass robustness and the tuning searches."""

from __future__ import annotations

import numpy as np

from ocp.registry import allocates

from ...metrics import WEAR_TOTALS
from .options import mass_key

_SCALARS = ("E_J", "G", "PI", "d_max_m", "time_to_target_s", "final_heading_deg", "max_thrust_N",
            "max_commanded_thrust_N", "max_angle_rate_rad_s", "mean_power_W", "final_error_m",
            "solve_time_median_ms", "solve_time_max_ms", "solve_time_p99_ms",
            "steps_over_period", "wall_time_s", "cpu_time_s",
            "sim_seconds_per_wall_second", "controller_failures", "angle_error_mean_deg",
            "angle_error_above_30deg_fraction", *WEAR_TOTALS.values())
_VECTORS = ("final_position_m", "thrust_command_on_bound_fraction", "angle_rate_on_bound_fraction",
            *WEAR_TOTALS, "azimuth_range_deg")


def _mean_std(values: list) -> tuple:
    if not values:
        return None, None
    a = np.asarray(values, float)
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def aggregate_records(records: list[dict]) -> dict:
    """One table cell from the runs of a scenario (one per seed): mean and std of every metric
    over the runs that produced metrics, the share of runs ending in the target, counts."""
    with_m = [r for r in records if r.get("metrics") is not None]
    statuses = [r.get("status") for r in records]
    spec0 = records[0]["spec"] if records else {}
    entry: dict = {
        "available": True,
        "status": ("ok" if all(s == "ok" for s in statuses) else
                   "failed" if not with_m else "partial"),
        "n_runs": len(records), "n_ok": statuses.count("ok"),
        "n_solver_failures": statuses.count("solver_failures"), "n_failed": statuses.count("failed"),
        "seeds": [r["spec"]["seed"] for r in records],
        "settings": spec0.get("settings", {}),
        "aggressiveness": spec0.get("settings", {}).get("aggressiveness"),
        "parasitic": None, "run_keys": [r["key"] for r in records],
        "errors": list(dict.fromkeys(r["error"] for r in records if r.get("error")))[:5],
    }
    ms = [r["metrics"] for r in with_m]
    # a run is unhealthy when its metrics say so (sim.run_record) or it produced none
    entry["n_unhealthy"] = sum(not m.get("healthy", True) for m in ms)
    entry["healthy"] = bool(records) and len(ms) == len(records) and not entry["n_unhealthy"]
    std = {}
    for k in _SCALARS:
        vals = [m[k] for m in ms if m.get(k) is not None]
        entry[k], std[k] = _mean_std(vals)
    for k in _VECTORS:
        vals = [m[k] for m in ms if m.get(k) is not None]
        entry[k] = np.mean(np.asarray(vals, float), axis=0).tolist() if vals else None
    ends = [bool(m.get("in_target_at_end")) for m in ms]
    entry["in_target_share"] = float(np.mean(ends)) if ends else None
    entry["in_target_at_end"] = bool(all(ends)) if ends else None
    entered = [m["time_to_target_s"] for m in ms if m.get("time_to_target_s") is not None]
    entry["time_to_target_s"] = _mean_std(entered)[0]
    std["time_to_target_s"] = _mean_std(entered)[1]
    for src, dst in (("thrust_command_on_bound_fraction", "thrust_on_bound_pct"),
                     ("angle_rate_on_bound_fraction", "angle_rate_on_bound_pct")):
        vals = [100.0 * float(np.mean(m[src])) for m in ms if m.get(src) is not None]
        entry[dst], std[dst] = _mean_std(vals)
    entry["std"] = std
    cfgs = [r.get("config") or {} for r in with_m]
    if cfgs:
        cc = cfgs[0].get("controller_config") or {}
        entry["parasitic"] = cc.get("parasitic")
    return entry


def unavailable_entry(reason: str) -> dict:
    """The cell of a controller that has no result, with the reason."""
    return {"available": False, "reason": reason}


def aggregate(cfg, scenarios: list, records: dict, unavailable: dict, searches: dict,
              rows: list) -> dict:
    """The studies of ``metrics.json`` from the finished runs.

    Parameters
    ----------
    cfg : CampaignConfig
        The resolved configuration.
    scenarios : list of Scenario
        The study cells, each with the specs of its seeds.
    records : dict
        Run key -> record.
    unavailable : dict
        Controller -> reason it has no result.
    searches : dict
        (task, controller) -> :class:`sim.study.paper.dmax.DmaxSearch`.
    rows : list of str
        The controllers that ran.
    """
    cells: dict = {}
    for sc in scenarios:
        recs = [records[s.key] for s in sc.specs if s.key in records]
        cells[(sc.study, sc.task, sc.controller, sc.variant)] = aggregate_records(recs)
    names = list(cfg.row_names)
    out: dict = {"performance": {}, "parasitic": {}, "robustness": {}, "tuning": {}}
    for task in cfg.tasks:
        if "performance" in cfg.studies:
            out["performance"][task] = {
                c: unavailable_entry(unavailable[c]) if c in unavailable
                else cells[("performance", task, c, "")] for c in names}
        if "parasitic" in cfg.studies:
            sec = {}
            for c in names:
                if c in unavailable:
                    u = unavailable_entry(unavailable[c])
                    sec[c] = {"applicable": None, "on": u, "off": u, "relative_change_E": None}
                elif not allocates(c):
                    u = unavailable_entry(f"{c} has no jet allocation: the parasitic-thrust "
                                          "reduction of eq. (11) does not apply")
                    sec[c] = {"applicable": False, "on": u, "off": u, "relative_change_E": None}
                else:
                    on, off = cells[("parasitic", task, c, "on")], cells[("parasitic", task, c, "off")]
                    rel = (None if on.get("E_J") is None or not off.get("E_J")
                           else (on["E_J"] - off["E_J"]) / off["E_J"])
                    sec[c] = {"applicable": True, "on": on, "off": off, "relative_change_E": rel}
            out["parasitic"][task] = sec
        if "robustness" in cfg.studies:
            sec = {}
            for c in names:
                if c in unavailable:
                    sec[c] = unavailable_entry(unavailable[c])
                else:
                    sec[c] = {mass_key(i): cells[("robustness", task, c, mass_key(i))]
                              for i in cfg.mass_increases}
            out["robustness"][task] = sec
    for (task, c), s in searches.items():
        out["tuning"].setdefault(task, {})[c] = s.to_dict()
    return out
