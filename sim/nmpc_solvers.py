"""The NMPC's solvers as the notebooks show them: generated C or in memory, what the quick mode
may compile, step times per solver, the walk-through of generating, compiling, caching and
loading the OCP (``codegen.ipynb``) and the solver benchmark's saved results.

The NMPC's generated-solver integration is :mod:`ocp.nmpc_codegen` (``NMPCConfig.codegen``,
default on: the first use of a configuration compiles for minutes, later uses load from the
cache). The notebooks' quick mode must not spend minutes in the compiler, so
:func:`run_settings` runs the NMPC in memory there unless its solvers are already compiled,
and the codegen walk-through builds :data:`QUICK_CODEGEN` (the small configuration that the test
suite of the generated solver compiles, so CI loads it from the shared cache). Every such
choice comes back as a sentence that the notebook prints.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model import Platform, VerenikiParams
from model.validation import check_int

from .study.compare import available, run_one, step_time_stats
from .study.tables import fmt as _fmt
from .study.tables import markdown_table
from .tasks import get_task

#: Labels of the NMPC's solver variants in the step-time comparison.
GENERATED, IN_MEMORY = "generated C", "in-memory CasADi"

#: NMPC settings of the quick mode's generated solver when the project's is not compiled: the
#: configuration tests/ocp/test_nmpc_codegen.py compiles (10 intervals, -O0: seconds to compile).
QUICK_CODEGEN = {"horizon": 10, "compile_flags": ("-O0",)}


# --------------------------------------------------------------------------------------------
# Which solver the NMPC runs use
# --------------------------------------------------------------------------------------------

def integration():
    """:mod:`ocp.nmpc_codegen` (the NMPC's generated-solver integration), or ``None`` where
    this installation has none."""
    try:
        from ocp import nmpc_codegen
    except ImportError:
        return None
    return nmpc_codegen


def _has_codegen_setting() -> bool:
    from ocp.nmpc_config import NMPCConfig

    return "codegen" in NMPCConfig.__dataclass_fields__


def make_nmpc(task: str = "A", **settings):
    """The registry's NMPC for ``task`` on the nominal platform with ``settings``."""
    from ocp.registry import make_controller

    return make_controller("nmpc", Platform(VerenikiParams()), get_task(task).problem(),
                           **settings)


def _entry_valid(key: str) -> bool:
    from codegen import cache as cg_cache

    entry = cg_cache.entry_dir(cg_cache.entries_dir(), key)
    return cg_cache.read_valid_manifest(entry, key) is not None


def missing_solvers(controller) -> list[str]:
    """The solvers of ``controller`` (an NMPC) whose generated library is not in the codegen
    cache, with the key its integration would build (nothing is compiled)."""
    import codegen

    ncg = integration()
    if ncg is None:
        return list(controller.solver_specs())
    options = ncg.compile_options(controller.config)
    try:
        return [s for s, (fn, _) in controller.solver_specs().items()
                if not _entry_valid(codegen.cache_key(fn, options=options))]
    except codegen.CompilerNotFoundError:
        return list(controller.solver_specs())


def run_settings(quick: bool = False) -> tuple[dict, list]:
    """NMPC settings for the notebooks' closed-loop runs, and sentences saying which solver
    they use.

    Full mode: the project's default (the generated solver where the integration exists).
    Quick mode: the default too if its generated solvers are already in the cache; otherwise
    ``codegen=False`` (in memory: the same solutions, slower, no compile).
    """
    import codegen

    if integration() is None or not _has_codegen_setting():
        return {}, ["The NMPC of this installation has no generated-solver integration: it solves "
                    "in memory."]
    probe = make_nmpc(codegen=False)
    from ocp.nmpc_config import NMPCConfig

    default_generated = NMPCConfig().codegen
    if not default_generated:
        return {}, ["The NMPC solves in memory (VERENIKI_NMPC_CODEGEN=0 turns its generated "
                    "solver off)."]
    if not codegen.have_compiler():
        return {"codegen": False}, ["No C compiler: the NMPC solves in memory."]
    missing = missing_solvers(probe)
    if not missing:
        return {}, [f"The NMPC solves with its generated C solvers ({', '.join(probe.solver_specs())}), "
                    "loaded from the cache."]
    if quick:
        return {"codegen": False}, [
            f"Quick mode: the NMPC's generated solvers ({', '.join(missing)}) are not compiled in "
            f"this cache ({codegen.cache_root()}) and compiling them takes minutes, so the NMPC "
            "runs solve in memory (the same solutions, slower)."]
    return {}, [f"The NMPC solves with its generated C solvers ({', '.join(probe.solver_specs())}); "
                f"{', '.join(missing)} not in the cache yet: compiled once, by the first run."]


def prepare(settings: dict | None = None) -> list:
    """Build (or load) the generated solvers of the NMPC with ``settings`` once in this process,
    so that the worker processes of a sweep load them from the cache instead of each compiling
    them. Returns a sentence per solver."""
    ctrl = make_nmpc(**(settings or {}))
    builds = getattr(ctrl, "codegen_builds", {}) or {}
    import codegen

    return [f"{s}: {codegen.describe(b)}" for s, b in builds.items()]


# --------------------------------------------------------------------------------------------
# Step times: generated C versus in memory
# --------------------------------------------------------------------------------------------

@dataclass
class StepTimes:
    """NMPC step times per solver variant (see :func:`nmpc_step_times`).

    Attributes
    ----------
    step_times : dict
        Variant label -> step times [s] (array), for the variants that ran.
    stats : dict
        Variant label -> :func:`step_time_stats`, or -> why it did not run (str).
    reference : str or None
        The label the others are compared with (the in-memory solver).
    period_s : float
        The NMPC's control period [s].
    notes : list of str
        Sentences on what ran and why (e.g. a solver that was not available).
    results : dict
        Variant label -> :class:`sim.SimulationResult`.
    """

    step_times: dict
    stats: dict
    reference: str | None
    period_s: float
    notes: list
    results: dict


def variant_of(result) -> str:
    """:data:`GENERATED` or :data:`IN_MEMORY`: which solver an NMPC run used (its final config:
    a controller without a compiler switches itself to ``codegen=False``)."""
    cc = result.config.get("controller_config") or {}
    return GENERATED if cc.get("codegen") else IN_MEMORY


def solver_variants(quick: bool = False) -> tuple[dict, list]:
    """The NMPC solver variants to time: label -> NMPC settings (or a string saying why the
    variant cannot run), and sentences on the choice.

    Both variants share every setting but ``codegen``: the project's default configuration, or
    in quick mode — unless that is already compiled — :data:`QUICK_CODEGEN` (compiled in
    seconds, or loaded from the cache the generated solver's tests filled).
    """
    import codegen

    ok, why = available("nmpc")
    if not ok:
        return {}, [f"The NMPC step times cannot be measured: {why}."]
    if integration() is None or not _has_codegen_setting():
        return ({GENERATED: "this installation's NMPC has no generated-solver integration",
                 IN_MEMORY: {}}, ["Only the in-memory solver can be timed here."])
    if not codegen.have_compiler():
        return ({GENERATED: "no C compiler was found", IN_MEMORY: {"codegen": False}},
                ["No C compiler: only the in-memory solver is timed."])
    base: dict = {}
    notes = ["Both variants: the project's NMPC configuration."]
    if quick and missing_solvers(make_nmpc(codegen=False)):
        base = dict(QUICK_CODEGEN)
        notes = [f"Quick mode: the project's generated solvers are not compiled in this cache, so "
                 f"both variants use a small configuration ({base['horizon']} intervals, compiled "
                 f"with {' '.join(base['compile_flags'])}); the numbers illustrate, the full run "
                 "times the project's NMPC."]
    return {GENERATED: {**base, "codegen": True}, IN_MEMORY: {**base, "codegen": False}}, notes


def step_times(task: str = "A", *, seed: int = 0, t_final: float | None = None,
               quick: bool = False, reuse=None, variants: dict | None = None) -> StepTimes:
    """Run the NMPC on ``task`` (realistic sea, GPS sensor, one seed) once per solver variant
    and collect its compute time per step.

    Parameters
    ----------
    task : str
    seed : int
    t_final : float, optional
        Duration [s] (default the task's T).
    quick : bool
        See :func:`solver_variants`.
    reuse : sim.SimulationResult, optional
        An NMPC run of this task, seed and duration with the project's configuration: it stands
        for its variant (:func:`variant_of`) instead of a new run, when the variants are the
        project's configuration.
    variants : dict, optional
        Label -> settings or reason (default :func:`solver_variants`).
    """
    notes: list = []
    if variants is None:
        variants, notes = solver_variants(quick)
    reusable = {}
    T = float(get_task(task).t_final if t_final is None else t_final)
    if (reuse is not None and reuse.config.get("seed") == seed
            and reuse.config["task"]["name"] == get_task(task).name
            and math.isclose(float(reuse.t[-1]), T)
            and not any(isinstance(v, dict) and "horizon" in v for v in variants.values())):
        reusable[variant_of(reuse)] = reuse
    times, stats, results = {}, {}, {}
    period = math.nan
    for lab, settings in variants.items():
        if isinstance(settings, str):
            stats[lab] = settings
            continue
        r = reusable.get(lab)
        if r is None:
            r = run_one(task, make_nmpc(task, **settings), seed=seed, t_final=t_final)
        else:
            notes.append(f"{lab}: the comparison's NMPC run above.")
        if variant_of(r) != lab:
            stats[lab] = (f"the controller asked for {lab} ran with the {variant_of(r)} solver "
                          "(e.g. no working C compiler)")
            continue
        period = float(r.config["control_dt_s"])
        times[lab] = np.asarray(r.solve_time_s, float)
        stats[lab] = step_time_stats(times[lab], period)
        results[lab] = r
    ref = IN_MEMORY if IN_MEMORY in times else None
    if GENERATED in results and IN_MEMORY in results:
        a, b = results[GENERATED].x, results[IN_MEMORY].x
        if a.shape == b.shape:
            dx = np.abs(a - b)
            notes.append(f"The generated and in-memory closed loops differ by at most "
                         f"{dx[:, 0:2].max():.2e} m in position and {dx[:, 6:9].max():.2e} N in "
                         "thrust over the run.")
    return StepTimes(times, stats, ref, period if math.isfinite(period) else 1.0, notes, results)


# --------------------------------------------------------------------------------------------
# The walk-through: generate, compile, cache, load, same answers
# --------------------------------------------------------------------------------------------

@dataclass
class CodegenDemo:
    """What the codegen notebook generates (see :func:`codegen_demo`).

    Attributes
    ----------
    controller : ocp.nmpc.NMPC
        Built with ``codegen=False``: the notebook builds its solvers step by step.
    settings : dict
        Its NMPC settings apart from ``codegen``.
    specs : dict
        Solver name -> ``(Function, metadata)`` (:meth:`ocp.nmpc.NMPC.solver_specs`).
    note : str
        What was chosen and why.
    """

    controller: object
    settings: dict
    specs: dict
    note: str


def codegen_demo(quick: bool = False) -> CodegenDemo:
    """The NMPC whose solvers the codegen notebook generates: the project's configuration, or
    in quick mode — unless that is already compiled — :data:`QUICK_CODEGEN`."""
    off = {"codegen": False} if _has_codegen_setting() else {}
    ctrl = make_nmpc(**off)
    N = ctrl.config.horizon
    desc = f"{N} intervals of {ctrl.config.interval:g} s"
    if not quick:
        return CodegenDemo(ctrl, {}, ctrl.solver_specs(),
                           f"The project's NMPC ({desc}), solvers {', '.join(ctrl.solver_specs())}.")
    if integration() is not None and not missing_solvers(ctrl):
        return CodegenDemo(ctrl, {}, ctrl.solver_specs(), f"Quick mode: the project's NMPC "
                           f"({desc}), whose solvers are already compiled in the cache.")
    small_settings = (dict(QUICK_CODEGEN) if _has_codegen_setting()
                      else {"horizon": QUICK_CODEGEN["horizon"]})
    small = make_nmpc(**off, **small_settings)
    return CodegenDemo(small, small_settings, small.solver_specs(),
                       f"Quick mode: the project's solvers are not compiled in this cache and "
                       f"compiling them takes minutes; this run generates the NMPC with "
                       f"{QUICK_CODEGEN['horizon']} intervals instead of {N}, compiled with "
                       f"{' '.join(QUICK_CODEGEN['compile_flags'])} — the same code path.")


def generated_controller(demo: CodegenDemo) -> tuple[object | None, str]:
    """An NMPC with ``demo``'s settings and ``codegen=True``: its constructor builds or loads
    its solvers itself. Returns the controller (``None`` without the integration) and its
    ``codegen_status``."""
    if integration() is None or not _has_codegen_setting():
        return None, "This installation's NMPC has no generated-solver integration."
    ctrl = make_nmpc(**demo.settings, codegen=True)
    return ctrl, f"codegen_status: {ctrl.codegen_status}"


def build_solvers(demo: CodegenDemo) -> tuple[dict, list]:
    """Build (or load) every solver of ``demo`` through the NMPC's integration
    (:func:`ocp.nmpc_codegen.build_solvers`: ``codegen.build`` with the config's compiler
    options), timed.

    Returns
    -------
    (builds, notes)
        ``builds``: solver -> ``(codegen.BuildResult, wall time of the call [s])``; ``notes``: a
        sentence per solver, or why nothing was built.
    """
    import codegen

    ncg = integration()
    if ncg is None:
        return {}, ["This installation has no generated-solver integration for the NMPC "
                    "(ocp.nmpc_codegen): nothing is generated."]
    if not codegen.have_compiler(ncg.compile_options(demo.controller.config)):
        return {}, ["No C compiler was found: nothing is generated (the NMPC then solves in "
                    "memory)."]
    builds, notes = {}, []
    for s in demo.specs:
        t0 = time.perf_counter()
        b = ncg.build_solvers(demo.controller, [s])[s]
        wall = time.perf_counter() - t0
        builds[s] = (b, wall)
        how = (f"loaded from the cache without compiling (its build took {b.compile_time_s:.1f} s "
               "in the compiler)" if b.reused else
               f"generated and compiled ({b.compile_time_s:.1f} s in the compiler)")
        notes.append(f"{s}: {how} in {wall:.2f} s; key {b.key[:16]}, C source "
                     f"{b.c_size_bytes / 1e6:.2f} MB, library {b.so_path.stat().st_size / 1e6:.2f} MB.")
    return builds, notes


def function_summary(fn) -> dict:
    """Name, inputs and outputs (name and shape) of a CasADi Function."""
    return {"name": fn.name(),
            "inputs": [(fn.name_in(i), fn.size1_in(i), fn.size2_in(i)) for i in range(fn.n_in())],
            "outputs": [(fn.name_out(i), fn.size1_out(i), fn.size2_out(i))
                        for i in range(fn.n_out())]}


def functions_table(specs: dict) -> str:
    """Markdown table of the NMPC's solver Functions: ``solver -> (Function, options)``."""
    header = ["solver", "Function", "plugin", "horizon", "inputs", "outputs"]
    body = []
    for s, (fn, opts) in specs.items():
        f = function_summary(fn)
        shape = lambda io: ", ".join(f"{n} ({r}×{c})" if c > 1 else f"{n} ({r})" for n, r, c in io)
        body.append([s, f"`{f['name']}`", str(opts.get("plugin", "")), str(opts.get("horizon", "")),
                     shape(f["inputs"]), shape(f["outputs"])])
    return markdown_table(header, body)


def nmpc_ocp_inputs(controller, task: str = "A", warm: bool = False, specs: dict | None = None
                    ) -> list:
    """Inputs of the NMPC's OCP Function at the task's start (platform at rest, jets idle, no
    disturbance estimate, the controller's pose weights).

    Parameters
    ----------
    controller : ocp.nmpc.NMPC
    task : str
    warm : bool
        ``False``: the initial guess and zero multipliers (a cold start). ``True``: as in closed
        loop one step later — the solution of the cold problem by the controller's cold-start
        solver (fatrop by default), shifted by one interval, the state moved along its plan.
    specs : dict, optional
        ``solver -> (Function, metadata)`` to take the cold-start solver from (default
        ``controller.solver_specs()``).
    """
    t = get_task(task)
    ocp = controller.ocp
    x0 = np.asarray(controller.platform.initial_state(t.eta_start), float).reshape(-1)
    args = [x0, np.asarray(t.eta_target, float), np.zeros(3), ocp.initial_guess(x0),
            np.zeros(ocp.nw), np.zeros(ocp.ng), ocp.pose_weights]
    if not warm:
        return args
    specs = specs if specs is not None else controller.solver_specs()
    cfg = controller.config
    cold = cfg.cold_start_solver or cfg.solver
    fn = specs[cold][0] if cold in specs else controller.ocp.solver_function(cold)[0]
    res = fn(*args)
    w, lam_x, lam_g = (np.asarray(r, float).reshape(-1) for r in res[:3])
    x1 = np.asarray(res[4], float)[:, 1]           # the plan's state one interval later
    lx, lg = ocp.shift_dual(lam_x, lam_g, 1)
    return [x1, args[1], args[2], ocp.shift_primal(w, x1, 1), lx, lg, args[6]]


def compare_functions(reference, other, args, repeats: int = 3) -> dict:
    """Evaluate two Functions of one signature on the same inputs.

    Returns
    -------
    dict
        ``max_abs_diff`` (output name -> max |difference|), ``max_abs_diff_all``,
        ``reference_ms``, ``other_ms`` (median wall time per call over ``repeats``) and
        ``reference_name``, ``other_name``.
    """
    repeats = check_int("repeats", repeats, low=1)
    outs, ms = [], []
    for fn in (reference, other):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = fn(*args)
            times.append(time.perf_counter() - t0)
        res = res if isinstance(res, (list, tuple)) else [res]
        outs.append([np.asarray(r, float) for r in res])
        ms.append(1e3 * float(np.median(times)))
    diffs = {reference.name_out(i): float(np.max(np.abs(a - b))) if a.size else 0.0
             for i, (a, b) in enumerate(zip(outs[0], outs[1], strict=True))}
    return {"max_abs_diff": diffs, "max_abs_diff_all": max(diffs.values()) if diffs else 0.0,
            "reference_ms": ms[0], "other_ms": ms[1], "reference_name": reference.name(),
            "other_name": other.name()}


def repo_root() -> Path:
    """The source tree this package runs from (``benchmarks/`` lives there)."""
    return Path(__file__).resolve().parent.parent


def solver_bench_path() -> Path:
    """Where ``benchmarks/solver_bench.py`` writes its JSON."""
    return repo_root() / "benchmarks" / "results" / "solver_bench.json"


#: Variants of the solver benchmark (issue 7), in table order.
BENCH_VARIANTS = ("ipopt_inmemory", "inmemory", "generated_converged", "generated_rti")
BENCH_LABELS = {"ipopt_inmemory": "IPOPT in memory", "inmemory": "CasADi solver in memory",
                "inmemory_rti": "in memory, real-time iteration",
                "generated_rti_sqpmethod": "generated C, real-time iteration (sqpmethod)",
                "generated_fatrop": "generated C, fatrop every step",
                "generated_converged": "generated C, converged",
                "generated_rti": "generated C, real-time iteration"}
#: What a quick-mode notebook runs of the benchmark when it has no saved results (no compiling).
QUICK_BENCH_VARIANTS = ("ipopt_inmemory", "inmemory")
BENCH_SECTIONS = {"benchmark_ocp": "benchmark OCP (fixed, N = 40 × 1 s)",
                  "project_nmpc": "the project's NMPC"}


def load_solver_bench(path=None) -> dict | None:
    """The solver benchmark's results (``None`` when the file does not exist)."""
    import json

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
        body.append([BENCH_LABELS.get(v, v), _fmt(e.get("median_ms"), ".3g"),
                     _fmt(e.get("p90_ms"), ".3g"), _fmt(e.get("max_ms"), ".3g"),
                     _fmt(e.get("iterations_median"), ".3g"),
                     f"{_fmt(e.get('ratio_to_ipopt'), '.1f')} / {_fmt(e.get('ratio_to_ipopt_cpu'), '.1f')}",
                     _fmt(e.get("final_error_m"), ".3g"), _fmt(e.get("max_bound_violation"), ".1e")])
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
        for v, target in (("generated_rti", 60.0), ("generated_converged", 10.0)):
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


def manifest_summary(build) -> dict:
    """The cache entry's manifest of a :class:`codegen.BuildResult`, and its files with sizes."""
    import json

    man = json.loads((build.path / "manifest.json").read_text())
    files = {p.name: p.stat().st_size for p in sorted(build.path.iterdir()) if p.is_file()}
    return {"manifest": man, "files": files}


@dataclass
class BenchResults:
    """The solver benchmark's results as a notebook shows them (see :func:`solver_bench`).

    Attributes
    ----------
    data : dict or None
        The JSON of ``benchmarks/solver_bench.py``.
    notes : list of str
        Where the numbers come from (saved results or a run made now), or why there are none.
    """

    data: dict | None
    notes: list


def solver_bench(quick: bool = False, steps: int | None = None, path=None,
                 timeout_s: float = 7200.0) -> BenchResults:
    """The solver benchmark's results: its saved JSON where it exists, else a run made now.

    Parameters
    ----------
    quick : bool
        Run, when there is no saved result, a shortened benchmark (``steps`` closed-loop steps)
        instead of the full one; the notes say so.
    steps : int, optional
        Closed-loop steps of a quick run.
    path : path, optional
        The JSON (default :func:`solver_bench_path`).
    timeout_s : float
        Longest run allowed [s].
    """
    import datetime
    import subprocess
    import sys

    p = Path(path) if path is not None else solver_bench_path()
    data = load_solver_bench(p)
    if data is not None:
        when = (data.get("machine") or {}).get("date")      # when it was measured
        when = (str(when)[:16].replace("T", " ") + " UTC" if when else
                datetime.datetime.fromtimestamp(p.stat().st_mtime).strftime("%Y-%m-%d %H:%M"))
        try:
            shown = p.resolve().relative_to(repo_root())
        except ValueError:
            shown = p
        return BenchResults(data, [f"Saved results of benchmarks/solver_bench.py ({shown}, "
                                   f"written {when}); `python benchmarks/solver_bench.py` "
                                   "remakes them."])
    script = repo_root() / "benchmarks" / "solver_bench.py"
    if not script.is_file():
        return BenchResults(None, ["benchmarks/solver_bench.py is not on this installation (the "
                                   "codegen issue's benchmark): no benchmark table."])
    with tempfile.TemporaryDirectory(prefix="solver-bench-") as out:
        argv = [sys.executable, str(script), "--out", out]
        if quick:   # in-memory variants only: the generated ones would compile for minutes
            argv += ["--quick", "--problems", "benchmark_ocp", "--variants",
                     ",".join(QUICK_BENCH_VARIANTS)] + (["--steps", str(int(steps))] if steps else [])
        t0 = time.perf_counter()
        proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s,
                              cwd=repo_root())
        wall = time.perf_counter() - t0
        data = load_solver_bench(Path(out) / "solver_bench.json")
    if proc.returncode != 0 or data is None:
        tail = (proc.stderr or proc.stdout or "").strip().splitlines()[-1:] or ["no output"]
        return BenchResults(None, [f"benchmarks/solver_bench.py failed (exit {proc.returncode}): "
                                   f"{tail[0]}"])
    mode = (f"a shortened run (quick mode: {steps or 'its quick'} steps, the benchmark OCP, "
            f"in-memory variants {', '.join(QUICK_BENCH_VARIANTS)} only, nothing compiled): the "
            "timings illustrate the table, they are not the benchmark" if quick else "a full run")
    return BenchResults(data, [f"No saved results: benchmarks/solver_bench.py was run now, {mode}, "
                               f"in {wall:.0f} s."])
