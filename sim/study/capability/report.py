"""``capability.json`` and ``capability.md``: the document of a capability analysis and its
markdown report.

The JSON follows ``sim/data/capability.schema.json`` (its shape:
:mod:`sim.study.capability.result`), checked with ``jsonschema`` as ``metrics.json`` is. The
``dynamic`` section is filled by the dynamic analysis: one entry per controller, the static
shape (``directions_deg``, ``cases``) plus ``runs``, ``footprint`` and, for cases a controller
cannot run, ``unavailable``. :func:`render_markdown` prints whatever entries it finds there as
the static ones, so the dynamic analysis only fills the document.
"""

from __future__ import annotations

import datetime as _dt
import json
from importlib import resources

from ...io import all_versions, jsonable
from ..schema import schema_errors
from ..tables import markdown_table
from .figures import CASE_LABEL
from .result import CASES, FAILURES, CapabilityCurve, dnv_label, dnv_numbers
from .seeds import PERCENTILES

SCHEMA_PATH = resources.files("sim.data") / "capability.schema.json"
SCHEMA_VERSION = 1

DIRECTION_CONVENTION = ("direction the wind, waves and current (collinear) go towards, relative "
                        "to the heading, in degrees from the body x-axis towards the y-axis")


def load_schema() -> dict:
    """The JSON Schema of ``capability.json``."""
    return json.loads(SCHEMA_PATH.read_text())


def validate(document: dict) -> None:
    """Raise ``ValueError`` listing (up to 5) violations of the schema."""
    errs = schema_errors(document, load_schema())
    if errs:
        raise ValueError(f"capability document does not follow {SCHEMA_PATH.name}: "
                         + "; ".join(errs[:5]))


def settings_entry(config, relation, J_max: float) -> dict:
    """``settings``: the relationship file, current, utilisation limit, footprint, ..."""
    return {"relation_file": relation.path, "relation": relation.describe(),
            "current_speed_m_s": relation.current_speed_m_s,
            "current": "table" if relation.current_follows_table else "constant",
            "utilisation_limit": config.utilisation_limit, "thrust_loss": config.thrust_loss,
            "footprint": config.footprint(),
            "directions_deg": list(config.directions_deg),
            "direction_convention": DIRECTION_CONVENTION, "wave_spectrum": config.wave_spectrum,
            "wind_tolerance_m_s": config.wind_tolerance_m_s, "J_max_N": J_max,
            "dynamic": config.dynamic, "controllers": list(config.controllers),
            "failure_mode": config.failure_mode,
            "seed0": config.seed0, "seeds": config.seeds,
            "seed_pass_fraction": config.seed_pass_fraction,
            "figure_convention": config.convention,
            # only a selection is recorded: a document of every case keeps its shape
            **({"cases": list(config.cases)} if tuple(config.cases) != CASES else {})}


def static_entry(curves: dict, worst: CapabilityCurve | None, worst_case: tuple,
                 cpu_time_s: float | None = None) -> dict:
    """``static``: directions, the four cases, the worst single failure and DNV-ST-0111's
    ``dnv_numbers`` (:func:`~sim.study.capability.result.dnv_numbers`)."""
    first = curves[next(iter(curves))]
    entry = {"directions_deg": list(first.directions_deg),
             "cases": {c: curves[c].to_dict() for c in CASES if c in curves},
             "method": "max V s.t. jet_wrench(J, phi) + mean load(V) = 0, IPOPT (eq. 8)"}
    if worst is not None:
        entry["worst_failure"] = {**worst.to_dict(), "case": list(worst_case)}
    if cpu_time_s is not None:
        entry["cpu_time_s"] = cpu_time_s
    entry["dnv_numbers"] = dnv_numbers(entry)
    return entry


def build_document(settings: dict, static: dict, dynamic: dict | None = None,
                   command: str = "capability", argv=None) -> dict:
    """The whole ``capability.json`` content, validated (each dynamic entry given its
    ``dnv_numbers``)."""
    for entry in (dynamic or {}).values():
        if entry.get("cases") and "dnv_numbers" not in entry:
            entry["dnv_numbers"] = dnv_numbers(entry)
    doc = jsonable({
        "schema_version": SCHEMA_VERSION, "command": command,
        "argv": list(argv) if argv is not None else None,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "settings": settings, "static": static, "dynamic": dynamic or {},
        "software": all_versions(),
    })
    validate(doc)
    return doc


# --- markdown ----------------------------------------------------------------------------------
def _cell(entry: dict, i: int) -> str:
    return f"{entry['limit_wind_speed_m_s'][i]:.1f} ({entry['dp_number'][i]})"


def capability_table(section: dict) -> str:
    """Per direction: each case's limit [m/s] (DP number), and the worst failure if present."""
    cases = [c for c in CASES if c in section["cases"]]
    head = ["direction [deg]"] + [CASE_LABEL[c] for c in cases]
    worst = section.get("worst_failure")
    if worst is not None:
        head += ["worst failure", "which"]
    rows = []
    for i, d in enumerate(section["directions_deg"]):
        row = [f"{d:g}"] + [_cell(section["cases"][c], i) for c in cases]
        if worst is not None:
            row += [_cell(worst, i), worst["case"][i].replace("_failed", "").replace("_", " ")]
        rows.append(row)
    return markdown_table(head, rows)


def _excursion_cell(e: dict, i: int) -> str:
    r = [(e.get(f"radius_p{q}_m") or [None] * (i + 1))[i] for q in PERCENTILES]
    h = [(e.get(f"heading_error_p{q}_deg") or [None] * (i + 1))[i] for q in PERCENTILES]
    if any(v is None for v in r + h):
        return "-"
    held = (e.get("held_fraction") or [None] * (i + 1))[i]
    return ("/".join(f"{v:.1f}" for v in r) + " m, " + "/".join(f"{v:.1f}" for v in h) + "°"
            + (f" ({held:.0%} held)" if held is not None and held < 1 else ""))


def excursion_table(section: dict) -> str | None:
    """Per direction and case, the P50/P90/P99 of the radius and heading error after settling
    at the limit (``None`` for a section without them: the static one)."""
    cases = [c for c in CASES if "radius_p50_m" in section["cases"].get(c, {})]
    if not cases:
        return None
    rows = [[f"{d:g}"] + [_excursion_cell(section["cases"][c], i) for c in cases]
            for i, d in enumerate(section["directions_deg"])]
    return markdown_table(["direction [deg]"] + [CASE_LABEL[c] for c in cases], rows)


def summary_lines(section: dict) -> list[str]:
    """One line per case: the weakest direction, its limit and DP number."""
    out = []
    named = [(c, section["cases"][c]) for c in CASES if c in section["cases"]]
    if section.get("worst_failure") is not None:
        named.append(("worst_failure", section["worst_failure"]))
    for name, e in named:
        v = e["limit_wind_speed_m_s"]
        i = min(range(len(v)), key=v.__getitem__)
        j = max(range(len(v)), key=v.__getitem__)
        out.append(f"- **{CASE_LABEL.get(name, name)}**: DP number {min(e['dp_number'])} "
                   f"(weakest direction {section['directions_deg'][i]:g} deg, "
                   f"{v[i]:.1f} m/s; strongest {section['directions_deg'][j]:g} deg, "
                   f"{v[j]:.1f} m/s)")
    return out


def render_markdown(doc: dict, figures: dict | None = None) -> str:
    """``capability.md`` from the document (and the figures' relative paths)."""
    s = doc["settings"]
    st = doc["static"]
    lines = ["# DP capability of Vereniki", "",
             f"Relationship file `{s['relation_file']}`; {_current_words(s)}; utilisation limit "
             f"{s['utilisation_limit']:g} of the usable thrust, thrust loss factor "
             f"{s.get('thrust_loss', 1.0):g} (static analysis) on J_max = "
             f"{s['J_max_N'] / 1e3:g} kN per jet; {len(st['directions_deg'])} directions "
             f"({s['direction_convention']})"
             + (f"; the figures draw them in the {s['figure_convention']} convention "
                "(marine: bow up, clockwise, where the environment comes from)"
                if s.get("figure_convention") == "marine" else "") + ".", "",
             "## Static capability (mean loads balanced by the jets)", "",
             "Cells: limiting wind speed [m/s] (DP capability number = highest Beaufort number "
             "held; -1 = none). A limit equal to the relation's top "
             f"({s['relation']['rows'][-1]['wind_speed_m_s']:g} m/s) means the whole scale is "
             "held.", "", *_dnv_lines(st, "L1"), *summary_lines(st), ""]
    for key in ("polar", "utilisation"):
        if figures and key in figures:
            lines += [f"![{key}]({figures[key]})", ""]
    lines += [capability_table(st), ""]
    for ctrl, entry in (doc.get("dynamic") or {}).items():
        fp = entry.get("footprint", {})
        lines += [f"## Dynamic capability: {ctrl}", "",
                  f"Footprint {fp.get('radius_m', '?')} m, heading "
                  f"+-{fp.get('heading_tolerance_deg', '?')} deg after "
                  f"{fp.get('settling_time_s', '?')} s of {fp.get('duration_s', '?')} s; "
                  + ("a failure case's jet fails at the settling time (the transient); "
                     if s.get("failure_mode") == "transient" else "")
                  + f"{len(entry.get('runs', []))} runs"
                  + (f", {entry['unhealthy_runs']} of them unhealthy (too many failed steps)"
                     if entry.get("unhealthy_runs") else "") + ".", ""]
        for case, why in (entry.get("unavailable") or {}).items():
            lines.append(f"- {CASE_LABEL.get(case, case)}: not run ({why})")
        if entry.get("cases"):
            lines += ["", *_dnv_lines(entry, None), *summary_lines(entry), "",
                      capability_table(entry), ""]
            table = excursion_table(entry)
            if table is not None:
                seeds = s.get("seeds", 1)
                lines += ["Excursions at the limit: P50/P90/P99 of the radius and of the heading "
                          "error after the settling time, over the limit's "
                          + (f"{seeds} seeds (a probe holds when at least "
                             f"{s.get('seed_pass_fraction', 1.0):g} of them hold)"
                             if seeds > 1 else "run") + ".", "", table, ""]
        for key in (f"dynamic_{ctrl}", f"footprint_{ctrl}", "controllers"):
            if figures and key in figures and key in entry.get("figures", {key: None}):
                lines += [f"![{key}]({figures[key]})", ""]
    return "\n".join(lines).rstrip() + "\n"


def _current_words(settings: dict) -> str:
    if settings.get("current") == "table":
        return "current per Beaufort number from the relation's table"
    return f"current {settings['current_speed_m_s']:g} m/s (constant)"


def _dnv_lines(section: dict, level: str | None) -> list[str]:
    """DNV-ST-0111's numbers of a section: ``DP capability-L1(A,B,C,D)`` for the static one;
    the dynamic ones as Level 3 style (A,B,C,D)."""
    n = section.get("dnv_numbers")
    if n is None:
        return []
    label = dnv_label(n, level) if level else "Level 3 style (A,B,C,D) " + dnv_label(n, None)
    return [f"**{label}**: A intact, environment from within ±30° of the bow (the +x axis, jet "
            "A's corner: directions towards 150-210°); B intact, all round; C and D the same "
            "for the worst single failure.", ""]


def curves_from_document(doc: dict, section: str = "static") -> dict:
    """The :class:`CapabilityCurve` of each case in ``doc[section]`` (``"static"`` or a
    controller name under ``dynamic``)."""
    sec = doc["static"] if section == "static" else doc["dynamic"][section]
    return {c: CapabilityCurve.from_dict(c, sec["directions_deg"], e)
            for c, e in sec["cases"].items()}


__all__ = ["DIRECTION_CONVENTION", "FAILURES", "SCHEMA_PATH", "build_document",
           "capability_table", "curves_from_document", "excursion_table", "load_schema",
           "render_markdown", "settings_entry", "static_entry", "summary_lines", "validate"]
