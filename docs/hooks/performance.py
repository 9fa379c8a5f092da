"""MkDocs hook: the performance page, generated at build time from the committed results JSONs
in ``benchmarks/results/``.

``performance.md`` holds the marker :data:`MARKER`; :func:`on_page_markdown` replaces it with
one section per results file (:func:`render_results`): what the benchmark measures, the
machine it ran on (CPU, cores, SIMD flags, Python, NumPy, CasADi) and its numbers. Files of the
known benchmarks (:data:`KNOWN`) get a tailored table, any other JSON a generic one; a known
benchmark without its file is stated on the page with the command that writes it, not an error.

The module needs neither MkDocs nor the project: ``tests/docs/test_performance_hook.py`` loads
it by path and renders a hand-made file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

#: The page the hook fills, relative to the docs directory.
PAGE = "performance.md"
#: Where on that page the sections go.
MARKER = "<!-- performance-tables -->"
#: The results directory relative to the directory of ``mkdocs.yml``.
RESULTS = Path("benchmarks") / "results"
#: Largest number of rows a generic table shows (the rest is counted, not shown).
MAX_ROWS = 60
#: Machine fields shown first, in this order, with their labels; other fields follow.
MACHINE_FIELDS = {"cpu": "CPU", "cores": "cores", "cores_available": "cores available",
                  "simd": "SIMD", "python": "Python", "numpy": "NumPy", "casadi": "CasADi",
                  "loadavg_start": "load average at start"}
#: Machine fields left off the page: when a file was measured is the file's business, the page
#: shows what it was measured on.
MACHINE_HIDDEN = {"date", "datetime", "timestamp"}


def fmt(value) -> str:
    """A table cell: numbers to 4 significant digits, lists joined, pipes escaped."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        if len(value) > 12:
            return ", ".join(fmt(v) for v in value[:12]) + f", … ({len(value)} in all)"
        return ", ".join(fmt(v) for v in value)
    if isinstance(value, dict):
        return "; ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    return str(value).replace("|", "\\|").replace("\n", " ")


def table(header, rows) -> str:
    """A markdown table of ``rows`` (sequences of cells, already formatted or not)."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c if isinstance(c, str) else fmt(c) for c in row) + " |"
              for row in rows]
    return "\n".join(lines)


def _simd(machine: dict) -> str | None:
    for key in ("simd", "simd_flags", "cpu_features", "numpy_simd", "dispatch"):
        if machine.get(key):
            return fmt(machine[key])
    return None


def machine_table(doc: dict) -> str:
    """The machine the file was measured on, from its ``machine`` entry (or a sentence saying
    the file has none)."""
    machine = doc.get("machine") or doc.get("machine_info")
    if not isinstance(machine, dict):
        return "*The file records no machine.*"
    rows = []
    simd = _simd(machine)
    for key, label in MACHINE_FIELDS.items():
        if key == "simd":
            if simd is not None:
                rows.append((label, simd))
        elif key in machine:
            rows.append((label, fmt(machine[key])))
    skip = set(MACHINE_FIELDS) | MACHINE_HIDDEN | {"simd_flags", "cpu_features", "numpy_simd", "dispatch"}
    rows += [(k, fmt(v)) for k, v in machine.items() if k not in skip]
    return table(("machine", ""), rows)


def _rows_table(rows: list, columns=None) -> str:
    """A table of a list of dicts: the union of their keys (or ``columns``) as columns."""
    if columns is None:
        columns = []
        for r in rows:
            columns += [k for k in r if k not in columns]
    shown = rows[:MAX_ROWS]
    out = table(columns, [[r.get(c) for c in columns] for r in shown])
    if len(rows) > len(shown):
        out += f"\n\n*{len(rows) - len(shown)} further rows in the file.*"
    return out


def _flatten(value, prefix=""):
    """(dotted key, scalar or list of scalars) for every leaf of nested dicts."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _flatten(v, f"{prefix}.{k}" if prefix else str(k))
    else:
        yield prefix, value


def generic(doc) -> str:
    """Any results file: each list of records as a table, the other values as key/value rows
    (``machine`` and ``versions`` apart)."""
    if not isinstance(doc, dict):
        doc = {"value": doc}
    parts, scalars = [], []
    for key, value in doc.items():
        if key in ("machine", "machine_info", "versions"):
            continue
        if isinstance(value, list) and value and all(isinstance(r, dict) for r in value):
            parts.append(f"**{key}**\n\n{_rows_table(value)}")
        else:
            scalars += list(_flatten(value, key))
    if scalars:
        shown = scalars[:MAX_ROWS]
        text = table(("key", "value"), [(k, fmt(v)) for k, v in shown])
        if len(scalars) > len(shown):
            text += f"\n\n*{len(scalars) - len(shown)} further values in the file.*"
        parts.insert(0, text)
    return "\n\n".join(parts) or "*The file holds no values.*"


def capability_static(doc: dict) -> str:
    """``benchmarks/capability_static.py``: CPU and wall time of the parts of the static analysis."""
    rows = [(r.get("what"), r.get("cpu_s"), r.get("wall_s"), r.get("solves"), r.get("cpu_ms_per_solve"))
            for r in doc.get("rows", [])]
    note = f"Median of {doc['repeats']} repeats; CPU is `time.process_time`." if "repeats" in doc else ""
    return table(("part", "CPU [s]", "wall [s]", "solves", "CPU per solve [ms]"), rows) + (
        f"\n\n{note}" if note else "")


def disturbance_sizes(doc: dict) -> str:
    """``benchmarks/disturbance_sizes.py``: the sea's forces at rest per task and source."""
    def kilo(r, key):
        v = r.get(key)
        # a source without a moment (the current's) gives rounding noise: show it as 0
        return None if v is None else (0.0 if abs(v) < 1e-6 else v / 1e3)

    rows = [(r.get("task"), r.get("source"), kilo(r, "F_push_mean_N_mean"), kilo(r, "F_rms_N_mean"),
             f"{fmt(kilo(r, 'F_peak_N_mean'))} / {fmt(kilo(r, 'F_peak_N_max'))}",
             kilo(r, "N_rms_Nm_mean"),
             f"{fmt(kilo(r, 'N_peak_Nm_mean'))} / {fmt(kilo(r, 'N_peak_Nm_max'))}")
            for r in doc.get("rows", [])]
    head = ("task", "source", "mean push [kN]", "RMS \\|F\\| [kN]", "peak \\|F\\| mean / max [kN]",
            "RMS \\|N\\| [kN m]", "peak \\|N\\| mean / max [kN m]")
    note = []
    if "seeds" in doc:
        note.append(f"{doc['seeds']} seeds of {fmt(doc.get('duration_s'))} s each, means over the seeds")
    if "jet_capacity_N" in doc:
        note.append(f"the jets' capacity: {fmt(doc['jet_capacity_N'] / 1e3)} kN")
    return table(head, rows) + (f"\n\n{'; '.join(note)}." if note else "")


def cli_startup(doc: dict) -> str:
    """``benchmarks/cli_startup.py``: the median start-up per case, one column per source tree
    (the first is the checkout that ran it, the others the trees it was compared with)."""
    trees = doc.get("trees", [])
    commits = doc.get("tree_commits", {})
    results = doc.get("results", {})
    cases = [c for c in (results.get(trees[0], {}) if trees else {}) if c != "heavy modules on --help"]
    head = ("case", *(f"{'this checkout' if k == 0 else 'compared'} {commits.get(t, '')} [s]".strip()
                      for k, t in enumerate(trees)), "target [s]")
    targets = doc.get("targets_s", {})
    rows = [(c, *(results.get(t, {}).get(c, {}).get("median_s") for t in trees), targets.get(c))
            for c in cases]
    heavy = [f"`{commits.get(t) or t}`: "
             + (", ".join(results[t].get("heavy modules on --help") or []) or "none")
             for t in trees if t in results]
    return (table(head, rows) + f"\n\nMedian of {doc.get('runs')} fresh processes per case, the "
            "trees taking turns run by run. Heavy modules `--help` imports: " + "; ".join(heavy) + ".")


def _minutes(v):
    return None if v is None else v / 60.0


def _abcd(numbers) -> str:
    if not isinstance(numbers, dict):
        return "–"
    return "(" + ",".join("-" if numbers.get(k) is None else str(numbers[k]) for k in "ABCD") + ")"


def _timing_rows(doc: dict) -> list:
    """One row per timed command of a capability benchmark (entries holding ``command``)."""
    rows = []
    for key, e in doc.items():
        if not isinstance(e, dict) or "command" not in e:
            continue
        ctrls = e.get("controllers") or {}
        runs = sum(c.get("runs") or 0 for c in ctrls.values()) or e.get("runs_in_store")
        searches = sum(c.get("searches") or 0 for c in ctrls.values())
        rate = searches / (e["wall_s"] / 60.0) if searches and e.get("wall_s") else None
        load = e.get("loadavg_before") or [None]
        after = e.get("loadavg_after") or [None]
        rows.append((key, f"`{e['command']}`", e.get("finished"), _minutes(e.get("wall_s")),
                     _minutes(e.get("cpu_process_tree_s")),
                     _minutes(sum(c.get("runs_cpu_s") or 0.0 for c in ctrls.values())
                              or e.get("runs_cpu_s")),
                     runs, searches or None, rate,
                     f"{fmt(load[0])} / {fmt(after[0])} / {fmt(e.get('load_1min_mean_during'))}",
                     "; ".join(f"{n} {_abcd(c.get('dnv_numbers'))}" for n, c in ctrls.items())))
    return rows


_TIMING_HEAD = ("part", "command", "finished", "wall [min]", "CPU, process tree [min]",
                "CPU in the runs [min]", "runs", "cases", "cases per wall minute",
                "load before / after / mean", "(A,B,C,D)")


def capability_nmpc(doc: dict) -> str:
    """``benchmarks/capability_nmpc.py``: the timed analyses and, for the full one, the limit
    [m/s] (DP number) per direction and case."""
    out = table(_TIMING_HEAD, _timing_rows(doc))
    full = (doc.get("full") or {}).get("controllers", {}).get("nmpc")
    if full:
        cases = list(full["limit_wind_speed_m_s"])
        rows = [(fmt(d), *(f"{fmt(full['limit_wind_speed_m_s'][c][i])} "
                           f"({full['dp_number'][c][i]})" for c in cases))
                for i, d in enumerate(full["directions_deg"])]
        out += ("\n\nThe NMPC's limiting wind speed [m/s] (DP number) per direction (towards, "
                "relative to the heading):\n\n" + table(("direction [deg]", *cases), rows))
    starts = doc.get("search_starts")
    if starts:
        rows = []
        for start, e in starts["runs"].items():
            c = (e.get("controllers") or {}).get(starts["controller"], {})
            rows.append((start, f"`{e['command']}`", c.get("runs"), c.get("searches"),
                         c.get("runs_per_search"), _minutes(e.get("wall_s")),
                         _minutes(c.get("runs_cpu_s")), _abcd(c.get("dnv_numbers"))))
        out += ("\n\nThe searches' two starts side by side (`python benchmarks/capability_nmpc.py "
                f"starts`; largest difference of a limit between them: "
                f"{fmt(starts.get('largest_limit_difference_m_s'))} m/s):\n\n"
                + table(("search start", "command", "runs", "cases", "runs per case",
                         "wall [min]", "CPU in the runs [min]", "(A,B,C,D)"), rows)
                + ("\n\n" + starts["load_note"].capitalize() + "." if starts.get("load_note")
                   else ""))
    return out


def capability_transient(doc: dict) -> str:
    """``benchmarks/capability_nmpc.py transient``: per direction each controller's limits
    [m/s] with jet A / B / C failed, and the timing."""
    entries = {k: e for k, e in doc.items() if isinstance(e, dict) and e.get("controllers")}
    cols, dirs, cells = [], None, {}
    for key, e in entries.items():          # one controller and failure mode per entry
        c = next(iter(e["controllers"].values()))
        cols.append(key)
        dirs = dirs or c["directions_deg"]
        lim = c["limit_wind_speed_m_s"]
        cells[key] = [" / ".join(fmt(lim[f][i]) if f in lim else "–"
                                 for f in ("jet_A_failed", "jet_B_failed", "jet_C_failed"))
                      for i in range(len(c["directions_deg"]))]
    rows = [(fmt(d), *(cells[k][i] for k in cols)) for i, d in enumerate(dirs or [])]
    return (table(("direction [deg]", *(f"{k}: jet A / B / C failed [m/s]" for k in cols)), rows)
            + "\n\n" + table(_TIMING_HEAD, _timing_rows(doc)))


def nmpc_export(doc: dict) -> str:
    """The exported NMPC in C beside the Python NMPC, per task and phase, and the sizes."""
    rows = []
    for task, r in doc["tasks"].items():
        for phase in ("prepare", "feedback", "step"):
            py, c = r["python"][phase], r["c"][phase]
            rows.append((task, phase, py["p50_ms"], py["p99_ms"], py["max_ms"], c["p50_ms"],
                         c["p99_ms"], c["max_ms"]))
    head = ("task", "phase", "Python p50 [ms]", "p99", "max", "C p50 [ms]", "p99", "max")
    sz = doc["sizes"]
    agree = "; ".join(f"Task {t}: {r['bitwise_equal_steps']}/{r['steps']} steps bit for bit, "
                      f"peak memory {r['peak_memory_kB'] / 1024:.1f} MB"
                      for t, r in doc["tasks"].items())
    return (table(head, rows) + f"\n\n{agree}. Exported source {sz['source_bytes'] / 1e6:.2f} MB "
            f"(generated C {sz['generated_c_bytes'] / 1e6:.2f} MB), library "
            f"{sz['library_bytes'] / 1e6:.2f} MB, solver libraries "
            f"{sz['solver_libraries_bytes'] / 1e6:.2f} MB.")


def reproduce_timing(doc: dict) -> str:
    """``benchmarks/reproduce_timing.py``: wall and CPU time per seed count, and the runs' CPU
    by part."""
    head = ("seeds", "runs", "wall [s]", "CPU [s]", "runs' CPU [s]", "idle 2 cores [s]",
            "load mean / max")
    rows = [(r["seeds"], r["runs"], r["wall_s"], r["cpu_s"], r["runs_cpu_s"],
             r["idle_estimate_s"], f"{r['load_mean']:.1f} / {r['load_max']:.1f}")
            for r in doc["rows"]]
    parts = [(d["seeds"], part, v["runs"], v["cpu_s"]) for d in doc["details"]
             for part, v in d["parts"].items()]
    return (table(head, rows) + "\n\nThe runs' CPU by part:\n\n"
            + table(("seeds", "part", "runs", "CPU [s]"), parts)
            + "\n\n*idle 2 cores*: the runs' CPU shared by the jobs plus every other CPU second "
            "counted as serial. On a shared machine the wall time measures the load.")


def acados_ratio(doc: dict) -> str:
    """``benchmarks/acados_ratio.py``: ours against acados SQP-RTI per variant, the spread of
    the repeated lockstep runs."""
    head = ("variant", "median [ms] min / median / max", "x acados min / median / max",
            "p99 x acados (median)", "fallbacks")
    rows = []
    for v, s in doc["summary"].items():
        m, q = s["median_ms"], s["ratio_to_acados"]
        rows.append((v, f"{m['min']:.3f} / {m['median']:.3f} / {m['max']:.3f}",
                     f"{q['min']:.2f} / {q['median']:.2f} / {q['max']:.2f}",
                     s["p99_ratio_to_acados"]["median"], s["fallbacks"]))
    return (table(head, rows) + f"\n\n{doc['repeats']} lockstep runs of {doc['steps']} steps; "
            "*x acados*: acados' median solve time over the variant's in the same run (above 1: "
            "ours is faster). `_host`: BLASFEO/HPIPM built for this CPU; `_jets`: the QP's Hessian "
            "keeps the dynamics' curvature in the jets' variables alone.")


def nmpc_step_kinds(doc: dict) -> str:
    """``benchmarks/nmpc_step_kinds.py``: a real-time run's feedback CPU by what each step took,
    per seed, and where its slowest steps were; a second, interleaved variant beside it."""
    variants = [("shipped" if not doc.get("settings") else _settings(doc["settings"]), doc)]
    if doc.get("compare"):
        variants.append((_settings(doc["compare"]["settings"]), doc["compare"]))
    rows = [(name, r["seed"], k, v["steps"], v["cpu_s"], v["cpu_per_step_ms"])
            for name, v_doc in variants for r in v_doc["runs"] for k, v in r["kinds"].items()]

    def slowest(r):
        return ", ".join(format(s["t"], "g") for s in r["slowest"][:5])

    runs = "; ".join(f"{name}, seed {r['seed']}: {r['run_cpu_s']:.2f} s for the run, "
                     f"{r['feedback_cpu_s']:.2f} s in the feedback phases, the slowest steps at "
                     f"t = {slowest(r)} s" for name, v_doc in variants for r in v_doc["runs"])
    repeats = doc.get("repeats", 1)
    how = (f", the least of {repeats} runs per seed" if repeats > 1 else "")
    how += ", the variants interleaved run by run" if len(variants) > 1 else ""
    return (table(("variant", "seed", "the step took", "steps", "CPU [s]", "CPU per step [ms]"),
                  rows)
            + f"\n\n`{doc['command']}`, thread CPU{how}. {runs}.")


def _settings(settings: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in settings.items())


def sea_plan(doc: dict) -> str:
    """``benchmarks/sea_plan.py``: a planned sea's time-only parts row by row against whole
    blocks, inside a real-time NMPC run, each in a fresh process."""
    rows = [(v, f"{s['run_cpu_least_s']:.3f} / {s['run_cpu_median_s']:.3f}",
             f"{s['sea_cpu_least_s']:.3f} / {s['sea_cpu_median_s']:.3f}", s["page_faults_median"])
            for v, s in doc["summary"].items()]
    return (table(("variant", "run CPU least / median [s]", "sea CPU least / median [s]",
                   "page faults (median)"), rows)
            + f"\n\n`{doc['command']}`, process CPU after a 1 s run that loads the solvers; "
            f"{doc['repeats']} fresh processes per variant, alternately.")


def nmpc_run_cpu(doc: dict) -> str:
    """``benchmarks/nmpc_run_cpu.py``: a 600 s real-time run's whole-process CPU beyond
    start-up per seed, and the second variant's beside it when one was interleaved."""
    variants = [doc] + ([doc["compare"]] if doc.get("compare") else [])
    # a file whose runs lack the loop's CPU gets no loop column
    loop = all("loop_beyond_median_s" in v for v in variants)
    head = ("command", "seed", "600 s run [s]", "1 s run [s]", "beyond start-up [s]",
            *(["the loop's, beyond [s]"] if loop else []), "step p50 / p99 [ms]",
            "feedback p50 / p99 / max [ms]")
    rows = []
    for v in variants:
        for r in v["runs"]:
            m = r["steps_ms"]
            rows.append((f"`{v['command']}`" if r is v["runs"][0] else "", r["seed"],
                         f"{r['cpu_600s_s']:.3f}", f"{r['cpu_1s_s']:.3f}",
                         f"{r['beyond_startup_s']:.3f}",
                         *([f"{r['loop_beyond_s']:.3f}"] if loop else []),
                         f"{m['solve_time_median_ms']:.2f} / {m['solve_time_p99_ms']:.1f}",
                         f"{m['feedback_time_p50_ms']:.2f} / {m['feedback_time_p99_ms']:.1f} / "
                         f"{m['feedback_time_max_ms']:.0f}"))
    medians = "; ".join(
        f"`{v['command']}`: median {v['beyond_startup_median_s']:.3f} s, max "
        f"{v['beyond_startup_max_s']:.3f} s" + (f" (the loop's {v['loop_beyond_median_s']:.3f} "
                                                 f"and {v['loop_beyond_max_s']:.3f} s)"
                                                 if loop else "") for v in variants)
    # a file without the key: each seed lists every run's CPU
    repeats = doc.get("repeats") or max(len(r.get("all_600s_s", [0])) for r in doc["runs"])
    how = (f"the least of {repeats} runs each" if repeats > 1 else "one run each")
    order = (", the two variants interleaved run by run" if len(variants) > 1 else "")
    loop_text = (" The loop's is the same difference of the closed loops' own CPU (the runs' "
                 "`cpu_time_s`), without the start-up's noise." if loop else "")
    return (table(head, rows) + f"\n\nWhole-process CPU (user + sys), {how}{order}; beyond "
            f"start-up is the 600 s run's less the 1 s run's.{loop_text} {medians}. The target: "
            "at most 1.0 s beyond start-up.")


def nmpc_horizon(doc: dict) -> str:
    """``benchmarks/nmpc_horizon.py``: per case and horizon the means over the seeds, their
    differences from the first horizon's, and the loop's CPU per run."""
    head = ("case", "N", "E [MJ]", "G [m s]", "PI [W m]", "d_max [m]", "ΔE", "ΔG", "ΔPI",
            "loop CPU least / median [s]", "failed steps")
    rows = []
    for label, case in doc["summary"].items():
        for n, v in case.items():
            rel = v.get("relative") or {}
            rows.append((label if n == next(iter(case)) else "", n, f"{v['E_J'] / 1e6:.3f}",
                         f"{v['G']:.1f}", f"{v['PI']:.4g}", f"{v['d_max_m']:.2f}",
                         *(f"{100 * rel[k]:+.2f} %" if k in rel else "" for k in
                           ("E_J", "G", "PI")),
                         f"{v['cpu_least_s']:.3f} / {v['cpu_median_s']:.3f}",
                         v["failed_steps"]))
    return (table(head, rows) + f"\n\n`{doc['command']}`: {doc['t_final_s']:g} s runs, seeds "
            f"{', '.join(map(str, doc['seeds']))}, means over the seeds; Δ against N = "
            f"{doc['horizons'][0]}; the loop's thread CPU per run, the horizons of a seed back "
            "to back.")


def nmpc_rti_match(doc: dict) -> str:
    """``benchmarks/nmpc_rti_match.py``: per run the real-time mode's E, G, PI against the
    converged mode's, and where the file has it, E by window side by side."""
    rel = doc["comparison"]["relative"]
    rows, windows = [], []
    for key, r in doc["runs"].items():
        c, t = r.get("converged") or {}, r.get("rti") or {}
        d = rel.get(key, {})
        rows.append((key, *(f"{c[k] / 1e6:.3f} / {t[k] / 1e6:.3f}" if k == "E_J" else
                            f"{c[k]:.4g} / {t[k]:.4g}" for k in ("E_J", "G", "PI")),
                     *(f"{100 * d[k]:+.2f} %" if k in d else "" for k in ("E_J", "G", "PI"))))
        if "E_windows_J" in c and "E_windows_J" in t and c["E_windows_s"] == t["E_windows_s"]:
            windows.append((key, c["E_windows_s"], [
                f"{ec / 1e6:.2f} / {et / 1e6:.2f}" + (f" ({100 * (et - ec) / ec:+.1f} %)"
                                                      if ec else "")
                for ec, et in zip(c["E_windows_J"], t["E_windows_J"], strict=True)]))
    worst = doc["comparison"]["max_abs_relative"]
    rti = ", ".join(f"{k}={v}" for k, v in (doc.get("rti_settings") or {}).items())
    out = (table(("task/seed", "E [MJ] converged / rti", "G", "PI", "ΔE", "ΔG", "ΔPI"), rows)
           + f"\n\n{doc['t_final_s']:g} s sea runs (`{doc['environment']}`, sensor "
           f"`{doc['sensor']}`), Task B at aggressiveness {doc.get('b_aggressiveness', 1.0):g}"
           + (f", the real-time mode with {rti}" if rti else "") + ". Largest differences: "
           + ", ".join(f"{k} {100 * v:.2f} %" for k, v in worst.items())
           + f" ({'within' if doc['comparison']['within_tolerance'] else 'not within'} "
           f"{100 * doc['tolerance']:g} %).")
    edges = windows[0][1] if windows else None
    if edges:
        head = ["task/seed"] + [f"E {lo:g}-{hi:g} s [MJ], converged / rti"
                                for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
        out += "\n\n" + table(head, [(key, *cells) for key, e, cells in windows if e == edges])
    return out


def nmpc_feedback_latency(doc: dict) -> str:
    """``benchmarks/nmpc_feedback_latency.py``: the feedback phase against the whole step per
    feedback and seed, and the ratio's spread against its target."""
    head = ("feedback", "seed", "step median / p99 [ms]", "preparation p50 / p99 [ms]",
            "feedback p50 / p99 [ms]", "feedback p99 / step median", "E [MJ]", "G", "PI",
            "thread CPU [s]")
    rows = [(r["feedback"], r["seed"],
             f"{r['solve_time_median_ms']:.2f} / {r['solve_time_p99_ms']:.1f}",
             f"{r['prepare_time_p50_ms']:.2f} / {r['prepare_time_p99_ms']:.1f}",
             f"{r['feedback_time_p50_ms']:.2f} / {r['feedback_time_p99_ms']:.2f}",
             f"{r['ratio']:.3f}", f"{r['E_J'] / 1e6:.2f}", f"{r['G']:.0f}", f"{r['PI']:.4g}",
             f"{r['run_cpu_s']:.2f}") for r in doc["runs"] if "ratio" in r]
    spread = "; ".join(
        f"`{fb}`: {s['ratio_min']:.3f} / {s['ratio_median']:.3f} / {s['ratio_max']:.3f} "
        f"(min / median / max over {s['runs']} runs), "
        f"{'every run within' if s['meets_target'] else 'not every run within'} the target"
        for fb, s in doc["summary"].items())
    return (table(head, rows) + f"\n\n`{doc['command']}`, wall clock per step; the target: "
            f"the feedback's p99 at most {doc['target_ratio']:.3g} of the step's median. "
            f"{spread}.")


class Benchmark(NamedTuple):
    """A known benchmark: what it measures, the command that writes its file, its table."""

    title: str
    what: str
    command: str
    render: Callable[[dict], str] = generic

    @property
    def script(self) -> str:
        """The benchmark's script, relative to the repository (the command's ``.py`` word;
        options may follow it)."""
        return next(w for w in self.command.split() if w.endswith(".py"))


#: The benchmarks whose results files the page expects, by file stem.
KNOWN: dict[str, Benchmark] = {
    "capability_static": Benchmark(
        "Static DP capability", "The whole static capability analysis (36 directions x 4 cases) "
        "and its parts: the mean-load model, the two IPOPT problems, the direct solves, and the "
        "bisection fallback for scale.", "python benchmarks/capability_static.py", capability_static),
    "disturbance_sizes": Benchmark(
        "Sizes of the sea's forces", "The default sea's wind, wave and current forces on the "
        "platform at rest at each task's start pose, next to the jets' capacity.",
        "python benchmarks/disturbance_sizes.py", disturbance_sizes),
    "closed_loop_throughput": Benchmark(
        "Closed-loop throughput", "CPU seconds per 600 simulated seconds per controller and "
        "environment.", "python benchmarks/closed_loop_throughput.py"),
    "solver_bench": Benchmark(
        "NMPC solvers", "Generated C against in-memory CasADi and IPOPT on the benchmark OCP "
        "and the project's NMPC, per control step.", "python benchmarks/solver_bench.py"),
    "nmpc_export": Benchmark(
        "The NMPC exported to C", "The same 600 s sea runs (GPS, seed 0, mode=rti) through the "
        "Python NMPC and through the exported C library's replay: preparation, feedback and "
        "whole step.", "python benchmarks/nmpc_export.py", nmpc_export),
    "reproduce_timing": Benchmark(
        "`vereniki reproduce` over seeds", "Wall and CPU time of the whole `reproduce` with 1 "
        "and 5 seeds on 2 jobs, cache warm, with the machine's load; the runs' CPU by part "
        "(the shared Task B search and parasitic-thrust study, each seed's cells) and what two "
        "idle cores would take.", "python benchmarks/reproduce_timing.py", reproduce_timing),
    "cli_startup": Benchmark(
        "Command start-up", "Time from starting `vereniki` to its first output.",
        "python benchmarks/cli_startup.py", cli_startup),
    "capability_nmpc": Benchmark(
        "The NMPC's dynamic capability", "`vereniki capability --dynamic --controller nmpc` "
        "(36 directions x 4 cases, the real-time NMPC, 2 workers) with its wall time, the CPU "
        "time of its process tree and the machine's load; `warm` compiles the solvers first.",
        "python benchmarks/capability_nmpc.py", capability_nmpc),
    "acados_ratio": Benchmark(
        "The real-time iteration against acados, repeated", "The benchmark OCP's lockstep "
        "(ours on the wheel's and the host-built libraries, each with the exact Hessian and "
        "with the jets' curvature alone, and acados SQP-RTI exact) run several times: the "
        "spread of the ratios.",
        "python benchmarks/acados_ratio.py", acados_ratio),
    "nmpc_step_kinds": Benchmark(
        "The real-time NMPC's steps by kind", "A 600 s Task A sea run of the default NMPC: the "
        "feedback phases' CPU split into ordinary steps (one SQP step), further SQP steps and "
        "the converged rescues.", "python benchmarks/nmpc_step_kinds.py", nmpc_step_kinds),
    "nmpc_step_kinds_rti_hessian": Benchmark(
        "The real-time QP's Hessian, step by step", "600 s Task A sea runs of the default NMPC "
        "(the dynamics' curvature in the jets' variables alone, `rti_hessian=jets`) and with "
        "the whole Lagrangian Hessian (`rti_hessian=exact`), interleaved: the feedback phases' "
        "CPU by what each step took.", "python benchmarks/nmpc_step_kinds.py", nmpc_step_kinds),
    "nmpc_feedback_latency": Benchmark(
        "The real-time NMPC's feedback latency", "600 s Task A sea runs of the NMPC with "
        "`rti_feedback=qp` (the default: the QP solved at the measurement) and `predictor` (the "
        "QP solved at the predicted state in the preparation, the feedback its sensitivity), "
        "interleaved: the feedback phase against the whole step.",
        "python benchmarks/nmpc_feedback_latency.py", nmpc_feedback_latency),
    "nmpc_rti_match": Benchmark(
        "The real-time NMPC against the converged one", "600 s sea runs (GPS) of the NMPC in "
        "the real-time mode (the default) and the converged mode, Tasks A and B, seeds 0-2: E, "
        "G and PI of the two, and E by window (the approach, the settling, the station "
        "keeping).", "python benchmarks/nmpc_rti_match.py", nmpc_rti_match),
    "nmpc_rti_match_rti_feedback_predictor": Benchmark(
        "The predictor feedback against the converged NMPC", "The same runs with the "
        "real-time mode's `rti_feedback=predictor`.",
        "python benchmarks/nmpc_rti_match.py --rti-feedback predictor", nmpc_rti_match),
    "linearisation": Benchmark(
        "The real-time step's linearisation", "The NLP's derivatives at one point from one "
        "stage call per interval against sqpmethod's two Functions, generated C, timed "
        "alternately, on the benchmark OCP and the project NMPC (one / two: below 1 the one "
        "call is faster).", "python benchmarks/linearisation.py"),
    "fatrop_derivatives": Benchmark(
        "fatrop's derivatives stage by stage", "The NMPC's fatrop (the real-time mode's first "
        "step and rescue, the converged mode's solver) with its Jacobian and Lagrangian Hessian "
        "taken stage by stage against CasADi's whole-graph ones, generated C, timed alternately "
        "on every fatrop call of Task A sea runs (stagewise / whole: below 1 the stagewise "
        "build is faster).", "python benchmarks/fatrop_derivatives.py"),
    "sea_plan": Benchmark(
        "The planned sea", "A 600 s real-time NMPC run in the realistic sea with the sea's "
        "time-only parts combined period by period (shipped) and held as whole blocks of 512 "
        "periods, each in a fresh process.", "python benchmarks/sea_plan.py", sea_plan),
    "nmpc_run_cpu": Benchmark(
        "A 600 s real-time NMPC run as a user runs it", "`vereniki run --task A --controller "
        "nmpc` for 600 s and for 1 s (start-up) in the realistic sea, whole process, per seed; "
        "the CPU of 599 simulated seconds is the difference.",
        "python benchmarks/nmpc_run_cpu.py", nmpc_run_cpu),
    "nmpc_run_cpu_exported": Benchmark(
        "The same run on the exported C library", "The run above with the Python NMPC and "
        "with `--controller nmpc-c` (the exported library: the same generated Functions behind "
        "its own C driver, EKF and guard), interleaved: what the run costs without the Python "
        "NMPC's own work.", "python benchmarks/nmpc_run_cpu.py --compare-controller nmpc-c",
        nmpc_run_cpu),
    "nmpc_run_cpu_default": Benchmark(
        "The same run, the default alone", "The run above with the shipped settings only, 5 "
        "repeats, in another spell of the machine.",
        "python benchmarks/nmpc_run_cpu.py --repeats 5 --out "
        "benchmarks/results/nmpc_run_cpu_default.json", nmpc_run_cpu),
    "nmpc_run_cpu_horizon_40": Benchmark(
        "The same run with a 40 s horizon", "The run above at the shipped horizon (30 "
        "intervals of 1 s) and at 40, interleaved.",
        "python benchmarks/nmpc_run_cpu.py --compare horizon=40", nmpc_run_cpu),
    "nmpc_horizon": Benchmark(
        "The NMPC's horizon", "600 s sea runs of the real-time NMPC at each horizon: Tasks A "
        "and B at the shipped tuning and Task B at the studies' d_max-matched one; what a "
        "shorter horizon saves in CPU and what it costs in E, G and PI.",
        "python benchmarks/nmpc_horizon.py", nmpc_horizon),
    "capability_transient": Benchmark(
        "Failure-transient limits", "The jet fails at the settling time and the controller is "
        "told 1 s later (`--failure transient`, `--quick` runs), at 4 directions, per "
        "controller.", "python benchmarks/capability_nmpc.py", capability_transient),
}


def section(stem: str, doc, bench: Benchmark | None) -> str:
    """One results file as a page section."""
    title = bench.title if bench else stem
    head = f"## {title}\n\n`benchmarks/results/{stem}.json`"
    if bench:
        head += f", written by `{bench.command}`. {bench.what}"
    render = bench.render if bench else generic
    try:
        body = render(doc)
    except (KeyError, TypeError, ValueError, AttributeError):
        body = generic(doc)          # a file of another shape still shows its numbers
    machine = machine_table(doc) if isinstance(doc, dict) else "*The file records no machine.*"
    return f"{head}\n\n{body}\n\n{machine}\n"


def render_results(results_dir: str | Path, root: str | Path | None = None) -> str:
    """Every section of the performance page: the known benchmarks first, then any other JSON in
    ``results_dir``. A known benchmark whose script is in the checkout (``root``, default two
    levels above ``results_dir``) but whose file is missing is stated with the command that
    writes it."""
    results_dir = Path(results_dir)
    root = Path(root) if root is not None else results_dir.parent.parent
    found = {p.stem: p for p in sorted(results_dir.glob("*.json"))} if results_dir.is_dir() else {}
    parts, missing = [], []
    for stem, bench in KNOWN.items():
        if stem in found:
            parts.append(section(stem, _load(found[stem]), bench))
        elif (root / bench.script).is_file():
            missing.append(f"- {bench.title}: no `benchmarks/results/{stem}.json` in this "
                           f"checkout; `{bench.command}` writes it.")
    for stem, path in found.items():
        if stem not in KNOWN:
            parts.append(section(stem, _load(path), None))
    if missing:
        parts.append("## Not measured in this checkout\n\n" + "\n".join(missing) + "\n")
    return "\n".join(parts)


def _load(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        return {"error": f"{path.name} could not be read: {exc}"}


def on_page_markdown(markdown: str, page, config, files, **kwargs) -> str:
    """MkDocs event: fill :data:`MARKER` on :data:`PAGE` from ``benchmarks/results/``."""
    if page.file.src_uri != PAGE:
        return markdown
    root = Path(config["config_file_path"]).resolve().parent
    return markdown.replace(MARKER, render_results(root / RESULTS, root))
