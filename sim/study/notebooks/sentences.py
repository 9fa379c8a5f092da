"""Sentences of conclusion for the notebooks, each an f-string of computed numbers: none
states a result that the numbers do not show. The comparison of two controllers
(:func:`comparison_conclusions`, :func:`describe_environment`), step times
(:func:`step_time_conclusions`) and sweeps (:func:`sweep_conclusions`).
"""

from __future__ import annotations

import math

import numpy as np

from ocp.registry import label

from ...tasks import get_task
from .controller_runs import Comparison, metrics_rows
from .sweep import Sweep, sweep_stats


def _rel(a: float, b: float) -> float:
    """Relative difference of ``a`` to ``b`` [%]."""
    return 100.0 * (a - b) / b if b else math.nan


_PHRASES = {
    "E": "{lo} uses {pct:.1f} % less energy than {hi}: E = {vlo:.3g} MJ against {vhi:.3g} MJ.",
    "G": ("{lo} is the more accurate: G = {vlo:.4g} m s against {vhi:.4g} m s for {hi} "
          "({pct:.1f} % lower; G integrates the distance to the target pose, heading in rad)."),
    "PI": ("{lo} has the better (lower) PI = (E/T)(G/T): {vlo:.3g} W m against {vhi:.3g} W m for "
           "{hi} ({pct:.1f} % lower)."),
}


def _compare_phrase(kind: str, a_name: str, a: float, b_name: str, b: float) -> str:
    """Which of two values of metric ``kind`` (``E``, ``G``, ``PI``) is lower, and by how much."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return f"{kind} could not be compared ({a_name}: {a}, {b_name}: {b})."
    if a == b:
        return f"{a_name} and {b_name} have the same {kind} ({a:.4g})."
    lo, hi = (a_name, b_name) if a < b else (b_name, a_name)
    vlo, vhi = min(a, b), max(a, b)
    pct = 100.0 * (vhi - vlo) / vhi if vhi else math.nan
    return _PHRASES[kind].format(lo=lo, hi=hi, vlo=vlo, vhi=vhi, pct=pct)


def describe_environment(comp: Comparison) -> str:
    """One sentence on the sea of ``comp`` from its ``describe()``."""
    env = comp.environment or {}
    kind = env.get("kind", "?")
    if kind != "sea":
        return f"Environment: {kind} ({env})."
    c = env.get("config", {})
    dirs = env.get("directions_rad", {})
    towards = dirs.get("current")
    where = f", all pushing towards {math.degrees(towards):.0f}°" if towards is not None else ""
    return (f"Task {comp.task}, seed {comp.seed}: realistic sea — current {c.get('current_speed')}"
            f" m/s mean (Gauss-Markov, std {c.get('current_std')} m/s), {c.get('spectrum')} waves"
            f" H_s = {c.get('hs')} m, T_p = {c.get('tp')} s, wind {c.get('wind_speed')} m/s mean "
            f"with {c.get('wind_spectrum')} gusts{where}; the same realisation for every "
            "controller.")


def comparison_conclusions(comp: Comparison, a: str = "lmpc", b: str = "nmpc",
                           full_t_final: float | None = None) -> list[str]:
    """Sentences comparing controllers ``a`` and ``b`` of ``comp``, every number computed.

    Covers energy E, accuracy G, PI, the target, what each asked of the jets beyond their
    bounds, and the parasitic thrust. A controller that did not run is said so.
    """
    T_full = get_task(comp.task).t_final if full_t_final is None else full_t_final
    out = []
    if comp.t_final < T_full:
        out.append(f"These Task {comp.task} runs last {comp.t_final:g} s instead of "
                   f"{T_full:g} s (quick mode): the numbers exercise the pipeline and are not an "
                   "evaluation.")
    for name in (a, b):
        if name not in comp.results:
            out.append(f"{label(name)} did not run: {comp.unavailable.get(name, 'not requested')}.")
    if a not in comp.results or b not in comp.results:
        return out
    rows = {r["controller"]: r for r in metrics_rows(comp)}
    ra, rb = rows[a], rows[b]
    la, lb = label(a), label(b)
    out.append(f"Task {comp.task}, seed {comp.seed}, {comp.t_final:g} s: "
               + _compare_phrase("E", la, ra["E_MJ"], lb, rb["E_MJ"]))
    out.append(_compare_phrase("G", la, ra["G"], lb, rb["G"]))
    out.append(_compare_phrase("PI", la, ra["PI"], lb, rb["PI"]))
    for name, r in ((la, ra), (lb, rb)):
        if r["in_target_at_end"]:
            out.append(f"{name} ends inside the target (final error {r['final_error_m']:.2f} m) "
                       f"and stays there from t = {r['time_to_target_s']:.0f} s.")
        else:
            out.append(f"{name} does not end inside the target (final error "
                       f"{r['final_error_m']:.2f} m).")
    for name, r in ((la, ra), (lb, rb)):
        jmax = r["J_max"] / 1e3
        if r["thrust_over_bound_pct"] > 0:
            thrust = (f"commands more than {jmax:g} kN in {r['thrust_over_bound_pct']:.1f} % of "
                      f"its steps (peak {r['peak_thrust_command_N'] / 1e3:.1f} kN, "
                      f"{r['thrust_excess_impulse_Ns'] / 1e3:.1f} kN s asked for and not given)")
        else:
            thrust = (f"never commands more than {jmax:g} kN (peak "
                      f"{r['peak_thrust_command_N'] / 1e3:.1f} kN)")
        if r["rate_over_bound_pct"] > 0:
            rate = (f"asks for angle rates above {r['phi_rate_max']:g} rad/s in "
                    f"{r['rate_over_bound_pct']:.1f} % of its steps (peak "
                    f"{r['peak_rate_demand_rad_s']:.2f} rad/s)")
        else:
            rate = (f"never asks for an angle rate above {r['phi_rate_max']:g} rad/s (peak "
                    f"{r['peak_rate_demand_rad_s']:.2f} rad/s)")
        out.append(f"{name} {thrust} and {rate}; its jets turn at the rate bound in "
                   f"{r['rate_at_bound_pct']:.1f} % of its steps.")
    out.append(f"Parasitic thrust (normal to the commanded direction): {la} "
               f"{ra['parasitic_impulse_Ns'] / 1e3:.1f} kN s ({ra['parasitic_share_pct']:.2f} % of "
               f"its thrust impulse, peak {ra['parasitic_peak_N'] / 1e3:.2f} kN), {lb} "
               f"{rb['parasitic_impulse_Ns'] / 1e3:.1f} kN s ({rb['parasitic_share_pct']:.2f} %, "
               f"peak {rb['parasitic_peak_N'] / 1e3:.2f} kN).")
    return out


def step_time_conclusions(stats: dict, reference: str | None = None) -> list[str]:
    """Sentences on step times: each variant's median/p90/max and share of the control period,
    and the speed-up of every variant over ``reference`` at the median.

    Parameters
    ----------
    stats : dict
        Variant name -> :func:`step_time_stats`, or -> a string saying why it did not run.
    reference : str, optional
        The variant the others are compared with (e.g. the in-memory solver).
    """
    out = []
    for name, s in stats.items():
        if isinstance(s, str):
            out.append(f"{name}: not run — {s.rstrip('.')}.")
            continue
        if not s["n"]:
            out.append(f"{name}: no step time was recorded.")
            continue
        over = (f"{s['over_period']} of {s['n']} steps took longer than the period"
                if s["over_period"] else "no step took longer than the period")
        out.append(f"{name}: median {s['median_ms']:.3g} ms, p90 {s['p90_ms']:.3g} ms, max "
                   f"{s['max_ms']:.3g} ms per step over {s['n']} steps — "
                   f"{s['median_pct_of_period']:.2f} % of the {s['period_s']:g} s control period "
                   f"at the median; {over}.")
    ref = stats.get(reference) if reference else None
    if isinstance(ref, dict) and ref["n"]:
        for name, s in stats.items():
            if name == reference or isinstance(s, str) or not s["n"]:
                continue
            ratio = ref["median_ms"] / s["median_ms"] if s["median_ms"] > 0 else math.inf
            word = "faster" if ratio >= 1 else "slower"
            factor = ratio if ratio >= 1 else 1.0 / ratio
            out.append(f"At the median, {name} is {factor:.1f} × {word} than {reference}.")
    return out


def sweep_conclusions(sweep: Sweep, focus=("lmpc", "nmpc")) -> list[str]:
    """Sentences from a sweep, per task: which controller has the lowest mean E, G and PI at
    every mass increase (or where that changes); per controller how much PI changes from the
    lightest to the heaviest plant, the spread over seeds, the share of runs ending in the
    target; and at how many mass factors ``focus[1]`` has a lower mean PI than ``focus[0]``."""
    out = []
    for c, why in sweep.unavailable.items():
        out.append(f"{label(c)} is missing from the sweep: {why}.")
    for task in sweep.tasks:
        ctrls = [c for c in sweep.controllers if sweep.select(task, c)]
        incs = sorted({r["mass_increase"] for r in sweep.rows if r["task"] == task})
        n_seeds = len({r["seed"] for r in sweep.rows if r["task"] == task})
        where = (f"at every plant mass tested (+{100 * incs[0]:.0f} % to +{100 * incs[-1]:.0f} %, "
                 f"{n_seeds} seed(s) each)" if len(incs) > 1 else
                 f"at +{100 * incs[0]:.0f} % mass over {n_seeds} seed(s)")
        stats = {(c, k): sweep_stats(sweep, task, c, k) for c in ctrls for k in ("PI", "E_J", "G")}

        def mean_at(c, key, inc, stats=stats):
            st = stats[(c, key)]
            i = np.flatnonzero(np.isclose(st["mass_increase"], inc))
            return st["mean"][i[0]] if i.size else math.nan

        for key, name in (("PI", "PI"), ("E_J", "energy E"), ("G", "accuracy integral G")):
            winners = []
            for inc in incs:
                vals = [(mean_at(c, key, inc), c) for c in ctrls]
                vals = [v for v in vals if math.isfinite(v[0])]
                winners.append(min(vals)[1] if vals else None)
            uniq = [w for w in dict.fromkeys(winners) if w is not None]
            if len(uniq) == 1 and None not in winners:
                out.append(f"Task {task}: {label(uniq[0])} has the lowest mean {name} {where}.")
            elif uniq:
                parts = ", ".join(f"+{100 * m:.0f} %: {label(w) if w else '–'}"
                                  for m, w in zip(incs, winners, strict=True))
                out.append(f"Task {task}: the lowest mean {name} changes with the mass ({parts}).")
        for c in ctrls:
            st = stats[(c, "PI")]
            ok = np.isfinite(st["mean"]) & (st["mean"] != 0)
            m, inc = st["mean"][ok], st["mass_increase"][ok]
            spread = ""
            if np.any(st["n"][ok] > 1):
                cv = float(np.max(st["std"][ok] / np.abs(m)))
                spread = f"its spread over seeds (std/mean of PI) is at most {100 * cv:.1f} %"
            if m.size >= 2:
                out.append(f"Task {task}, {label(c)}: PI changes by {_rel(m[-1], m[0]):+.1f} % from "
                           f"+{100 * inc[0]:.0f} % to +{100 * inc[-1]:.0f} % mass"
                           + (f"; {spread}." if spread else "."))
            elif spread:
                out.append(f"Task {task}, {label(c)}: {spread}.")
            ends = [r["in_target_at_end"] for r in sweep.select(task, c)
                    if r["in_target_at_end"] is not None]
            failed = [r for r in sweep.select(task, c) if r["E_J"] is None]
            if ends or failed:
                out.append(f"Task {task}, {label(c)}: {sum(ends)} of {len(ends) + len(failed)} runs "
                           "end inside the target"
                           + (f"; {len(failed)} run(s) failed" if failed else "") + ".")
        a, b = focus
        if a in ctrls and b in ctrls:
            both = [(mean_at(a, "PI", i), mean_at(b, "PI", i)) for i in incs]
            both = [(va, vb) for va, vb in both if math.isfinite(va) and math.isfinite(vb)]
            better = sum(vb < va for va, vb in both)
            out.append(f"Task {task}: {label(b)} has a lower mean PI than {label(a)} at "
                       f"{better} of {len(both)} mass factor(s).")
    return out


__all__ = ["comparison_conclusions", "describe_environment", "step_time_conclusions",
           "sweep_conclusions"]
