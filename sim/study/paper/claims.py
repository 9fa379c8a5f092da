"""The paper's conclusions (Sec. V and VI) and the NMPC's place among them, judged from the
numbers of ``metrics.json`` alone (:func:`evaluate_conclusions`), so that crafted numbers test
them. Each conclusion says whether it holds (``None`` where a controller or study is missing)
and gives its evidence as a sentence of the computed numbers.
"""

from __future__ import annotations

import math

from ocp.registry import label

from .options import PAPER_CONTROLLERS

MPC, BS, PID, NMPC = "lmpc", "bs", "mbpid", "nmpc"
#: The paper's three controllers (its conclusions are about them).
PAPER_THREE = (PID, BS, MPC)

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


def _ratio(a: float, b: float) -> float | None:
    return a / b if b else None


def _quantity(c: dict, name: str, value: float | None, below: bool, threshold: float,
              unit: str = "", against: str | None = None, at: str | None = None,
              also: str = "") -> None:
    """Record in ``c`` the number the conclusion compares (``value``; the conclusion holds when
    it is below ``threshold``, or above where ``below`` is false, and ``also``), the controller
    it is compared with and the mass increase that decides (a sweep's worst): what
    :mod:`~sim.study.paper.seeds` summarises over the seeds. Not recorded where ``value`` is
    not finite (a zero in a ratio's denominator)."""
    if value is None or not math.isfinite(value):
        return
    c["quantity"] = {"name": name, "value": float(value), "unit": unit,
                     "holds_if": f"{'<' if below else '>'} {threshold:g}{also}",
                     "threshold": float(threshold), "against": against, "at": at}


def _gather(c: dict, among, value, show) -> tuple[dict | None, str]:
    """``value(ctrl) -> (v, why)`` per controller of ``among`` and their listing (``show(v)``
    after each label); ``None`` (and ``c["evidence"]`` saying what is missing) when one is
    missing."""
    vals, missing = {}, []
    for ctrl in among:
        v, why = value(ctrl)
        if v is None:
            missing.append(why)
        else:
            vals[ctrl] = v
    listing = ", ".join(f"{label(k)} {show(v)}" for k, v in vals.items())
    if missing:
        c["evidence"] = "cannot be judged: " + "; ".join(missing) + (f" (have: {listing})"
                                                                    if listing else "")
        return None, listing
    return vals, listing


def _extreme(metrics, cid, text, source, task, key, target, among, lowest=True, kind="paper"):
    c = _claim(cid, text, source, kind)
    vals, listing = _gather(c, among, lambda ctrl: _value(metrics, "performance", task, ctrl, key),
                            lambda v: _fmt_metric(key, v))
    if vals is None:
        return c
    others = {k: v for k, v in vals.items() if k != target}
    rival = (min if lowest else max)(others, key=others.get)
    c["holds"] = (bool(vals[target] < others[rival]) if lowest
                  else bool(vals[target] > others[rival]))
    _quantity(c, f"{_UNITS.get(key, (key,))[0]} ratio", _ratio(vals[target], others[rival]),
              lowest, 1.0, against=rival)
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
    fails, missing, worst = [], [], None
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
        rival = min((k for k in vals if k != target), key=vals.get)
        ratio = _ratio(vals[target], vals[rival])
        if ratio is not None and (worst is None or ratio > worst[0]):
            worst = (ratio, rival, m)
        if best != target:
            fails.append(f"+{float(m) * 100:g} %: {label(best)} {_fmt_metric(key, vals[best])} "
                         f"< {label(target)} {_fmt_metric(key, vals[target])}")
    if missing:
        c["evidence"] = "cannot be judged: " + "; ".join(missing[:3])
        return c
    c["holds"] = not fails
    if worst is not None:
        _quantity(c, f"worst {_UNITS.get(key, (key,))[0]} ratio over the masses", worst[0], True,
                  1.0, against=worst[1], at=worst[2])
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
    return _gather(c, among, lambda ctrl: _parasitic_rel(metrics, task, ctrl),
                   lambda r: f"{100 * r:+.2f} %")


def _parasitic_lowers(metrics, cid, text, source, task, among):
    c = _claim(cid, text, source)
    rels, listing = _parasitic_changes(metrics, c, task, among)
    if rels is None:
        return c
    c["holds"] = all(r < 0 for r in rels.values())
    least = max(rels, key=rels.get)
    _quantity(c, "largest ΔE", 100.0 * rels[least], True, 0.0, "%", against=least)
    c["evidence"] = f"Task {task}, change of E with the reduction on: {listing}"
    return c


def _parasitic_most(metrics, cid, text, source, task, target, among):
    c = _claim(cid, text, source)
    rels, listing = _parasitic_changes(metrics, c, task, among)
    if rels is None:
        return c
    most = min(rels, key=rels.get)           # most negative change = largest saving
    c["holds"] = bool(most == target and rels[target] < 0)
    rival = min((k for k in rels if k != target), key=rels.get)
    _quantity(c, f"{label(target)}'s ΔE minus the lowest other's",
              100.0 * (rels[target] - rels[rival]), True, 0.0, "pp", against=rival,
              also=f" and {label(target)}'s ΔE < 0")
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
    _quantity(c, f"{_UNITS.get(key, (key,))[0]} ratio", _ratio(a, b), True, 1.0, against=worse)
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
                         "extra: constrained NMPC", task, "PI", NMPC, MPC))
        out.append(_pair(metrics, f"nmpc_e_below_mpc_{task}",
                         f"NMPC uses less energy than the Laguerre MPC in Task {task}",
                         "extra: energy term of the NMPC cost", task, "E_J", NMPC, MPC))
        out.append(_sweep_lowest(metrics, f"nmpc_lowest_pi_mass_{task}",
                                 f"NMPC has the lowest PI of all four controllers through the "
                                 f"mass sweep in Task {task}", "extra: robustness of the NMPC",
                                 task, "PI", NMPC, PAPER_CONTROLLERS, kind="extra"))
    return out


__all__ = ["PAPER_THREE", "evaluate_conclusions"]
