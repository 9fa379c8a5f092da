"""From a campaign to ``metrics.json`` and ``report.md``: Tables V/XV (performance), VI/XVI
(parasitic-thrust reduction), VII-IX/XVII-XIX (mass robustness), the paper's conclusions
checked against our numbers (:mod:`sim.study.claims`), figures like Figs. 9-20
(:mod:`sim.study.figures`), configuration and software versions.

``metrics.json`` follows ``sim/data/metrics.schema.json`` (JSON Schema 2020-12), checked with
the ``jsonschema`` library (:func:`validate`).
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
from pathlib import Path

import jsonschema

from ocp.registry import allocates, available_controllers, label

from ..io import all_versions, atomic_write, jsonable
from ..tasks import get_task
from .aggregate import unavailable_entry
from .claim_causes import add_causes
from .claims import evaluate_conclusions
from .figures import make_figures
from .parasitic_report import plot_scatter, study_section
from .plan import PAPER_CONTROLLERS, CampaignResult
from .tables import markdown_table, mean_std, num

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "data" / "metrics.schema.json"
SCHEMA_VERSION = 1


# --------------------------------------------------------------------------------------------
# The schema of metrics.json
# --------------------------------------------------------------------------------------------

def load_schema() -> dict:
    """The JSON Schema of ``metrics.json`` (``sim/data/metrics.schema.json``)."""
    return json.loads(SCHEMA_PATH.read_text())


def _short(text: str, n: int = 200) -> str:
    return text if len(text) <= n else text[:n - 3] + "..."


def schema_errors(instance, schema: dict | None = None) -> list[str]:
    """Every violation of ``schema`` (default :func:`load_schema`) by ``instance``, as
    ``"<json path>: <what>"`` strings; empty when valid.

    A failed ``oneOf``/``anyOf`` also names the closest alternative's first violation.
    """
    schema = load_schema() if schema is None else schema
    out = []
    for e in jsonschema.Draft202012Validator(schema).iter_errors(instance):
        text = f"{e.json_path}: {_short(e.message)}"
        if e.context:
            best = jsonschema.exceptions.best_match(e.context)
            text += f" — closest fails: {best.json_path}: {_short(best.message)}"
        out.append(text)
    return out


def validate(instance, schema: dict | None = None) -> None:
    """Raise ``ValueError`` listing (up to 5) violations of the schema."""
    errs = schema_errors(instance, schema)
    if errs:
        raise ValueError(f"metrics do not follow {SCHEMA_PATH.name}: " + "; ".join(errs[:5]))


# --------------------------------------------------------------------------------------------
# metrics.json
# --------------------------------------------------------------------------------------------

def _first_record(result: CampaignResult, cell: dict) -> dict | None:
    keys = cell.get("run_keys") or []
    for k in keys:
        rec = result.records.get(k)
        if rec and rec.get("config"):
            return rec
    return None


def finalize_metrics(result: CampaignResult, command: str, argv: list | None = None,
                     jobs: int | None = None) -> dict:
    """The complete ``metrics.json`` content (validated against the schema)."""
    cfg = result.config
    m = json.loads(json.dumps(jsonable(result.metrics)))
    known = available_controllers()
    rows = list(dict.fromkeys(list(PAPER_CONTROLLERS) + list(cfg.row_names)))
    not_run = {c: f"{c} was not selected for this campaign (--controllers)" for c in rows
               if c not in cfg.row_names}
    for study in ("performance", "parasitic", "robustness"):
        for task, sec in m[study].items():
            for c, why in not_run.items():
                u = unavailable_entry(why if c in known else result.unavailable.get(c, why))
                sec[c] = u if study != "parasitic" else {"applicable": None, "on": u, "off": u,
                                                          "relative_change_E": None}
            m[study][task] = {c: sec[c] for c in rows}      # the paper's rows first
    controllers = {}
    for c in rows:
        entry = {"available": c in known, "description": known.get(c),
                 "in_campaign": c in cfg.row_names,
                 "reason": result.unavailable.get(c) or not_run.get(c),
                 "allocation_based": allocates(c), "config": {}}
        for task in cfg.tasks:
            cell = m.get("performance", {}).get(task, {}).get(c, {})
            rec = _first_record(result, cell) if cell.get("available") else None
            if rec:
                entry["config"][task] = rec["config"].get("controller_config", {})
        controllers[c] = entry
    env = sens = {}
    t_final = {}
    for rec in result.records.values():
        if rec.get("config"):
            env, sens = rec["config"].get("environment", {}), rec["config"].get("sensor", {})
            break
    for task in cfg.tasks:
        t_final[task] = cfg.t_final if cfg.t_final is not None else get_task(task).t_final
    failures = []
    for k, rec in sorted(result.records.items()):
        if rec.get("status") != "ok":
            sp = rec["spec"]
            failures.append({"key": k, "task": sp["task"], "controller": sp["controller"],
                             "seed": sp["seed"], "mass_factor": sp["mass_factor"],
                             "settings": sp["settings"], "parasitic": sp["parasitic"],
                             "status": rec["status"], "error": rec.get("error") or ""})
    n_failed = sum(1 for f in failures if f["status"] == "failed")
    metrics = {
        "schema_version": SCHEMA_VERSION,
        "campaign": {
            "command": command, "argv": list(argv) if argv is not None else None,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "tasks": list(cfg.tasks), "controllers": list(cfg.row_names),
            "studies": list(cfg.studies), "seeds": cfg.seed_list, "t_final_s": t_final,
            "environment": {"kind": cfg.environment, **env}, "sensor": {"kind": cfg.sensor, **sens},
            "mass_increases": list(cfg.mass_increases), "match_dmax_m": cfg.match_dmax,
            "config": cfg.to_dict(), "n_runs": len(result.records), "n_failed": n_failed,
            "n_executed": result.n_executed, "n_reused": result.n_reused,
            "backend": result.backend, "jobs": jobs, "wall_time_s": result.wall_time_s,
            "software": all_versions(),
        },
        "controllers": controllers,
        "performance": m["performance"], "parasitic": m["parasitic"],
        "robustness": m["robustness"], "tuning": m["tuning"],
        "conclusions": [],
        "failures": failures,
    }
    if m.get("parasitic_study"):
        metrics["parasitic_study"] = m["parasitic_study"]
    metrics["conclusions"] = evaluate_conclusions(metrics)
    add_causes(metrics)
    metrics = jsonable(metrics)
    validate(metrics)
    return metrics


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------

def _status_note(cell: dict) -> str:
    if not cell.get("available"):
        return f"unavailable: {cell.get('reason', '')}"
    notes = []
    if cell.get("n_failed"):
        notes.append(f"{cell['n_failed']}/{cell['n_runs']} failed")
    if cell.get("n_solver_failures"):
        notes.append(f"{cell['n_solver_failures']}/{cell['n_runs']} with solver failures")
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
    """The paper's conclusions against ours, with the measured cause of each that does not
    hold and the runs it cites (their keys name the files in ``runs/``)."""
    mark = {True: "holds", False: "does not hold", None: "—"}
    rows = [[c["claim"] + ("" if c.get("kind") == "paper" else " *(extra)*"),
             c.get("source", ""), f"**{mark[c['holds']]}**", c["evidence"].replace("|", "/"),
             _cause(c)]
            for c in conclusions]
    return markdown_table(["claim", "source", "ours", "evidence", "cause (measured)"], rows)

# --------------------------------------------------------------------------------------------
# report.md
# --------------------------------------------------------------------------------------------

_TABLE_NAMES = {"A": ("V", "VI", "VII-IX"), "B": ("XV", "XVI", "XVII-XIX")}


def render_report(metrics: dict, figures: dict | None = None, title: str = "") -> str:
    camp = metrics["campaign"]
    figures = figures or {}
    lines = [f"# Vereniki DP — {title or 'evaluation report'}", ""]
    lines += [f"Command: `{' '.join(['vereniki'] + (camp.get('argv') or [camp['command']]))}`  ",
              f"Created {camp['created']}; {camp['n_runs']} runs ({camp['n_executed']} executed, "
              f"{camp['n_reused']} reused from disk, {camp['n_failed']} failed) in "
              f"{camp['wall_time_s']:.1f} s on backend `{camp['backend']}`"
              + (f" with {camp['jobs']} job(s)" if camp.get("jobs") else "") + ".", ""]
    lines += ["Values are means over the seeds (± sample standard deviation where there are "
              "several). E is the jets' energy from the project's power curve (absolute values "
              "differ from the paper's; orderings and ratios compare), G = ∫e dt with the heading "
              "error in rad added to metres (eq. 101), PI = (E/T)(G/T) (eq. 103) in W m. "
              "'t enter & stay' is the time after which the platform stays in the 5 m circle "
              "with the heading within ±10° (mean over the runs that end inside).", ""]
    lines += ["## The paper's conclusions against ours", "",
              conclusions_table(metrics["conclusions"]), ""]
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
    if metrics.get("parasitic_study"):
        lines += study_section(metrics["parasitic_study"], figures.get("parasitic_study"))
    if metrics["failures"]:
        lines += ["## Failed runs", "", markdown_table(
            ["task", "controller", "seed", "mass factor", "settings", "status", "error"],
            [[f["task"], f["controller"], f["seed"], f["mass_factor"],
              json.dumps(f["settings"]), f["status"], f["error"].replace("|", "/")]
             for f in metrics["failures"][:50]]), ""]
        if len(metrics["failures"]) > 50:
            lines += [f"... and {len(metrics['failures']) - 50} more (see metrics.json).", ""]
    lines += ["## Configuration", ""]
    t_fin = ", ".join(f"Task {k}: {v:g} s" for k, v in camp["t_final_s"].items())
    lines += [f"- duration T: {t_fin}", f"- seeds: {camp['seeds']}",
              f"- environment: `{json.dumps(camp['environment'])}`",
              f"- sensor: `{json.dumps(camp['sensor'])}`",
              f"- mass increases: {', '.join(f'+{100 * m:g} %' for m in camp['mass_increases'])}",
              "- Task B d_max matching: "
              + (f"{camp['match_dmax_m']:g} m" if camp.get("match_dmax_m") else "off"),
              f"- campaign settings: `{json.dumps(camp['config'])}`", ""]
    lines += ["### Controllers", ""]
    for c, e in metrics["controllers"].items():
        status = "available" if e["available"] else "NOT AVAILABLE"
        lines.append(f"- **{label(c)}** (`{c}`, {status}): {e.get('description') or e.get('reason')}")
        for task, cc in (e.get("config") or {}).items():
            lines.append(f"  - Task {task} config: `{json.dumps(cc)}`")
            if isinstance(cc, dict) and cc.get("deadline"):
                lines.append(f"  - Task {task}: the CPU-time deadline is enforced, so these "
                             "results depend on the speed and load of the machine that ran them")
    lines += ["", "### Software", ""]
    lines += [f"- {k}: {v}" for k, v in camp["software"].items()]
    lines += ["", "Machine-readable numbers: `metrics.json` (schema `sim/data/metrics.schema.json`);"
              " every run: `runs/<task>_<controller>_m<mass>_s<seed>_<hash>.json`.", ""]
    return "\n".join(lines)


def build_report(result: CampaignResult, command: str, argv=None, jobs=None,
                 figures: bool = True, title: str = "") -> dict:
    """Write ``metrics.json``, the figures and ``report.md`` into the campaign's directory;
    return the metrics."""
    out = Path(result.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = finalize_metrics(result, command, argv, jobs)
    figs = make_figures(result, metrics, out, jobs) if figures else {}
    if figures and metrics.get("parasitic_study"):
        plot_scatter(metrics["parasitic_study"], out / "parasitic_study.png")
        figs["parasitic_study"] = "parasitic_study.png"
    atomic_write(out / "metrics.json", lambda f: json.dump(metrics, f, indent=1))
    text = render_report(metrics, figs, title)
    atomic_write(out / "report.md", lambda f: f.write(text))
    return metrics


def print_summary(metrics: dict, stream=None) -> None:
    """A short console view: PI per task and the conclusions' marks."""
    stream = stream or sys.stdout
    for task, sec in metrics["performance"].items():
        cells = [f"{label(c)} {num(v.get('PI'))}" for c, v in sec.items() if v.get("available")]
        stream.write(f"  Task {task} PI [W m]: {', '.join(cells) or '—'}\n")
    mark = {True: "holds", False: "does not hold", None: "n/a"}
    for c in metrics["conclusions"]:
        stream.write(f"  [{mark[c['holds']]:>13}] {c['claim']}\n")


__all__ = ["build_report", "conclusions_table", "evaluate_conclusions", "finalize_metrics",
           "load_schema", "make_figures", "parasitic_table", "performance_table",
           "print_summary", "render_report", "robustness_table", "schema_errors", "validate"]
