"""A measured cause for every conclusion that does not hold, from the numbers of
``metrics.json`` alone: each gets a one-line ``cause`` and the runs it cites (``cause_runs``).

* An ordering of E, G or PI (:data:`CLAIMS`): the two controllers' E and G side by side, which
  factor decides PI, and where the paper's setting can be run, whether the claim holds with
  the variant (the paper's unit-weight backstepping, ``bs-paper``, from the parasitic-thrust
  study; it runs saturated at J_max as the paper's did, the guard does not refuse it).
* A parasitic-thrust claim: the angle error that eq. (11) acts on in the campaign's runs, and
  the regimes of the parasitic-thrust study in which the claim holds; for "BS saves the most",
  the saturated ``bs-paper`` pair, where the factor cannot act (ΔE ≈ 0).
* The Task B tuning of a controller that did not reach the wanted d_max: the search's own
  account.
* A conclusion that holds in some seeds and not in others (:mod:`~sim.study.paper.seeds`),
  whatever its judgement on the means: what differs between those seeds (:func:`seed_cause`):
  the quantity it compares in each group, the controller and mass that decide it, for a PI
  ordering the E and G behind the ratio, and whether the interval over the seeds straddles the
  threshold.
"""

from __future__ import annotations

from model import VerenikiParams
from ocp.registry import label

from ..parasitic.study import PAPER_THREE, saturation_text
from .seeds import fmt_quantity, is_mixed, split

#: What each conclusion compares: (kind, task, metric, target, among).
CLAIMS = {
    "mpc_lowest_pi_A": ("extreme", "A", "PI", "lmpc", PAPER_THREE),
    "mpc_lowest_pi_B": ("extreme", "B", "PI", "lmpc", PAPER_THREE),
    "mpc_lowest_pi_mass_A": ("sweep", "A", "PI", "lmpc", PAPER_THREE),
    "mpc_lowest_pi_mass_B": ("sweep", "B", "PI", "lmpc", PAPER_THREE),
    "bs_lowest_g_B": ("extreme", "B", "G", "bs", PAPER_THREE),
    "bs_highest_e_B": ("highest", "B", "E_J", "bs", PAPER_THREE),
    "bs_highest_e_A": ("highest", "A", "E_J", "bs", PAPER_THREE),
    "mbpid_lowest_e_B": ("extreme", "B", "E_J", "mbpid", PAPER_THREE),
    "parasitic_lowers_e_A": ("parasitic", "A", "every_controller_saves", None, PAPER_THREE),
    "parasitic_lowers_e_B": ("parasitic", "B", "every_controller_saves", None, PAPER_THREE),
    "parasitic_most_bs_A": ("parasitic", "A", "bs_saves_most", None, PAPER_THREE),
    "parasitic_most_bs_B": ("parasitic", "B", "bs_saves_most", None, PAPER_THREE),
    **{f"nmpc_pi_below_mpc_{t}": ("pair", t, "PI", "nmpc", ("lmpc",)) for t in "AB"},
    **{f"nmpc_e_below_mpc_{t}": ("pair", t, "E_J", "nmpc", ("lmpc",)) for t in "AB"},
    **{f"nmpc_lowest_pi_mass_{t}": ("sweep", t, "PI", "nmpc", PAPER_THREE + ("nmpc",))
       for t in "AB"},
}
#: The study's regimes with the paper's unit-weight BS, per task.
BS_PAPER_REGIMES = {"A": "A-bs-paper", "B": "B-bs-paper"}


def _pct(a, b):
    return 100.0 * (a - b) / b if a is not None and b else None


def _cell(metrics, task, ctrl, mass=None):
    if mass is None:
        c = metrics.get("performance", {}).get(task, {}).get(ctrl) or {}
    else:
        c = (metrics.get("robustness", {}).get(task, {}).get(ctrl) or {}).get(mass) or {}
    return c if c.get("available") else None


def _side_by_side(metrics, task, key, target, other, mass=None) -> tuple[str, list]:
    """``target`` against ``other``: E and G, which factor decides (for PI), the runs."""
    a, b = _cell(metrics, task, target, mass), _cell(metrics, task, other, mass)
    if a is None or b is None:
        return "", []
    dE, dG = _pct(a.get("E_J"), b.get("E_J")), _pct(a.get("G"), b.get("G"))
    where = f"Task {task}" + ("" if mass is None else f" at mass +{float(mass) * 100:g} %")
    text = (f"{where}: {label(target)} E {a['E_J'] / 1e6:.4g} MJ, G {a['G']:.4g} m s against "
            f"{label(other)} {b['E_J'] / 1e6:.4g} MJ, {b['G']:.4g} m s (E {dE:+.1f} %, "
            f"G {dG:+.1f} %)")
    if key == "PI" and dE is not None and dG is not None:
        worse = "E" if dE > dG else "G"
        text += (f"; PI = (E/T)(G/T) is decided by {label(target)}'s higher {worse}, a trade of "
                 "the shipped tunings (the paper's are not given) priced by the project's power "
                 "curve")
    elif key == "E_J":
        text += ("; E is the thrust each tuning holds, priced by the project's power curve "
                 "(the paper's is not given)")
    elif key == "G":
        text += "; G follows the tuning's bandwidth"
    if task == "B" and a.get("aggressiveness") is not None:
        text += " (Task B: aggressiveness matched to the same d_max)"
    return text, list(a.get("run_keys", [])) + list(b.get("run_keys", []))


def _others_best(metrics, task, key, target, among, highest=False, mass=None):
    vals = {c: (_cell(metrics, task, c, mass) or {}).get(key) for c in among if c != target}
    vals = {c: v for c, v in vals.items() if v is not None}
    if not vals:
        return None
    return (max if highest else min)(vals, key=vals.get)


def _bs_paper_row(metrics, task) -> dict | None:
    """The study's run pair of the paper's unit-weight BS (``bs-paper``) in ``task``, if any."""
    runs = (metrics.get("parasitic_study") or {}).get("runs", [])
    row = next((e for e in runs if e["regime"] == BS_PAPER_REGIMES.get(task)
                and e["controller"] == "bs-paper"), None)
    return row if row is not None and row.get("E_on") is not None else None


def _bs_paper(metrics, task, kind, key, among, shipped: str) -> tuple[str, list]:
    """Whether the BS claim holds with the paper's unit weights (``bs-paper``, which the guard
    lets saturate at J_max as the paper's simulation did), then ``shipped``, the side-by-side
    of the shipped BS; ``(shipped, [])`` when the study has no bs-paper run."""
    row = _bs_paper_row(metrics, task)
    if row is None:
        return shipped, []
    value = row[{"E_J": "E_on", "G": "G_on", "PI": "PI_on"}[key]]
    other = _others_best(metrics, task, key, "bs", among, highest=kind == "highest")
    ref = (_cell(metrics, task, other, None) or {}).get(key) if other else None
    holds = ref is not None and (value > ref if kind == "highest" else value < ref)
    cmd, bound = row.get("max_commanded_thrust_N"), row.get("thrust_on_bound_pct")
    paper = f"bs-paper, Task {task}: E {row['E_on'] / 1e6:.4g} MJ, G {row['G_on']:.4g} m s"
    if cmd is not None:
        paper += f", thrust command up to {cmd:.3g} N"
    if bound is not None:
        paper += f", on the {VerenikiParams().J_max / 1e3:g} kN bound {bound:.1f} % of the time"
    if ref is not None:
        unit = "MJ" if key == "E_J" else ("m s" if key == "G" else "W m")
        scale = 1e6 if key == "E_J" else 1.0
        paper += f"; {label(other)} {ref / scale:.4g} {unit}"
    if row["status"] != "ok":
        paper += f"; the runs did not finish cleanly: {(row['errors'] or [row['status']])[0][:160]}"
    text = (f"holds with the paper's unit weights ({paper}), not with the shipped weighted "
            f"Lyapunov function ({shipped})" if holds else
            f"does not hold with the paper's unit weights either ({paper}) nor with the shipped "
            f"weighted Lyapunov function ({shipped})")
    return text, [row["run_keys"]["on"], row["run_keys"]["off"]]


def _parasitic_cause(metrics, task, claim) -> tuple[str, list]:
    sec = metrics.get("parasitic", {}).get(task, {})
    errs, shares, keys = [], [], []
    for c in PAPER_THREE:
        on = (sec.get(c) or {}).get("on") or {}
        off = (sec.get(c) or {}).get("off") or {}
        if on.get("angle_error_mean_deg") is not None:
            errs.append(on["angle_error_mean_deg"])
            shares.append(100.0 * on.get("angle_error_above_30deg_fraction", 0.0))
        keys += list(on.get("run_keys", [])) + list(off.get("run_keys", []))
    text = ""
    if errs:
        text = (f"in Task {task} the jets sit near their commanded angles (mean |φ_des − φ| "
                f"{min(errs):.2g}-{max(errs):.2g}°, {max(shares):.2g} % of the time above 30° at "
                "most), so eq. (11)'s factor stays near 1 and changes little")
    study = metrics.get("parasitic_study")
    if study:
        where = study["claims"].get(claim) or []
        best = min((e for e in study["runs"] if e["dE_pct"] is not None),
                   key=lambda e: e["dE_pct"], default=None)
        if where:
            text += f"; the claim holds in the study's regimes {', '.join(where)}"
            keys += [k for e in study["runs"] if e["regime"] in where
                     for k in e["run_keys"].values()]
        elif best is not None:
            text += ("; it holds in none of the study's regimes (largest saving "
                     f"{label(best['controller'])} {best['dE_pct']:+.2f} % in {best['regime']})")
            keys += list(best["run_keys"].values())
    row = _bs_paper_row(metrics, task) if claim == "bs_saves_most" else None
    saturated = saturation_text(row) if row is not None else ""
    if saturated:
        text += f"; the paper's setting cannot show it: {saturated}"
        keys += list(row["run_keys"].values())
    return text, keys


def _sweep_cause(metrics, task, key, target, among) -> tuple[str, list]:
    rob = metrics.get("robustness", {}).get(task, {}).get(target) or {}
    for mass in sorted((m for m in rob if m not in ("available", "reason")), key=float):
        best = _others_best(metrics, task, key, target, among, mass=mass)
        cell = _cell(metrics, task, target, mass)
        if best is None or cell is None:
            continue
        if (_cell(metrics, task, best, mass) or {}).get(key, float("inf")) < cell.get(key):
            return _side_by_side(metrics, task, key, target, best, mass)
    return "", []


def cause_of(metrics: dict, claim: dict) -> tuple[str, list]:
    """The one-line measured cause of ``claim`` (a conclusion that does not hold) and the run
    keys it cites; ``("", [])`` where the numbers give none."""
    spec = CLAIMS.get(claim.get("id"))
    if spec is None:
        return "", []
    kind, task, key, target, among = spec
    if kind == "parasitic":
        return _parasitic_cause(metrics, task, key)
    if kind == "sweep":
        return _sweep_cause(metrics, task, key, target, among)
    if kind == "pair":
        return _side_by_side(metrics, task, key, target, among[0])
    other = _others_best(metrics, task, key, target, among, highest=kind == "highest")
    if other is None:
        return "", []
    text, keys = _side_by_side(metrics, task, key, target, other)
    if target == "bs" and text:
        text, more_keys = _bs_paper(metrics, task, kind, key, among, text)
        keys = keys + more_keys
    return text, keys


def _group_span(per: dict, seeds: list, q: dict) -> str:
    vals = [per[s]["value"] for s in seeds if per[s]["value"] is not None]
    if not vals:
        return "—"
    lo, hi = fmt_quantity(q, min(vals)), fmt_quantity(q, max(vals))
    return lo if lo == hi else f"{lo} to {hi}"


def _deciders(per: dict, seeds: list) -> str:
    """The controllers (and masses) compared with in ``seeds``, most frequent first."""
    names: dict = {}
    for s in seeds:
        p = per[s]
        if p.get("against"):
            name = label(p["against"]) + (f" at +{float(p['at']) * 100:g} %" if p.get("at")
                                          else "")
            names[name] = names.get(name, 0) + 1
    return ", ".join(sorted(names, key=lambda n: -names[n]))


def _e_and_g(views: dict, c: dict, seeds: list, per: dict) -> tuple[str, list]:
    """For a PI ordering: the mean change of E and of G of the conclusion's controller against
    the one it is compared with, over ``seeds``, and the runs of those cells."""
    spec = CLAIMS.get(c.get("id"))
    if spec is None or spec[2] != "PI" or spec[0] == "parasitic":
        return "", []
    _, task, _, target, _ = spec
    dE, dG, keys = [], [], []
    for s in seeds:
        p = per[s]
        if not p.get("against") or s not in views:
            continue
        a, b = _cell(views[s], task, target, p.get("at")), _cell(views[s], task, p["against"],
                                                                 p.get("at"))
        if a is None or b is None:
            continue
        e, g = _pct(a.get("E_J"), b.get("E_J")), _pct(a.get("G"), b.get("G"))
        if e is not None and g is not None:
            dE.append(e)
            dG.append(g)
        keys += list(a.get("run_keys", [])) + list(b.get("run_keys", []))
    if not dE:
        return "", keys
    return (f"{label(target)}'s E {sum(dE) / len(dE):+.1f} %, G {sum(dG) / len(dG):+.1f} %",
            keys)


def seed_cause(c: dict, views: dict | None = None) -> tuple[str, list]:
    """What differs between the seeds in which ``c`` holds and those in which it does not: the
    quantity it compares in each group and what decides it there (for a PI ordering, the mean
    change of E and G behind the ratio, from the seeds' metrics ``views``), and whether the
    interval over the seeds straddles the threshold; with the runs of the seeds in which it
    does not hold. ``("", [])`` unless it holds in some seeds and not in others."""
    if not is_mixed(c):
        return "", []
    held, not_held, _ = split(c)
    per = {p["seed"]: p for p in c["per_seed"]}
    q = c.get("quantity") or {"name": "quantity", "unit": ""}
    views = views or {}
    parts = []
    for word, seeds in (("holds", held), ("does not hold", not_held)):
        deciders = _deciders(per, seeds)
        eg, _ = _e_and_g(views, c, seeds, per)
        extra = "; ".join(x for x in (f"against {deciders}" if deciders else "", eg) if x)
        parts.append(f"{word} in seed{'s' if len(seeds) > 1 else ''} "
                     f"{', '.join(map(str, seeds))} ({q['name']} {_group_span(per, seeds, q)}"
                     + (f"; {extra}" if extra else "") + ")")
    text = " and ".join(parts)
    ci, threshold = q.get("ci95"), q.get("threshold")
    if ci and threshold is not None and ci[0] <= threshold <= ci[1]:
        text += (f"; the mean's 95 % interval [{fmt_quantity(q, ci[0])}, "
                 f"{fmt_quantity(q, ci[1])}] contains {threshold:g}"
                 + (f" {q['unit']}" if q.get("unit") else "")
                 + ": the margin is within the seed-to-seed spread")
    _, keys = _e_and_g(views, c, not_held, per)
    return text, keys


def add_causes(metrics: dict, views: dict | None = None) -> None:
    """Give every conclusion with ``holds: false`` its ``cause`` and ``cause_runs``, every one
    that holds in some seeds and not in others (the seeds' metrics ``views``, seed -> metrics)
    what differs between those seeds, and every Task B tuning that was not matched its
    ``cause`` (in place)."""
    for c in metrics.get("conclusions", []):
        seeds_text, seeds_keys = seed_cause(c, views)
        if c.get("holds") is False:
            text, keys = cause_of(metrics, c)
            text = "; ".join(t for t in (seeds_text, text) if t)
            c["cause"] = text or "no measured cause: the numbers of this campaign give none"
            c["cause_runs"] = list(dict.fromkeys(seeds_keys + keys))
        elif seeds_text:
            c["cause"] = seeds_text
            c["cause_runs"] = list(dict.fromkeys(seeds_keys))
    for rows in (metrics.get("tuning") or {}).values():
        for ctrl, t in rows.items():
            if not t.get("matched"):
                evals = ", ".join(f"{e['aggressiveness']:g} -> "
                                  + ("failed" if e["d_max_m"] is None else f"{e['d_max_m']:.2f} m")
                                  for e in t.get("evaluations", []))
                t["cause"] = (f"{label(ctrl)} did not reach d_max {t['target_d_max_m']:g} m: "
                              f"{t.get('message', '')} (aggressiveness -> d_max: {evals})")


__all__ = ["CLAIMS", "add_causes", "cause_of", "seed_cause"]
