"""The solver benchmark's saved results as the notebooks show them: table, sentences, targets.

``benchmarks/solver_bench.py`` (generated C solvers against in-memory CasADi solvers on
the fixed benchmark OCP and on the project's NMPC) writes ``benchmarks/results/solver_bench.json``
(documented in the README). This module only reads that file; it never runs the benchmark.
"""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..tables import fmt, markdown_table

__all__ = ["BENCH_LABELS", "BENCH_SECTIONS", "BENCH_VARIANTS", "HOW_TO_RUN", "RESULTS_FILE",
           "BenchResults", "load_solver_bench", "repo_root", "solver_bench",
           "solver_bench_conclusions", "solver_bench_path", "solver_bench_table"]


#: Where ``benchmarks/solver_bench.py`` writes its results, relative to the source checkout.
RESULTS_FILE = Path("benchmarks") / "results" / "solver_bench.json"
#: How to produce them (printed when they are missing).
HOW_TO_RUN = ("run `python benchmarks/solver_bench.py` in a source checkout to write it (it "
              "compiles the generated variants once; `python benchmarks/solver_bench.py --quick` "
              "is a 20-step run without the two-core part)")


def repo_root(start: str | Path | None = None) -> Path:
    """The source checkout that holds ``benchmarks/``: ``start`` (default the working
    directory) or the nearest of its parents that has a ``benchmarks`` directory; ``start``
    itself where none has (the results are then reported missing, with :data:`HOW_TO_RUN`)."""
    here = Path(start if start is not None else Path.cwd()).resolve()
    return next((d for d in (here, *here.parents) if (d / "benchmarks").is_dir()), here)


def solver_bench_path(start: str | Path | None = None) -> Path:
    """Where ``benchmarks/solver_bench.py`` writes its JSON (:data:`RESULTS_FILE`), in the
    checkout found from ``start`` (:func:`repo_root`)."""
    return repo_root(start) / RESULTS_FILE


#: Variants of the solver benchmark, in table order.
BENCH_VARIANTS = ("ipopt_inmemory", "inmemory", "generated_converged", "generated_rti")
BENCH_LABELS = {"ipopt_inmemory": "IPOPT in memory", "inmemory": "CasADi solver in memory",
                "inmemory_rti": "in memory, real-time iteration",
                "generated_rti_sqpmethod": "generated C, real-time iteration (sqpmethod)",
                "generated_fatrop": "generated C, fatrop every step",
                "generated_converged": "generated C, converged",
                "generated_rti": "generated C, real-time iteration",
                "generated_rti_onejac": "generated C, real-time iteration (one Jacobian)",
                "generated_rti_hpipm": "generated C, real-time iteration on hpipm's "
                                       "structured QP",
                "generated_rti_hpipm_robust": "generated C, real-time iteration on hpipm "
                                              "(robust mode)",
                "generated_converged_hpipm": "generated C, converged SQP on hpipm's "
                                             "structured QP"}
BENCH_SECTIONS = {"benchmark_ocp": "benchmark OCP (fixed, N = 40 × 1 s)",
                  "project_nmpc": "the project's NMPC"}


def load_solver_bench(path=None) -> dict | None:
    """The solver benchmark's results (``None`` when the file does not exist)."""
    p = Path(path) if path is not None else solver_bench_path()
    if not p.is_file():
        return None
    return json.loads(p.read_text())


def solver_bench_table(data: dict, section: str = "benchmark_ocp") -> str:
    """Markdown table of one section of the solver benchmark (median / p90 / max per step,
    iterations, ratio to IPOPT, final error, bound violation)."""
    sec = data.get(section) or {}
    header = ["variant", "median [ms]", "p90 [ms]", "max [ms]", "iterations (median)",
              "× faster than IPOPT (wall / CPU)", "final error [m]", "max bound violation"]
    body = []
    for v in list(BENCH_VARIANTS) + [k for k in sec if k not in BENCH_VARIANTS]:
        e = sec.get(v)
        if not isinstance(e, dict) or "median_ms" not in e:
            continue
        body.append([BENCH_LABELS.get(v, v), fmt(e.get("median_ms"), ".3g"),
                     fmt(e.get("p90_ms"), ".3g"), fmt(e.get("max_ms"), ".3g"),
                     fmt(e.get("iterations_median"), ".3g"),
                     f"{fmt(e.get('ratio_to_ipopt'), '.1f')} / {fmt(e.get('ratio_to_ipopt_cpu'), '.1f')}",
                     fmt(e.get("final_error_m"), ".3g"), fmt(e.get("max_bound_violation"), ".1e")])
    return markdown_table(header, body)


def solver_bench_conclusions(data: dict, period_s: float = 1.0) -> list[str]:
    """Sentences from the solver benchmark: the speed-ups over IPOPT measured in the same run
    against the targets of the codegen issue (real-time iteration ≥ 60 ×, converged ≥ 10 ×, on
    the benchmark OCP), the share of the control period the project's NMPC spends solving with
    each generated variant (target < 2 %), and the two-core throughput."""
    out = []
    m = data.get("machine") or {}
    if m:
        flags = m.get("flags", "?")
        flags = " ".join(flags) if isinstance(flags, (list, tuple)) else flags
        load = m.get("loadavg_start")
        load = (f"; load average {load[0]:.1f} at the start (the machine is shared)"
                if isinstance(load, (list, tuple)) and load else "")
        out.append(f"Measured on {m.get('cpu', '?')} ({m.get('cores', '?')} cores), CasADi "
                   f"{m.get('casadi', '?')}, compiler flags {flags}{load}.")
    for section, name in BENCH_SECTIONS.items():
        sec = data.get(section) or {}
        for v, target in (("generated_rti", 60.0), ("generated_converged", 10.0),
                          ("generated_rti_hpipm", 30.0), ("generated_converged_hpipm", 10.0)):
            e = sec.get(v)
            if not isinstance(e, dict) or e.get("ratio_to_ipopt") is None:
                continue
            r = float(e["ratio_to_ipopt"])
            cpu = e.get("ratio_to_ipopt_cpu")
            cpu = f" ({float(cpu):.1f} × in CPU time)" if cpu is not None else ""
            verdict = (f" — {'meets' if r >= target else 'misses'} the {target:g} × target"
                       if section == "benchmark_ocp" else "")
            out.append(f"{name}: {BENCH_LABELS[v]} is {r:.1f} × faster than IPOPT in memory at the "
                       f"median{cpu}, {e['median_ms']:.3g} ms per step{verdict}.")
    proj = data.get("project_nmpc") or {}
    for v, e in proj.items():
        if not (v.startswith("generated") and isinstance(e, dict) and e.get("median_ms")):
            continue
        frac = e.get("fraction_of_period_median")
        pct = 100.0 * (float(frac) if frac is not None else e["median_ms"] / (1e3 * period_s))
        out.append(f"The project's NMPC with the {BENCH_LABELS.get(v, v)} spends {pct:.2f} % of its "
                   f"{period_s:g} s control period solving at the median step — "
                   f"{'meets' if pct < 2.0 else 'misses'} the 2 % target (its slowest step: "
                   f"{e.get('max_ms', math.nan):.4g} ms).")
    for section, name in BENCH_SECTIONS.items():
        for v, e in (data.get(section) or {}).items():
            two = e.get("two_cores") if isinstance(e, dict) else None
            if not isinstance(two, dict) or not v.startswith("generated"):
                continue
            one, par = two.get("single_solves_per_s"), two.get("parallel_solves_per_s")
            if one and par:
                out.append(f"{name}, {BENCH_LABELS.get(v, v)} on 2 cores: two closed loops at "
                           f"once (one per core) solve {par:.3g} times per second in total, "
                           f"against {one:.3g} for one loop alone ({par / one:.2f} ×).")
    return out


@dataclass
class BenchResults:
    """The solver benchmark's results as a notebook shows them (see :func:`solver_bench`).

    Attributes
    ----------
    data : dict or None
        The JSON of ``benchmarks/solver_bench.py``.
    notes : list of str
        Where the numbers come from, or why there are none and how to produce them.
    """

    data: dict | None
    notes: list


def solver_bench(path=None) -> BenchResults:
    """The solver benchmark's saved results, and where they come from.

    Nothing is run here: the benchmark is a script of the source checkout
    (``benchmarks/solver_bench.py``), not part of the package. Without the file the notes say
    how to produce it.

    Parameters
    ----------
    path : path, optional
        The JSON (default :func:`solver_bench_path`).
    """
    p = Path(path) if path is not None else solver_bench_path()
    data = load_solver_bench(p)
    try:
        shown = p.resolve().relative_to(repo_root())
    except ValueError:
        shown = p
    if data is None:
        return BenchResults(None, [f"No saved results of the solver benchmark ({shown} does not "
                                   f"exist): {HOW_TO_RUN}. No benchmark table."])
    when = (data.get("machine") or {}).get("date")      # when it was measured
    when = (str(when)[:16].replace("T", " ") + " UTC" if when else
            datetime.datetime.fromtimestamp(p.stat().st_mtime).strftime("%Y-%m-%d %H:%M"))
    return BenchResults(data, [f"Saved results of benchmarks/solver_bench.py ({shown}, written "
                               f"{when}); `python benchmarks/solver_bench.py` remakes them."])
