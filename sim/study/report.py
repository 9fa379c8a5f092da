"""From a campaign to ``metrics.json`` and ``report.md``: the campaign's header, its controllers
and failed runs, and each selected study's sections (a study's ``report_section``, and its
optional ``finalize`` and ``figures``, see :mod:`sim.study.engine.study`), then the
configuration and software versions.

``metrics.json`` follows ``sim/data/metrics.schema.json`` (:mod:`sim.study.schema`).
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

from ocp.registry import allocates, available_controllers, label

from ..io import all_versions, atomic_write, jsonable
from ..tasks import get_task
from .engine.campaign import CampaignResult
from .engine.study import selected_studies
from .paper.report import print_summary
from .schema import SCHEMA_PATH, SCHEMA_VERSION, load_schema, schema_errors, validate
from .tables import markdown_table


def finalize_metrics(result: CampaignResult, command: str, argv: list | None = None,
                     jobs: int | None = None) -> dict:
    """The complete ``metrics.json`` content (validated against the schema)."""
    cfg = result.config
    m = json.loads(json.dumps(jsonable(result.metrics)))
    known = available_controllers()
    controllers = {c: {"available": c in known, "description": known.get(c),
                       "in_campaign": True, "reason": result.unavailable.get(c),
                       "allocation_based": allocates(c), "config": {}}
                   for c in cfg.row_names}
    env = sens = {}
    for rec in result.records.values():
        if rec.get("config"):
            env, sens = rec["config"].get("environment", {}), rec["config"].get("sensor", {})
            break
    t_final = {task: cfg.t_final if cfg.t_final is not None else get_task(task).t_final
               for task in cfg.tasks}
    failures = []
    for k, rec in sorted(result.records.items()):
        healthy = _healthy(rec)
        if rec.get("status") != "ok" or not healthy:
            sp = rec["spec"]
            why = "; ".join((rec.get("metrics") or {}).get("unhealthy_because") or [])
            failures.append({"key": k, "task": sp["task"], "controller": sp["controller"],
                             "seed": sp["seed"], "mass_factor": sp["mass_factor"],
                             "settings": sp["settings"], "parasitic": sp["parasitic"],
                             "status": rec["status"], "error": rec.get("error") or why,
                             "healthy": healthy})
    n_failed = sum(1 for f in failures if f["status"] == "failed")
    n_unhealthy = sum(not _healthy(rec) for rec in result.records.values())
    metrics = {
        "schema_version": SCHEMA_VERSION,
        "campaign": {
            "command": command, "argv": list(argv) if argv is not None else None,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "tasks": list(cfg.tasks), "controllers": list(cfg.row_names),
            "studies": list(cfg.studies), "seeds": cfg.seed_list, "t_final_s": t_final,
            "environment": {"kind": cfg.environment, **env}, "sensor": {"kind": cfg.sensor, **sens},
            "config": cfg.to_dict(), "n_runs": len(result.records), "n_failed": n_failed,
            "n_unhealthy": n_unhealthy,
            "n_executed": result.n_executed, "n_reused": result.n_reused,
            "backend": result.backend, "jobs": jobs, "wall_time_s": result.wall_time_s,
            "software": all_versions(),
        },
        "controllers": controllers,
        **m,
        "conclusions": [],
        "failures": failures,
    }
    for study in selected_studies(cfg.studies):
        finish = getattr(study, "finalize", None)
        if finish is not None:
            finish(metrics, result)
    for c, entry in metrics["controllers"].items():
        entry.setdefault("allocation_based", allocates(c))
        entry["in_campaign"] = c in cfg.row_names
    metrics = jsonable(metrics)
    validate(metrics)
    return metrics


def _healthy(rec: dict) -> bool:
    """A run is healthy when it produced metrics that say so (:mod:`sim.run_record`)."""
    m = rec.get("metrics")
    return m is not None and bool(m.get("healthy", True))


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
    for study in selected_studies(camp["studies"]):
        lines += study.report_section(metrics, figures)
    if metrics["failures"]:
        lines += ["## Failed or unhealthy runs", "", markdown_table(
            ["task", "controller", "seed", "mass factor", "settings", "status", "healthy",
             "error"],
            [[f["task"], f["controller"], f["seed"], f["mass_factor"],
              json.dumps(f["settings"]), f["status"], "yes" if f.get("healthy") else "no",
              f["error"].replace("|", "/")]
             for f in metrics["failures"][:50]]), ""]
        if len(metrics["failures"]) > 50:
            lines += [f"... and {len(metrics['failures']) - 50} more (see metrics.json).", ""]
    lines += ["## Configuration", ""]
    t_fin = ", ".join(f"Task {k}: {v:g} s" for k, v in camp["t_final_s"].items())
    lines += [f"- duration T: {t_fin}", f"- seeds: {camp['seeds']}",
              f"- environment: `{json.dumps(camp['environment'])}`",
              f"- sensor: `{json.dumps(camp['sensor'])}`",
              f"- mass increases: {', '.join(f'+{100 * m:g} %' for m in camp.get('mass_increases', []))}",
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
    figs: dict = {}
    for study in selected_studies(result.config.studies) if figures else ():
        draw = getattr(study, "figures", None)
        if draw is not None:
            figs.update(draw(result, metrics, out, jobs))
    atomic_write(out / "metrics.json", lambda f: json.dump(metrics, f, indent=1))
    text = render_report(metrics, figs, title)
    atomic_write(out / "report.md", lambda f: f.write(text))
    return metrics


__all__ = ["SCHEMA_PATH", "build_report", "finalize_metrics", "load_schema", "print_summary",
           "render_report", "schema_errors", "validate"]
