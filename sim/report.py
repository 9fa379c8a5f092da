"""From a campaign to ``metrics.json`` and ``report.md``: the paper's conclusions checked against
our numbers, Tables V/XV (performance), VI/XVI (parasitic-thrust reduction), VII-IX/XVII-XIX
(mass robustness), figures like Figs. 9-20, configuration and software versions.

The conclusions are computed from the metrics alone (:func:`evaluate_conclusions`), so crafted
numbers test them. ``metrics.json`` follows ``sim/data/metrics.schema.json`` (JSON Schema
2020-12); :func:`validate` checks it with a small validator of the subset of JSON Schema the file
uses (no extra dependency; the tests cross-check it with ``jsonschema`` where installed).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import re
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .io import all_versions
from .io import atomic_write as _atomic_write
from .io import jsonable as _jsonable
from .study import (
    PAPER_CONTROLLERS,
    CampaignResult,
    allocates,
    mass_key,
    unavailable_entry,
)

SCHEMA_PATH = Path(__file__).parent / "data" / "metrics.schema.json"
SCHEMA_VERSION = 1
MPC, BS, PID, NMPC = "lmpc", "bs", "mbpid", "nmpc"
PAPER_THREE = (PID, BS, MPC)
LABELS = {PID: "MB-PID", BS: "BS", MPC: "MPC (Laguerre)", NMPC: "NMPC"}


def label(name: str) -> str:
    return LABELS.get(name, name)


# --------------------------------------------------------------------------------------------
# A small JSON Schema validator (the keywords metrics.schema.json uses)
# --------------------------------------------------------------------------------------------

def load_schema() -> dict:
    return json.loads(SCHEMA_PATH.read_text())


_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
}


def schema_errors(instance, schema: dict | None = None) -> list[str]:
    """Every violation of ``schema`` (default metrics.schema.json) by ``instance``, as
    ``"<json path>: <what>"`` strings; empty when valid.

    Supports ``$ref`` (local ``#/$defs/...``), ``type``, ``const``, ``enum``, ``properties``,
    ``required``, ``additionalProperties``, ``propertyNames``, ``minProperties``, ``items``,
    ``oneOf``, ``anyOf``, ``minimum``, ``maximum``, ``exclusiveMinimum``, ``minLength``,
    ``pattern``.
    """
    root = schema if schema is not None else load_schema()
    errors: list[str] = []
    _check(instance, root, root, "$", errors)
    return errors


def validate(instance, schema: dict | None = None) -> None:
    """Raise ``ValueError`` listing (up to 5) violations of the schema."""
    errs = schema_errors(instance, schema)
    if errs:
        raise ValueError(f"metrics do not follow {SCHEMA_PATH.name}: " + "; ".join(errs[:5]))


def _resolve(ref: str, root: dict) -> dict:
    if not ref.startswith("#/"):
        raise ValueError(f"$ref={ref!r}: only local references are supported")
    node = root
    for part in ref[2:].split("/"):
        node = node[part]
    return node


def _check(v, s: dict, root: dict, path: str, errors: list) -> None:
    if "$ref" in s:
        _check(v, _resolve(s["$ref"], root), root, path, errors)
    if "type" in s:
        types = s["type"] if isinstance(s["type"], list) else [s["type"]]
        if not any(_TYPES[t](v) for t in types):
            errors.append(f"{path}: {type(v).__name__} {_short(v)} is not of type {'/'.join(types)}")
            return
    if "const" in s and v != s["const"]:
        errors.append(f"{path}: {_short(v)} is not {s['const']!r}")
    if "enum" in s and v not in s["enum"]:
        errors.append(f"{path}: {_short(v)} is not one of {s['enum']}")
    if _TYPES["number"](v):
        if "minimum" in s and v < s["minimum"]:
            errors.append(f"{path}: {v} < minimum {s['minimum']}")
        if "maximum" in s and v > s["maximum"]:
            errors.append(f"{path}: {v} > maximum {s['maximum']}")
        if "exclusiveMinimum" in s and v <= s["exclusiveMinimum"]:
            errors.append(f"{path}: {v} <= exclusive minimum {s['exclusiveMinimum']}")
    if isinstance(v, str):
        if "minLength" in s and len(v) < s["minLength"]:
            errors.append(f"{path}: string shorter than {s['minLength']}")
        if "pattern" in s and not re.search(s["pattern"], v):
            errors.append(f"{path}: {v!r} does not match {s['pattern']!r}")
    if isinstance(v, dict):
        for k in s.get("required", ()):
            if k not in v:
                errors.append(f"{path}: required property {k!r} is missing")
        if "minProperties" in s and len(v) < s["minProperties"]:
            errors.append(f"{path}: fewer than {s['minProperties']} properties")
        props = s.get("properties", {})
        for k, val in v.items():
            if "propertyNames" in s:
                _check(k, s["propertyNames"], root, f"{path}[name {k!r}]", errors)
            if k in props:
                _check(val, props[k], root, f"{path}.{k}", errors)
            elif "additionalProperties" in s:
                ap = s["additionalProperties"]
                if ap is False:
                    errors.append(f"{path}: property {k!r} is not allowed")
                elif isinstance(ap, dict):
                    _check(val, ap, root, f"{path}.{k}", errors)
    if isinstance(v, list) and isinstance(s.get("items"), dict):
        for i, item in enumerate(v):
            _check(item, s["items"], root, f"{path}[{i}]", errors)
    if "oneOf" in s:
        n_ok = 0
        sub_errs = []
        for sub in s["oneOf"]:
            e: list = []
            _check(v, sub, root, path, e)
            n_ok += not e
            sub_errs.append(e)
        if n_ok != 1:
            detail = min(sub_errs, key=len)[:2] if n_ok == 0 else []
            errors.append(f"{path}: matches {n_ok} of the oneOf alternatives (exactly 1 needed)"
                          + (f" — closest fails: {'; '.join(detail)}" if detail else ""))
    if "anyOf" in s:
        subs = []
        for sub in s["anyOf"]:
            e = []
            _check(v, sub, root, path, e)
            subs.append(e)
        if all(subs):
            errors.append(f"{path}: matches none of the anyOf alternatives")


def _short(v) -> str:
    t = repr(v)
    return t if len(t) < 40 else t[:37] + "..."


# --------------------------------------------------------------------------------------------
# Conclusions: the paper's claims, computed from the numbers
# --------------------------------------------------------------------------------------------

def _cell(metrics: dict, study: str, task: str, ctrl: str, variant: str | None = None):
    """(cell, None) or (None, why it is missing)."""
    sec = metrics.get(study, {})
    if task not in sec:
        return None, f"Task {task} was not part of the {study} study"
    row = sec[task].get(ctrl)
    if row is None:
        return None, f"{ctrl} was not part of the {study} study"
    if variant is not None:
        if row.get("available") is False and "reason" in row:
            return None, f"{ctrl}: {row['reason']}"
        if variant not in row:
            return None, f"{ctrl} has no {study} entry {variant!r}"
        row = row[variant]
    if not row.get("available", False):
        return None, f"{ctrl}: {row.get('reason', 'unavailable')}"
    return row, None


def _value(metrics, study, task, ctrl, key, variant=None):
    cell, why = _cell(metrics, study, task, ctrl, variant)
    if cell is None:
        return None, why
    v = cell.get(key)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None, f"{ctrl}: no {key} (all runs failed: {'; '.join(cell.get('errors', [])[:1])})"
    return float(v), None


_UNITS = {"E_J": ("E", 1e-6, "MJ"), "G": ("G", 1.0, "m s"), "PI": ("PI", 1.0, "W m")}


def _fmt_metric(key: str, v: float) -> str:
    name, scale, unit = _UNITS.get(key, (key, 1.0, ""))
    return f"{v * scale:.4g} {unit}".strip()


def _claim(cid, text, source, kind="paper"):
    return {"id": cid, "claim": text, "source": source, "kind": kind, "holds": None, "evidence": ""}


def _extreme(metrics, cid, text, source, task, key, target, among, lowest=True, kind="paper"):
    c = _claim(cid, text, source, kind)
    vals, missing = {}, []
    for ctrl in among:
        v, why = _value(metrics, "performance", task, ctrl, key)
        if v is None:
            missing.append(why)
        else:
            vals[ctrl] = v
    listing = ", ".join(f"{label(k)} {_fmt_metric(key, v)}" for k, v in vals.items())
    if missing:
        c["evidence"] = "cannot be judged: " + "; ".join(missing) + (f" (have: {listing})"
                                                                    if listing else "")
        return c
    others = [v for k, v in vals.items() if k != target]
    c["holds"] = bool(vals[target] < min(others)) if lowest else bool(vals[target] > max(others))
    order = sorted(vals, key=vals.get, reverse=not lowest)
    c["evidence"] = (f"Task {task} {_UNITS.get(key, (key,))[0]}: {listing}; "
                     f"{'lowest' if lowest else 'highest'} is {label(order[0])}")
    return c


def _sweep_lowest(metrics, cid, text, source, task, key, target, among, kind="paper"):
    c = _claim(cid, text, source, kind)
    sec = metrics.get("robustness", {}).get(task)
    if sec is None:
        c["evidence"] = f"cannot be judged: Task {task} was not part of the robustness study"
        return c
    rows = {}
    for ctrl in among:
        row = sec.get(ctrl)
        if row is None or row.get("available") is False and "reason" in row:
            why = f"{ctrl} was not part of the study" if row is None else f"{ctrl}: {row['reason']}"
            c["evidence"] = "cannot be judged: " + why
            return c
        rows[ctrl] = row
    masses = sorted(set.intersection(*(set(r) for r in rows.values())), key=float)
    if not masses:
        c["evidence"] = "cannot be judged: no mass increase common to all controllers"
        return c
    fails, missing = [], []
    for m in masses:
        vals = {}
        for ctrl in among:
            v, why = _value(metrics, "robustness", task, ctrl, key, m)
            if v is None:
                missing.append(f"+{float(m) * 100:g} %: {why}")
            else:
                vals[ctrl] = v
        if len(vals) < len(among):
            continue
        best = min(vals, key=vals.get)
        if best != target:
            fails.append(f"+{float(m) * 100:g} %: {label(best)} {_fmt_metric(key, vals[best])} "
                         f"< {label(target)} {_fmt_metric(key, vals[target])}")
    if missing:
        c["evidence"] = "cannot be judged: " + "; ".join(missing[:3])
        return c
    c["holds"] = not fails
    span = ", ".join(f"+{float(m) * 100:g}" for m in masses)
    c["evidence"] = (f"Task {task}, mass {span} %: " + ("lowest PI at every mass" if not fails
                     else "not lowest at " + "; ".join(fails)))
    return c


def _parasitic_rel(metrics, task, ctrl):
    """Relative change of E (on vs off), or (None, why)."""
    on, why = _value(metrics, "parasitic", task, ctrl, "E_J", "on")
    if on is None:
        return None, why
    off, why = _value(metrics, "parasitic", task, ctrl, "E_J", "off")
    if off is None:
        return None, why
    return (on - off) / off, None


def _parasitic_changes(metrics, c, task, among) -> tuple[dict | None, str]:
    """Relative change of E with the reduction on per controller of ``among``, and their
    listing; ``None`` (and ``c["evidence"]`` saying what is missing) when one is missing."""
    rels, missing = {}, []
    for ctrl in among:
        r, why = _parasitic_rel(metrics, task, ctrl)
        if r is None:
            missing.append(why)
        else:
            rels[ctrl] = r
    listing = ", ".join(f"{label(k)} {100 * r:+.2f} %" for k, r in rels.items())
    if missing:
        c["evidence"] = "cannot be judged: " + "; ".join(missing) + (f" (have: {listing})"
                                                                    if listing else "")
        return None, listing
    return rels, listing


def _parasitic_lowers(metrics, cid, text, source, task, among):
    c = _claim(cid, text, source)
    rels, listing = _parasitic_changes(metrics, c, task, among)
    if rels is None:
        return c
    c["holds"] = all(r < 0 for r in rels.values())
    c["evidence"] = f"Task {task}, change of E with the reduction on: {listing}"
    return c


def _parasitic_most(metrics, cid, text, source, task, target, among):
    c = _claim(cid, text, source)
    rels, listing = _parasitic_changes(metrics, c, task, among)
    if rels is None:
        return c
    most = min(rels, key=rels.get)           # most negative change = largest saving
    c["holds"] = bool(most == target and rels[target] < 0)
    c["evidence"] = f"Task {task}, change of E: {listing}; largest saving: {label(most)}"
    return c


def _pair(metrics, cid, text, source, task, key, better, worse, kind="extra"):
    c = _claim(cid, text, source, kind)
    a, why_a = _value(metrics, "performance", task, better, key)
    b, why_b = _value(metrics, "performance", task, worse, key)
    if a is None or b is None:
        c["evidence"] = "cannot be judged: " + "; ".join(w for w in (why_a, why_b) if w)
        return c
    c["holds"] = bool(a < b)
    c["evidence"] = (f"Task {task}: {label(better)} {_fmt_metric(key, a)} vs "
                     f"{label(worse)} {_fmt_metric(key, b)} ({100 * (a - b) / b:+.1f} %)")
    return c


def evaluate_conclusions(metrics: dict) -> list[dict]:
    """The paper's conclusions (Sec. V and VI), and the NMPC's place among them, each with
    ``holds`` True/False (or None where a controller or study is missing) and the evidence."""
    P = PAPER_THREE
    out = [
        _extreme(metrics, "mpc_lowest_pi_A", "MPC has the lowest PI in Task A",
                 "Sec. V-A, Table V", "A", "PI", MPC, P),
        _extreme(metrics, "mpc_lowest_pi_B", "MPC has the lowest PI in Task B",
                 "Sec. V-B, Table XV", "B", "PI", MPC, P),
        _sweep_lowest(metrics, "mpc_lowest_pi_mass_A",
                      "MPC keeps the lowest PI through the whole mass sweep in Task A",
                      "Sec. V-A, Tables VII-IX", "A", "PI", MPC, P),
        _sweep_lowest(metrics, "mpc_lowest_pi_mass_B",
                      "MPC keeps the lowest PI through the whole mass sweep in Task B",
                      "Sec. V-B, Tables XVII-XIX", "B", "PI", MPC, P),
        _extreme(metrics, "bs_lowest_g_B", "BS has the best accuracy (lowest G) in Task B",
                 "Sec. V-B, Tables XV, XX", "B", "G", BS, P),
        _extreme(metrics, "bs_highest_e_B", "BS has the highest energy consumption in Task B",
                 "Sec. V-B, Tables XV, XVIII", "B", "E_J", BS, P, lowest=False),
        _extreme(metrics, "bs_highest_e_A", "BS has the highest energy consumption in Task A",
                 "Sec. V-A, Table V", "A", "E_J", BS, P, lowest=False),
        _extreme(metrics, "mbpid_lowest_e_B", "MB-PID has the lowest energy consumption in Task B",
                 "Sec. V-B, Tables XV, XIX", "B", "E_J", PID, P),
        _parasitic_lowers(metrics, "parasitic_lowers_e_A",
                          "Parasitic-thrust reduction lowers the energy of every controller in "
                          "Task A", "Sec. V-A, Table VI", "A", P),
        _parasitic_lowers(metrics, "parasitic_lowers_e_B",
                          "Parasitic-thrust reduction lowers the energy of every controller in "
                          "Task B", "Sec. V-B, Table XVI", "B", P),
        _parasitic_most(metrics, "parasitic_most_bs_A",
                        "Parasitic-thrust reduction saves the most energy for BS in Task A",
                        "Sec. V-A, Table VI", "A", BS, P),
        _parasitic_most(metrics, "parasitic_most_bs_B",
                        "Parasitic-thrust reduction saves the most energy for BS in Task B",
                        "Sec. V-B, Table XVI", "B", BS, P),
    ]
    for task in ("A", "B"):
        out.append(_pair(metrics, f"nmpc_pi_below_mpc_{task}",
                         f"NMPC has a lower PI than the Laguerre MPC in Task {task}",
                         "extra: constrained NMPC (issue 6)", task, "PI", NMPC, MPC))
        out.append(_pair(metrics, f"nmpc_e_below_mpc_{task}",
                         f"NMPC uses less energy than the Laguerre MPC in Task {task}",
                         "extra: energy term of the NMPC cost", task, "E_J", NMPC, MPC))
        out.append(_sweep_lowest(metrics, f"nmpc_lowest_pi_mass_{task}",
                                 f"NMPC has the lowest PI of all four controllers through the "
                                 f"mass sweep in Task {task}", "extra: robustness of the NMPC",
                                 task, "PI", NMPC, PAPER_CONTROLLERS, kind="extra"))
    return out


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
    m = json.loads(json.dumps(_jsonable(result.metrics)))
    from ocp.registry import available_controllers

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
        from .tasks import get_task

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
    metrics["conclusions"] = evaluate_conclusions(metrics)
    metrics = _jsonable(metrics)
    validate(metrics)
    return metrics


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------

def _num(v, digits=4, scale=1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    x = v * scale
    if abs(x) >= 1e5 or (0 < abs(x) < 1e-3):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _pm(cell: dict, key: str, scale=1.0, digits=4) -> str:
    v = cell.get(key)
    s = _num(v, digits, scale)
    sd = (cell.get("std") or {}).get(key)
    if v is not None and cell.get("n_runs", 1) > 1 and sd is not None:
        s += f" ± {_num(sd, 2, scale)}"
    return s


def _md_table(header: list, rows: list) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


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
              "on rate bound [%]", "step time median / max [ms]", "aggressiveness", "note"]
    rows = []
    for c, cell in metrics["performance"].get(task, {}).items():
        if not cell.get("available"):
            rows.append([label(c)] + ["—"] * 11 + [_status_note(cell)])
            continue
        share = cell.get("in_target_share")
        rows.append([
            label(c), _pm(cell, "E_J", 1e-6), _pm(cell, "G"), _pm(cell, "PI"),
            _pm(cell, "d_max_m"), _pm(cell, "time_to_target_s"),
            "—" if share is None else f"{100 * share:.0f} %",
            _pm(cell, "max_thrust_N", 1e-3), _pm(cell, "thrust_on_bound_pct", digits=3),
            _pm(cell, "angle_rate_on_bound_pct", digits=3),
            f"{_num(cell.get('solve_time_median_ms'), 3)} / {_num(cell.get('solve_time_max_ms'), 3)}",
            _num(cell.get("aggressiveness"), 4), _status_note(cell)])
    return _md_table(header, rows)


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
        rows.append([label(c), _pm(on, "E_J", 1e-6), _pm(off, "E_J", 1e-6),
                     "—" if rel is None else f"{100 * rel:+.1f}", _pm(on, "G"), _pm(off, "G"),
                     _pm(on, "PI"), _pm(off, "PI"),
                     "; ".join(n for n in (_status_note(on), _status_note(off)) if n)])
    return _md_table(header, rows)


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
        rows.append([f"+{float(mk) * 100:g}", _pm(cell, "E_J", 1e-6), _pm(cell, "G"),
                     _pm(cell, "PI"), _pm(cell, "d_max_m"),
                     "—" if share is None else f"{100 * share:.0f} %", _status_note(cell)])
    return _md_table(header, rows)


def conclusions_table(conclusions: list) -> str:
    mark = {True: "holds", False: "does not hold", None: "—"}
    rows = [[c["claim"] + ("" if c.get("kind") == "paper" else " *(extra)*"),
             c.get("source", ""), f"**{mark[c['holds']]}**", c["evidence"].replace("|", "/")]
            for c in conclusions]
    return _md_table(["claim", "source", "ours", "evidence"], rows)


# --------------------------------------------------------------------------------------------
# Figures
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
    from .plots import plot_jets, plot_path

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
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        with ProcessPoolExecutor(n, mp_context=ctx) as ex:
            list(ex.map(_render, jobs_list))
    else:
        for job in jobs_list:
            _render(job)
    return figures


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
            rows = [[label(c), _num(t["aggressiveness"]), _num(t["d_max_m"]),
                     "yes" if t["matched"] else "no", len(t["evaluations"]), t["message"]]
                    for c, t in tuning.items()]
            lines += [_md_table(["controller", "aggressiveness", "d_max [m]", "matched", "runs",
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
    if metrics["failures"]:
        lines += ["## Failed runs", "", _md_table(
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
    _atomic_write(out / "metrics.json", lambda f: json.dump(metrics, f, indent=1))
    text = render_report(metrics, figs, title)
    _atomic_write(out / "report.md", lambda f: f.write(text))
    return metrics


def print_summary(metrics: dict, stream=None) -> None:
    """A short console view: PI per task and the conclusions' marks."""
    stream = stream or sys.stdout
    for task, sec in metrics["performance"].items():
        cells = [f"{label(c)} {_num(v.get('PI'))}" for c, v in sec.items() if v.get("available")]
        stream.write(f"  Task {task} PI [W m]: {', '.join(cells) or '—'}\n")
    mark = {True: "holds", False: "does not hold", None: "n/a"}
    for c in metrics["conclusions"]:
        stream.write(f"  [{mark[c['holds']]:>13}] {c['claim']}\n")


__all__ = ["build_report", "evaluate_conclusions", "finalize_metrics", "load_schema",
           "make_figures", "mass_key", "render_report", "schema_errors", "validate"]
