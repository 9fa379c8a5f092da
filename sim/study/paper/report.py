"""The paper evaluation's part of ``metrics.json`` and ``report.md``: the rows every report has
(:data:`~sim.study.paper.options.PAPER_CONTROLLERS`), each controller's config, the Task B
protocol's header, the conclusions with their measured causes (:mod:`~sim.study.paper.claims`,
:mod:`~sim.study.paper.claim_causes`), and Tables V/XV (performance), VI/XVI (parasitic-thrust
reduction) and VII-IX/XVII-XIX (mass robustness), with the jets' wear beside the performance."""

from __future__ import annotations

import sys

from ocp.registry import available_controllers, label

from ..tables import markdown_table, mean_std, num
from .aggregate import unavailable_entry
from .claim_causes import add_causes
from .claims import evaluate_conclusions
from .options import PAPER_CONTROLLERS
from .seeds import add_seed_statistics, seed_settings, seed_views, seeds_text


def _first_record(result, cell: dict) -> dict | None:
    keys = cell.get("run_keys") or []
    for k in keys:
        rec = result.records.get(k)
        if rec and rec.get("config"):
            return rec
    return None


def finalize_paper(metrics: dict, result) -> None:
    """Complete ``metrics`` (the campaign's, with the studies' sections) for the paper: its rows
    in every section (a controller not in the campaign as unavailable, saying why), each
    controller's config per task (from its first performance run), the protocol's header
    (``campaign.mass_increases``, ``campaign.match_dmax_m``) and the conclusions."""
    cfg = result.config
    known = available_controllers()
    rows = list(dict.fromkeys(list(PAPER_CONTROLLERS) + list(cfg.row_names)))
    not_run = {c: f"{c} was not selected for this campaign (--controllers)" for c in rows
               if c not in cfg.row_names}
    for study in ("performance", "parasitic", "robustness"):
        metrics.setdefault(study, {})
        for task, sec in metrics[study].items():
            for c, why in not_run.items():
                u = unavailable_entry(why if c in known else result.unavailable.get(c, why))
                sec[c] = u if study != "parasitic" else {"applicable": None, "on": u, "off": u,
                                                          "relative_change_E": None}
            metrics[study][task] = {c: sec[c] for c in rows}      # the paper's rows first
    metrics.setdefault("tuning", {})
    for c in rows:
        entry = metrics["controllers"].get(c)
        if entry is None:
            entry = metrics["controllers"][c] = {
                "available": c in known, "description": known.get(c), "in_campaign": False,
                "reason": result.unavailable.get(c) or not_run.get(c), "config": {}}
        for task in cfg.tasks:
            cell = metrics["performance"].get(task, {}).get(c, {})
            rec = _first_record(result, cell) if cell.get("available") else None
            if rec:
                entry["config"][task] = rec["config"].get("controller_config", {})
    metrics["controllers"] = {c: metrics["controllers"][c]
                              for c in dict.fromkeys(rows + list(metrics["controllers"]))}
    metrics["campaign"]["mass_increases"] = list(cfg.mass_increases)
    metrics["campaign"]["match_dmax_m"] = cfg.match_dmax
    metrics["conclusions"] = evaluate_conclusions(metrics)
    plan = (getattr(result, "plans", None) or {}).get("paper")
    views = None
    if plan is not None:
        rows_run = [c for c in cfg.row_names if c not in result.unavailable]
        views = seed_views(cfg, plan.scenarios, result.records, result.unavailable,
                           plan.searches, rows_run)
        add_seed_statistics(metrics["conclusions"], views)
        metrics["seed_statistics"] = seed_settings()
    add_causes(metrics, views)


def _status_note(cell: dict) -> str:
    if not cell.get("available"):
        return f"unavailable: {cell.get('reason', '')}"
    notes = []
    if cell.get("n_failed"):
        notes.append(f"{cell['n_failed']}/{cell['n_runs']} failed")
    if cell.get("n_solver_failures"):
        notes.append(f"{cell['n_solver_failures']}/{cell['n_runs']} with solver failures")
    if cell.get("n_unhealthy"):
        notes.append(f"{cell['n_unhealthy']}/{cell['n_runs']} unhealthy")
    return "; ".join(notes)


def performance_table(metrics: dict, task: str) -> str:
    """Table V / XV: E, G, PI, d_max, time to target, peak thrust, time on bounds, compute time."""
    header = ["controller", "E [MJ]", "G [m s]", "PI [W m]", "d_max [m]", "t enter & stay [s]",
              "in target at T", "peak thrust [kN]", "on thrust bound [%]",
              "on rate bound [%]", "step time median / p99 / max [ms]", "steps over period",
              "aggressiveness", "note"]
    rows = []
    for c, cell in metrics["performance"].get(task, {}).items():
        if not cell.get("available"):
            rows.append([label(c)] + ["—"] * 12 + [_status_note(cell)])
            continue
        share = cell.get("in_target_share")
        rows.append([
            label(c), mean_std(cell, "E_J", 1e-6), mean_std(cell, "G"), mean_std(cell, "PI"),
            mean_std(cell, "d_max_m"), mean_std(cell, "time_to_target_s"),
            "—" if share is None else f"{100 * share:.0f} %",
            mean_std(cell, "max_thrust_N", 1e-3), mean_std(cell, "thrust_on_bound_pct", digits=3),
            mean_std(cell, "angle_rate_on_bound_pct", digits=3),
            " / ".join(num(cell.get(f"solve_time_{k}_ms"), 3) for k in ("median", "p99", "max")),
            num(cell.get("steps_over_period"), 3), num(cell.get("aggressiveness"), 4),
            _status_note(cell)])
    return markdown_table(header, rows)


def _per_jet(cell: dict, key: str) -> str:
    v = cell.get(key)
    return "—" if v is None else " / ".join(f"{x:.0f}" for x in v)


def _whole(cell: dict, key: str) -> str:
    """``cell[key]`` to the unit, with its std over the seeds where there are several runs."""
    v, sd = cell.get(key), (cell.get("std") or {}).get(key)
    if v is None:
        return "—"
    return f"{v:.0f}" + (f" ± {sd:.0f}" if sd is not None and cell.get("n_runs", 1) > 1 else "")


def wear_table(metrics: dict, task: str) -> str:
    """The jets' wear beside E, G and PI (:func:`sim.metrics.wear_metrics`): azimuth travel and
    reversals and thrust variation per hour, summed over the jets and per jet, the angle range
    and the time on the rate bound; means over the seeds."""
    header = ["controller", "E [MJ]", "G [m s]", "PI [W m]", "azimuth travel [deg/h]",
              "per jet [deg/h]", "azimuth range per jet [deg]", "reversals [1/h]",
              "per jet [1/h]", "thrust variation [kN/h]", "on rate bound [%]", "note"]
    rows = []
    for c, cell in metrics["performance"].get(task, {}).items():
        if not cell.get("available"):
            rows.append([label(c)] + ["—"] * 10 + [_status_note(cell)])
            continue
        rows.append([
            label(c), mean_std(cell, "E_J", 1e-6), mean_std(cell, "G"), mean_std(cell, "PI"),
            _whole(cell, "azimuth_travel_total_deg_per_h"),
            _per_jet(cell, "azimuth_travel_deg_per_h"), _per_jet(cell, "azimuth_range_deg"),
            _whole(cell, "azimuth_reversals_total_per_h"),
            _per_jet(cell, "azimuth_reversals_per_h"),
            _whole(cell, "thrust_variation_total_kN_per_h"),
            mean_std(cell, "angle_rate_on_bound_pct", digits=3), _status_note(cell)])
    return markdown_table(header, rows)


WEAR_NOTE = ("What wears the jets, per hour of run over the whole run, summed over the three jets "
             "and per jet (A / B / C): azimuth travel, the total variation of the jet angle; "
             "reversals, the sign changes of its rate beyond a deadband of 5 % of the rate bound "
             "(with hysteresis); thrust variation, the total variation of the thrust.")


def parasitic_table(metrics: dict, task: str) -> str:
    """Table VI / XVI: E with and without the reduction, relative change, and G."""
    header = ["controller", "E on [MJ]", "E off [MJ]", "ΔE [%]", "G on [m s]", "G off [m s]",
              "PI on [W m]", "PI off [W m]", "note"]
    rows = []
    for c, row in metrics["parasitic"].get(task, {}).items():
        on, off = row["on"], row["off"]
        if not (on.get("available") and off.get("available")):
            why = on.get("reason") or off.get("reason") or ""
            rows.append([label(c)] + ["—"] * 7 + [f"n/a: {why}"])
            continue
        rel = row.get("relative_change_E")
        rows.append([label(c), mean_std(on, "E_J", 1e-6), mean_std(off, "E_J", 1e-6),
                     "—" if rel is None else f"{100 * rel:+.1f}", mean_std(on, "G"), mean_std(off, "G"),
                     mean_std(on, "PI"), mean_std(off, "PI"),
                     "; ".join(n for n in (_status_note(on), _status_note(off)) if n)])
    return markdown_table(header, rows)


def robustness_table(metrics: dict, task: str, controller: str) -> str:
    """Tables VII-IX / XVII-XIX: E, G, PI per plant mass increase."""
    row = metrics["robustness"].get(task, {}).get(controller)
    if row is None or row.get("available") is False and "reason" in row:
        return f"*{label(controller)}: {row.get('reason') if row else 'not run'}*"
    header = ["mass increase [%]", "E [MJ]", "G [m s]", "PI [W m]", "d_max [m]",
              "in target at T", "note"]
    rows = []
    for mk, cell in sorted(row.items(), key=lambda kv: float(kv[0])):
        if not cell.get("available"):
            rows.append([f"+{float(mk) * 100:g}"] + ["—"] * 5 + [_status_note(cell)])
            continue
        share = cell.get("in_target_share")
        rows.append([f"+{float(mk) * 100:g}", mean_std(cell, "E_J", 1e-6), mean_std(cell, "G"),
                     mean_std(cell, "PI"), mean_std(cell, "d_max_m"),
                     "—" if share is None else f"{100 * share:.0f} %", _status_note(cell)])
    return markdown_table(header, rows)


def _cause(c: dict) -> str:
    if not c.get("cause"):
        return ""
    runs = c.get("cause_runs") or []
    cited = ", ".join(f"`{k}`" for k in runs[:4]) + (f" and {len(runs) - 4} more" if len(runs) > 4
                                                     else "")
    return c["cause"].replace("|", "\\|") + (f" (runs {cited})" if runs else "")


def conclusions_table(conclusions: list) -> str:
    """The paper's conclusions against ours (on the means over the seeds, and seed by seed
    with the mean and interval of the quantity compared), with the measured cause of each that
    does not hold, or holds in some seeds only, and the runs it cites (their keys name the
    files in ``runs/``)."""
    mark = {True: "holds", False: "does not hold", None: "—"}
    rows = [[c["claim"] + ("" if c.get("kind") == "paper" else " *(extra)*"),
             c.get("source", ""), f"**{mark[c['holds']]}**", seeds_text(c) or "—",
             c["evidence"].replace("|", "/"), _cause(c)]
            for c in conclusions]
    return markdown_table(["claim", "source", "ours (seed means)", "seed by seed", "evidence",
                           "cause (measured)"], rows)


SEEDS_NOTE = ("*ours* judges each conclusion on the means over the seeds; *seed by seed* judges "
              "it again on each seed's runs alone and gives the mean over the seeds of the "
              "quantity it compares (a ratio below or above 1, or a change of E in % or "
              "percentage points, below 0) with its 95 % bootstrap interval ({resamples} "
              "resamples of the seeds, generator seed {rng_seed}; none with one seed). The "
              "Task B tuning is searched on the first seed and shared by all.")


_TABLE_NAMES = {"A": ("V", "VI", "VII-IX"), "B": ("XV", "XVI", "XVII-XIX")}


def paper_lines(metrics: dict, figures: dict | None = None) -> list[str]:
    """The paper evaluation's part of ``report.md``: the conclusions against ours, then per task
    the tuning, the tables and the figures."""
    camp = metrics["campaign"]
    figures = figures or {}
    lines: list[str] = []
    lines += ["## The paper's conclusions against ours", ""]
    if metrics.get("seed_statistics"):
        lines += [SEEDS_NOTE.format(**metrics["seed_statistics"]), ""]
    lines += [conclusions_table(metrics["conclusions"]), ""]
    for task in camp["tasks"]:
        tv, tvi, trob = _TABLE_NAMES[task]
        lines += [f"## Task {task}", ""]
        tuning = metrics.get("tuning", {}).get(task)
        if tuning:
            lines += [f"### Same-d_max tuning (Task B protocol, target {camp['match_dmax_m']:g} m)",
                      "", "Each controller's `aggressiveness` scale was searched (bracketing and "
                      "bisection in log scale) on the first seed so that its d_max equals the "
                      "target; every Task B run below uses the scale found.", ""]
            rows = [[label(c), num(t["aggressiveness"]), num(t["d_max_m"]),
                     "yes" if t["matched"] else "no", len(t["evaluations"]),
                     t.get("cause") or t["message"]]
                    for c, t in tuning.items()]
            lines += [markdown_table(["controller", "aggressiveness", "d_max [m]", "matched", "runs",
                                 "search"], rows), ""]
        if task in metrics["performance"]:
            lines += [f"### Performance (like Table {tv})", "", performance_table(metrics, task), ""]
            lines += ["### Jet wear", "", WEAR_NOTE, "", wear_table(metrics, task), ""]
        if task in metrics["parasitic"]:
            lines += [f"### Parasitic-thrust reduction on/off (like Table {tvi})", "",
                      "ΔE = (E_on − E_off)/E_off; a saving bought with accuracy shows in G.", "",
                      parasitic_table(metrics, task), ""]
        if task in metrics["robustness"]:
            lines += [f"### Mass robustness (like Tables {trob})", "",
                      "The plant's mass and inertia are increased; every controller keeps the "
                      "nominal model and tuning.", ""]
            for c in metrics["robustness"][task]:
                lines += [f"**{label(c)}**", "", robustness_table(metrics, task, c), ""]
        figs = figures.get(task, {})
        if figs:
            lines += ["### Figures (first seed, nominal mass; like Figs. 9-20)", ""]
            if "_all" in figs:
                lines += [f"![Task {task}: all paths]({figs['_all']['path']})", ""]
            for c, f in figs.items():
                if c == "_all":
                    continue
                lines += [f"**{label(c)}** — path and heading; jets", "",
                          f"![{c} path]({f['path']})", "", f"![{c} jets]({f['jets']})", ""]
    return lines


def print_summary(metrics: dict, stream=None) -> None:
    """A short console view: PI per task and the conclusions' marks."""
    stream = stream or sys.stdout
    for task, sec in metrics["performance"].items():
        cells = [f"{label(c)} {num(v.get('PI'))}" for c, v in sec.items() if v.get("available")]
        stream.write(f"  Task {task} PI [W m]: {', '.join(cells) or '—'}\n")
    mark = {True: "holds", False: "does not hold", None: "n/a"}
    for c in metrics["conclusions"]:
        seeds = seeds_text(c)
        stream.write(f"  [{mark[c['holds']]:>13}] {c['claim']}" + (f"; {seeds}" if seeds else "")
                     + "\n")


__all__ = ["conclusions_table", "finalize_paper", "paper_lines", "parasitic_table",
           "performance_table", "print_summary", "robustness_table", "wear_table"]
