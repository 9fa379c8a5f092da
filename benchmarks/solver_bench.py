"""Generated C solvers against in-memory CasADi solvers (IPOPT and the structure-suited ones),
on the fixed benchmark OCP of issue 7 and on the project's NMPC, in closed loop, on this machine.

Not a test: it prints and saves tables and asserts nothing about time.

Problems
--------
``benchmark_ocp``: the fixed problem of issue 7 (:mod:`bench_ocp`): 40 x 1 s, RK4, 150
closed-loop steps of 1 s from x = y = -20 m, psi = -20 deg on the model's plant (RK4 at 0.1 s),
calm water, warm-started from the shifted solution (primal and multipliers).
``project_nmpc``: the project's NMPC (:mod:`ocp.nmpc`) on Task A, calm water, ideal sensor,
150 s; the time is the whole control step (EKF, target, solve, checks); for the generated
variants ``solver_call_median_ms`` is the part spent inside the generated solver calls.

Variants (one entry each, same names under both problems)
---------------------------------------------------------
``ipopt_inmemory``   IPOPT in memory (defaults: exact Hessian, MUMPS, tol 1e-8) every step —
                     what a typical do-mpc user runs.
``inmemory``         the structure-suited CasADi solver in memory: sqpmethod + qrqp with the
                     exact Hessian, converged (tol 1e-8), warm-started; fatrop for the first step
                     and as fallback.
``generated_converged``  the same solvers generated to C, compiled, loaded by casadi.external.
``generated_rti``    a generated real-time iteration: sqpmethod with ``max_iter=1`` and no line
                     search, i.e. one full SQP step per control step (exact Hessian, qrqp), after
                     a converged fatrop first step; a step whose result violates the constraints
                     by more than 1e-2 falls back to the converged SQP (counted in
                     ``fallbacks``).
Extras on the benchmark OCP: ``inmemory_rti`` (the same RTI in memory),
``generated_rti_onejac`` (the same step written as one Function, :meth:`BenchOCP.rti_function`:
identical iterates without sqpmethod's second Jacobian evaluation at the new point — it buys
nothing measurable) and ``generated_fatrop`` (generated fatrop every step, the robust interior
point).

Per variant: ``median_ms``, ``p90_ms``, ``max_ms`` of the solver time per step over steps
2..N (the cold first step is ``first_step_ms``), ``iterations_median`` (generated solvers have no
``stats()``: for the converged ones the in-memory twin is replayed on the recorded inputs, which
also checks that both agree, ``twin_max_abs_diff``; an RTI is 1 by construction),
``final_error_m``, ``max_bound_violation`` (of the applied commands: thrust [kN], angle step
[rad]), ``ratio_to_ipopt`` (IPOPT median / this median, same run), the compile time and library
size of what it loads, and ``two_cores`` (one closed loop alone on core 0 vs two at once, one
per core, in separate processes: solver throughput in solves per second of solver time).

Usage::

    python benchmarks/solver_bench.py                 # everything (compiles once, then cached)
    python benchmarks/solver_bench.py --quick         # 20 steps, no two-core runs, no profile
    python benchmarks/solver_bench.py --problems benchmark_ocp --variants generated_rti
    python benchmarks/solver_bench.py --profile       # also time jac / hess / QP separately
    python benchmarks/solver_bench.py --flags "-O3 -march=native"

The cache is codegen's (``$VERENIKI_CACHE_DIR`` or ``--cache-dir``). Results:
``benchmarks/results/solver_bench.json`` and ``.md`` (git-ignored).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_ocp as bo  # noqa: E402

import codegen  # noqa: E402
from model import Platform, PowerCurve  # noqa: E402
from ocp.nmpc import make_nmpc  # noqa: E402
from sim import TASKS  # noqa: E402
from sim.environment import CalmWater  # noqa: E402
from sim.io import loadavg  # noqa: E402
from sim.io import machine_info as _machine  # noqa: E402
from sim.metrics import compute_metrics  # noqa: E402
from sim.plant import Plant  # noqa: E402
from sim.sensors import IdealSensor  # noqa: E402
from sim.simulate import closed_loop  # noqa: E402

REQUIRED = ("ipopt_inmemory", "inmemory", "generated_converged", "generated_rti")
OCP_VARIANTS = REQUIRED + ("inmemory_rti", "generated_rti_onejac", "generated_fatrop")
NMPC_VARIANTS = REQUIRED
PROBLEMS = ("benchmark_ocp", "project_nmpc")
TARGETS = {"generated_rti": 60.0, "generated_converged": 10.0}


# --- helpers -----------------------------------------------------------------------------------
def _stats(ms: np.ndarray, prefix: str = "") -> dict:
    keys = [f"{prefix}median_ms", f"{prefix}p90_ms", f"{prefix}max_ms"]
    if ms.size == 0:
        return dict.fromkeys(keys)
    return dict(zip(keys, (float(np.median(ms)), float(np.percentile(ms, 90)),
                           float(ms.max())), strict=True))


def _median_or_none(vals) -> float | None:
    vals = [v for v in vals if v is not None]
    return float(np.median(vals)) if vals else None


def machine_info(options: codegen.CompileOptions) -> dict:
    """:func:`sim.io.machine_info` plus the compiler and flags the generated variants use."""
    try:
        cc = codegen.compiler_info(options)
        compiler = f"{cc.path}: {cc.version.splitlines()[0]}"
    except RuntimeError as exc:
        compiler = f"unavailable ({exc})"
    info = _machine()
    date = info.pop("date")
    info.update(compiler=compiler, flags=list(options.flags),
                link_flags=list(options.extra_link_flags), date=date)
    return info


class Builder:
    """``codegen.build`` with one compile options / cache, remembering what it built."""

    def __init__(self, options: codegen.CompileOptions, cache_dir, verbose=True):
        self.options, self.cache_dir, self.verbose = options, cache_dir, verbose
        self.built: dict = {}

    def __call__(self, fn: ca.Function) -> ca.Function:
        if fn.name() not in self.built:
            if self.verbose:
                print(f"  building {fn.name()} ...", flush=True)
            res = codegen.build(fn, options=self.options, cache_dir=self.cache_dir)
            if self.verbose:
                print("  " + codegen.describe(res), flush=True)
            self.built[fn.name()] = res
        return self.built[fn.name()].function

    def describe(self, names) -> dict:
        return describe_builds([self.built[n] for n in names])


def describe_builds(results) -> dict:
    """Function name -> key, C size, library size, compile time of each build."""
    return {r.function.name(): {"key": r.key[:16], "c_size_bytes": r.c_size_bytes,
                                "so_size_bytes": r.so_path.stat().st_size,
                                "compile_time_s": r.compile_time_s, "reused": r.reused}
            for r in results}


# --- benchmark OCP -----------------------------------------------------------------------------
def ocp_controller(ocp: bo.BenchOCP, variant: str, build: Builder | None):
    """``(controller, generated Function names, twin)`` of ``variant`` on the benchmark OCP."""
    mem = lambda kind, **kw: bo.InMemory(ocp, kind, **kw)  # noqa: E731
    C = bo.BenchController
    if variant == "ipopt_inmemory":
        return C(ocp, mem("ipopt")), [], None
    if variant == "inmemory":
        return C(ocp, mem("sqp"), cold=mem("fatrop")), [], None
    if variant == "inmemory_rti":
        return C(ocp, mem("sqp", rti=True), cold=mem("fatrop"), rescue=[mem("sqp")],
                 accept="rti"), [], None
    if build is None:
        raise RuntimeError(f"{variant} needs a C compiler")
    sqp, fat = ocp.function("sqp"), ocp.function("fatrop")
    if variant == "generated_converged":
        return (C(ocp, build(sqp), cold=build(fat)), [sqp.name(), fat.name()],
                ("sqp", {}))
    if variant == "generated_rti":
        srti = ocp.function("sqp", rti=True)
        return (C(ocp, build(srti), cold=build(fat), rescue=[build(sqp)], accept="rti"),
                [srti.name(), sqp.name(), fat.name()], None)
    if variant == "generated_rti_onejac":
        rti = ocp.rti_function()
        return (C(ocp, build(rti), cold=build(fat), rescue=[build(sqp)], accept="rti"),
                [rti.name(), sqp.name(), fat.name()], None)
    if variant == "generated_fatrop":
        return C(ocp, build(fat)), [fat.name()], ("fatrop", {})
    raise ValueError(f"variant={variant!r} is not known; one of {OCP_VARIANTS}")


def ocp_loop(ocp, ctrl, steps, result: dict):
    """Generator: the closed loop of ``ctrl`` on the benchmark OCP, one step per ``next()``."""
    ctrl.reset()
    return bo.closed_loop_steps(ocp, ctrl.step, steps, result)


def lockstep(loops: dict) -> None:
    """Run closed-loop generators interleaved: step k of every loop, then step k+1.

    The machine is shared, so its load drifts over minutes; interleaving gives every variant the
    same conditions, which makes the ratios of one run meaningful. The order rotates each step.
    """
    active = list(loops.items())
    k = 0
    while active:
        order = active[k % len(active):] + active[:k % len(active)]
        done = []
        for name, gen in order:
            try:
                next(gen)
            except StopIteration:
                done.append(name)
        active = [(n, g) for n, g in active if n not in done]
        k += 1


def ocp_entry(ocp, variant, loop, build, names, twin) -> dict:
    infos, x, u = loop["infos"], loop["x"], loop["u"]
    ms = loop["times_s"][1:] * 1e3
    entry = {"variant": variant, "steps": len(infos), **_stats(ms),
             **_stats(loop["cpu_s"][1:] * 1e3, "cpu_"),
             "first_step_ms": float(loop["times_s"][0] * 1e3)}
    its = [i["iterations"] for i in infos[1:]]
    source = "solver stats"
    diff = None
    if twin is not None:
        # generated solvers have no stats(): replay the in-memory twin on the recorded inputs
        # of the steps the main solver answered alone (same inputs -> same iterates)
        T = bo.InMemory(ocp, twin[0], **twin[1])
        its, diff = [], 0.0
        for k, i in enumerate(infos[1:], start=1):
            if i["attempts"] != 1:
                continue
            out = T(x[k], i["w0"], i["lam_x0"], i["lam_g0"])
            its.append(T.last_iterations)
            w_mem = np.asarray(out[0]).reshape(-1)
            diff = max(diff, float(np.max(np.abs(w_mem - ctrl_w(loop, k)))))
        source = f"in-memory {twin[0]} replayed on the same inputs"
    elif "rti" in variant:
        its = [1 for i in infos[1:] if i["attempts"] == 1]
        source = "1 by construction (real-time iteration)"
    entry.update({
        "iterations_median": _median_or_none(its), "iterations_source": source,
        "twin_max_abs_diff": diff,
        "fallbacks": int(sum(i["attempts"] > 1 for i in infos[1:])),
        "not_ok_steps": int(sum(not i["ok"] for i in infos)),
        "final_error_m": float(np.hypot(x[-1, 0], x[-1, 1])),
        "final_heading_deg": float(np.degrees(x[-1, 2])),
        "max_bound_violation": float(max(bo.command_violation(ocp, x[k], u[k])
                                         for k in range(len(u)))),
        "max_ocp_violation": float(max(i["max_violation"] for i in infos)),
    })
    if names:
        entry["compiled"] = build.describe(names)
    return entry


def ctrl_w(loop, k) -> np.ndarray:
    return loop["infos"][k]["w_out"]


# --- project NMPC ------------------------------------------------------------------------------
def nmpc_settings(variant: str) -> dict:
    if variant == "ipopt_inmemory":
        # IPOPT every step, allowed to converge (the NMPC's max_iter=10 is tuned for the SQP)
        return {"solver": "ipopt", "cold_start_solver": "", "max_iter": 200}
    # as on the benchmark OCP: sqpmethod + qrqp warm, fatrop for the first step and the rescue
    # (the NMPC's default is fatrop alone; benchmarks/nmpc_inmemory.py compares the two)
    if variant in ("inmemory", "generated_converged"):
        return {"solver": "sqp", "cold_start_solver": "fatrop"}
    if variant == "generated_rti":
        return {"solver": "sqp", "cold_start_solver": "fatrop", "real_time_iterations": 1,
                "accept_violation": 0.05}
    raise ValueError(f"variant={variant!r} is not known; one of {NMPC_VARIANTS}")


def nmpc_controller(variant: str, build: Builder | None):
    """``(controller, codegen.BuildResult list)`` of ``variant`` on the project's NMPC.

    The generated variants go through the registry's factory (``codegen=True``: it builds or
    loads them through :mod:`ocp.nmpc_codegen`, the same cache entries as ``vereniki run`` /
    ``vereniki codegen``) and hand them to the NMPC.
    """
    gen = variant.startswith("generated")
    if gen and build is None:
        raise RuntimeError(f"{variant} needs a C compiler")
    settings = dict(nmpc_settings(variant), codegen=gen)
    if gen:
        settings["compile_flags"] = tuple(build.options.flags)
    ctrl = make_nmpc(Platform(), TASKS["A"].problem(), **settings)
    if gen and not ctrl.codegen_status.startswith("generated"):
        raise RuntimeError(f"{variant}: {ctrl.codegen_status}")
    for solver, fn in list(ctrl.functions.items()):
        ctrl.functions[solver] = _Timed(fn)
    return ctrl, list(ctrl.codegen_builds.values())


class _Timed:
    """A solver Function that accumulates the time of its calls (to split the control step)."""

    def __init__(self, fn):
        self.fn, self.total_s = fn, 0.0

    def __call__(self, *args):
        t0 = time.perf_counter()
        try:
            return self.fn(*args)
        finally:
            self.total_s += time.perf_counter() - t0


class _TimedStep:
    """The controller with its step timed in process CPU time, and the part of the step spent
    inside its (timed) generated solver calls."""

    def __init__(self, ctrl):
        self.ctrl, self.dt = ctrl, ctrl.dt
        self.timed = [f for f in ctrl.functions.values() if isinstance(f, _Timed)]

    def reset(self, t0, measurement) -> None:
        self.ctrl.reset(t0, measurement)

    def step(self, t, m):
        before = sum(f.total_s for f in self.timed)
        c0 = time.process_time()
        u, info = self.ctrl.step(t, m)
        info["step_cpu_s"] = time.process_time() - c0
        info["solver_call_s"] = (sum(f.total_s for f in self.timed) - before if self.timed
                                 else None)
        return u, info


def nmpc_loop(ctrl, t_final: float, result: dict):
    """Generator: the NMPC on Task A, calm water, ideal sensor, one control step per ``next()``.

    :func:`sim.simulate.closed_loop` (the loop of :func:`sim.simulate`, plant RK4 at 0.05 s)
    with the controller's step timed, drained one step at a time so that the variants can run
    interleaved; the metrics are :func:`sim.metrics.compute_metrics` of the run.
    """
    task = TASKS["A"].with_duration(t_final)
    plat = ctrl.platform
    plant = Plant(plat, control_dt=ctrl.dt, plant_dt=0.05)
    n = int(round(t_final / ctrl.dt))
    t = ctrl.dt * np.arange(n + 1)
    X, Xd, U = np.zeros((n + 1, 12)), np.zeros((n + 1, 12)), np.zeros((n + 1, 6))
    infos, states = [], []
    for st in closed_loop(task, _TimedStep(ctrl), plant, CalmWater(), IdealSensor(plat), seed=0):
        infos.append(st.info)
        states.append(np.asarray(st.measurement.x, float))
        X[st.k], U[st.k], Xd[st.k] = st.x, st.u, st.xdot
        yield
    p = ctrl.params
    metrics = compute_metrics(t, X, U, Xd, PowerCurve(), task.eta_target, task.target_radius,
                              task.heading_tolerance, p.J_max, p.phi_rate_max)
    result.update(times_s=np.array([i["solve_time_s"] for i in infos]),
                  cpu_s=np.array([i["step_cpu_s"] for i in infos]), infos=infos,
                  x=np.array(states), u=U, metrics=metrics)


def nmpc_entry(ctrl, variant, loop, builds) -> dict:
    infos = loop["infos"]
    ms = loop["times_s"][1:] * 1e3
    p = ctrl.params
    entry = {"variant": variant, "steps": len(infos), **_stats(ms),
             **_stats(loop["cpu_s"][1:] * 1e3, "cpu_"),
             "first_step_ms": float(loop["times_s"][0] * 1e3),
             "settings": nmpc_settings(variant)}
    its = [i.get("iterations") for i in infos[1:]]
    viol = 0.0
    for x, u in zip(loop["x"], loop["u"], strict=True):
        J, dphi = u[:3], u[3:6] - x[9:12]
        viol = max(viol, np.max(p.J_min - J) / 1e3, np.max(J - p.J_max) / 1e3,
                   np.max(np.abs(dphi)) - p.phi_rate_max * p.tau_phi)
    m = loop["metrics"]
    entry.update({
        "iterations_median": _median_or_none(its),
        "iterations_source": "solver stats" if not builds else
        "none: generated solvers have no stats()",
        "fallbacks": int(sum(len(i.get("attempts", [])) > 1 for i in infos[1:])),
        "not_ok_steps": int(sum(i.get("status") != "ok" for i in infos)),
        "final_error_m": float(m["final_error_m"]),
        "final_heading_deg": float(m["final_heading_deg"]),
        "max_bound_violation": float(max(viol, 0.0)),
        "max_ocp_violation": float(np.nanmax([i.get("max_violation", np.nan) for i in infos])),
        "solver_call_median_ms": _median_or_none(
            [None if i["solver_call_s"] is None else 1e3 * i["solver_call_s"]
             for i in infos[1:]]),
        "fraction_of_period_median": float(np.median(ms) / (ctrl.dt * 1e3)),
        "cpu_fraction_of_period_median": float(np.median(loop["cpu_s"][1:]) / ctrl.dt),
        "fraction_of_period_p90": float(np.percentile(ms, 90) / (ctrl.dt * 1e3)),
        "E_MJ": float(m["E_J"] / 1e6),
    })
    if builds:
        entry["compiled"] = describe_builds(builds)
    return entry


# --- two cores ---------------------------------------------------------------------------------
def _worker_cmd(args, problem, variant, steps, core) -> list[str]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", problem, variant,
           "--steps", str(steps), "--core", str(core), f"--flags={' '.join(args.flags)}"]
    if args.cache_dir:
        cmd += ["--cache-dir", str(args.cache_dir)]
    return cmd


def _run_workers(cmds) -> list[dict]:
    procs = [subprocess.Popen(c, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for c in cmds]
    for p in procs:                       # wait until every worker has built its solvers
        line = p.stdout.readline()
        if line.strip() != "READY":
            raise RuntimeError(f"worker did not start: {line!r}")
    for p in procs:                       # then start them together
        p.stdin.write("go\n")
        p.stdin.flush()
    outs = []
    for p in procs:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"worker failed with exit {p.returncode}")
        outs.append(json.loads(out.strip().splitlines()[-1]))
    return outs


def two_cores(args, problem, variant, steps) -> dict:
    single = _run_workers([_worker_cmd(args, problem, variant, steps, 0)])[0]
    pair = _run_workers([_worker_cmd(args, problem, variant, steps, c) for c in (0, 1)])
    thr = lambda r: r["solves"] / r["solve_s"]  # noqa: E731
    return {
        "steps": steps,
        "single_solves_per_s": thr(single), "single_median_ms": single["median_ms"],
        "parallel_solves_per_s": sum(thr(r) for r in pair),
        "parallel_per_loop_solves_per_s": [thr(r) for r in pair],
        "parallel_median_ms": [r["median_ms"] for r in pair],
        "speedup": sum(thr(r) for r in pair) / thr(single),
        "single_cpu_median_ms": single["cpu_median_ms"],
        "parallel_cpu_median_ms": [r["cpu_median_ms"] for r in pair],
        "note": "solves per second of solver time (steps 2..N), each loop in its own process "
                "pinned to one core; the machine is shared, so the second core may be busy",
    }


def worker(args) -> int:
    problem, variant = args.worker
    if args.core is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {args.core})
        except OSError:
            pass
    build = Builder(codegen.CompileOptions(flags=tuple(args.flags)), args.cache_dir,
                    verbose=False) if variant.startswith("generated") else None
    loop: dict = {}
    if problem == "benchmark_ocp":
        ocp = bo.BenchOCP(Platform())
        ctrl, _, _ = ocp_controller(ocp, variant, build)
        gen = ocp_loop(ocp, ctrl, args.steps, loop)
    else:
        ctrl, _ = nmpc_controller(variant, build)
        gen = nmpc_loop(ctrl, float(args.steps), loop)
    print("READY", flush=True)
    sys.stdin.readline()
    for _ in gen:
        pass
    t, c = loop["times_s"][1:], loop["cpu_s"][1:]
    print(json.dumps({"solves": int(t.size), "solve_s": float(t.sum()),
                      "cpu_s": float(c.sum()), "median_ms": float(np.median(t) * 1e3),
                      "cpu_median_ms": float(np.median(c) * 1e3)}), flush=True)
    return 0


# --- profile -----------------------------------------------------------------------------------
def profile_rti(ocp: bo.BenchOCP, build: Builder, loop: dict) -> dict:
    """Time the pieces of one generated real-time iteration on a recorded mid-run step."""
    parts = ocp.qp_parts()
    k = len(loop["infos"]) // 3
    i = loop["infos"][k]
    x0, w0, lg0 = loop["x"][k], i["w0"], i["lam_g0"]

    def timeit(fn, args, n=200):            # process CPU time: robust to the shared machine
        fn(*args)
        t0 = time.process_time()
        for _ in range(n):
            fn(*args)
        return (time.process_time() - t0) / n * 1e3

    p = np.zeros(0)
    out = {}
    jac = build(parts["jac_fg"])
    hess = build(parts["hess_l"])
    out["nlp_jac_fg_ms"] = timeit(jac, [w0, p])
    out["nlp_hess_l_ms"] = timeit(hess, [w0, p, 1.0, lg0])
    data = parts["qp_data"](x0, w0, lg0)
    qp = build(parts["qp"])
    qp_in = dict(zip(["h", "g", "a", "lba", "uba", "lbx", "ubx"], data, strict=True))
    names = qp.name_in()
    args = [qp_in.get(n, i["lam_x0"] if n == "lam_x0" else lg0 if n == "lam_a0" else
                      np.zeros(qp.sparsity_in(j).shape)) for j, n in enumerate(names)]
    out["qp_qrqp_ms"] = timeit(qp, args)
    full = build(ocp.function("sqp", rti=True))
    out["rti_total_ms"] = timeit(full, [x0, w0, i["lam_x0"], lg0])
    S = ocp.nlpsol("sqp", rti=True)
    lbw, ubw = ocp.bounds(x0)
    S(x0=w0, lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg, lam_x0=i["lam_x0"], lam_g0=lg0)
    st = S.stats()
    out["inmemory_sqpmethod_rti_t_wall_ms"] = {
        k.replace("t_wall_", ""): v * 1e3 for k, v in st.items()
        if k.startswith("t_wall_") and v > 0}
    out["step"] = k
    out["note"] = ("generated pieces timed separately (200 calls each, process CPU time) on one "
                   "recorded step; rti_total_ms is the whole generated_rti Function (sqpmethod "
                   "max_iter=1: nlp_jac_fg twice, at the start and at the new point, nlp_hess_l "
                   "and one QP, plus the status outputs)")
    return out


# --- main --------------------------------------------------------------------------------------
def fmt(v, spec=".2f"):
    return "–" if v is None else format(v, spec)


def markdown(doc: dict) -> str:
    m = doc["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, CasADi {m['casadi']}, "
             f"{m['compiler']}, flags `{' '.join(m['flags'])}`, load average at start "
             f"{m['loadavg_start']}, {m['date']}.", ""]
    for prob in PROBLEMS:
        rows = doc.get(prob)
        if not rows:
            continue
        lines += [f"**{prob}**", "",
                  "| variant | median ms | p90 ms | max ms | CPU median ms | iterations (median) "
                  "| × IPOPT (wall / CPU) | final error m | max bound violation | fallbacks | "
                  "1 core solves/s | 2 cores solves/s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, e in rows.items():
            tc = e.get("two_cores") or {}
            lines.append(
                f"| {name} | {fmt(e['median_ms'])} | {fmt(e['p90_ms'])} | {fmt(e['max_ms'])} | "
                f"{fmt(e.get('cpu_median_ms'))} | {fmt(e['iterations_median'], 'g')} | "
                f"{fmt(e.get('ratio_to_ipopt'), '.1f')} / "
                f"{fmt(e.get('ratio_to_ipopt_cpu'), '.1f')} | "
                f"{fmt(e['final_error_m'], '.3g')} | {fmt(e['max_bound_violation'], '.1e')} | "
                f"{e['fallbacks']} | {fmt(tc.get('single_solves_per_s'), '.0f')} | "
                f"{fmt(tc.get('parallel_solves_per_s'), '.0f')} |")
        lines.append("")
    comp = {}
    for prob in PROBLEMS:
        for v, e in (doc.get(prob) or {}).items():
            for n, c in e.get("compiled", {}).items():
                comp.setdefault(c["key"], (prob, v, n, c))
    if comp:
        lines += ["**compiled solvers** (compile time of the build that made the cache entry)",
                  "", "| problem | first used by | Function | key | C kB | .so kB | compile s |",
                  "|---|---|---|---|---|---|---|"]
        for prob, v, n, c in comp.values():
            lines.append(f"| {prob} | {v} | {n} | {c['key']} | {c['c_size_bytes'] / 1e3:.0f} | "
                         f"{c['so_size_bytes'] / 1e3:.0f} | {c['compile_time_s']:.1f} |")
        lines.append("")
    if doc.get("profile"):
        pr = doc["profile"]
        lines += ["**profile of one generated RTI step (benchmark OCP, CPU time)**: "
                  f"nlp_jac_fg {pr['nlp_jac_fg_ms']:.2f} ms, nlp_hess_l "
                  f"{pr['nlp_hess_l_ms']:.2f} ms, QP (qrqp) {pr['qp_qrqp_ms']:.2f} ms, "
                  f"whole RTI Function {pr['rti_total_ms']:.2f} ms.", ""]
    if doc.get("targets"):
        lines += ["**targets**: " + "; ".join(f"{k}: {v}" for k, v in doc["targets"].items()),
                  ""]
    return "\n".join(lines)


def targets(doc) -> dict:
    """The issue's targets against this run (wall-time figures; CPU-time in brackets)."""
    out = {}
    ocp = doc.get("benchmark_ocp") or {}
    for v, need in TARGETS.items():
        e = ocp.get(v) or {}
        r, rc = e.get("ratio_to_ipopt"), e.get("ratio_to_ipopt_cpu")
        if r is not None:
            out[f"benchmark_ocp {v} >= {need:g}x IPOPT"] = (
                f"{r:.1f}x ({'met' if r >= need else 'missed'}; CPU time {fmt(rc, '.1f')}x)")
    nm = doc.get("project_nmpc") or {}
    for v in ("generated_converged", "generated_rti"):
        e = nm.get(v) or {}
        f, fc = e.get("fraction_of_period_median"), e.get("cpu_fraction_of_period_median")
        if f is not None:
            out[f"project_nmpc {v} < 2 % of the period (median step)"] = (
                f"{100 * f:.2f} % ({'met' if f < 0.02 else 'missed'}; CPU time "
                f"{fmt(None if fc is None else 100 * fc)} %)")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="20 steps, no two-core runs, no profile (for tests and notebooks)")
    ap.add_argument("--steps", type=int, default=None,
                    help="closed-loop steps (1 s each); default 150, 20 with --quick")
    ap.add_argument("--problems", default=",".join(PROBLEMS))
    ap.add_argument("--variants", default=None, help="comma-separated subset")
    ap.add_argument("--no-two-cores", action="store_true")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--flags", type=shlex.split, default=list(codegen.DEFAULT_FLAGS),
                    help='compiler flags, one string (default "-O2")')
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    ap.add_argument("--worker", nargs=2, metavar=("PROBLEM", "VARIANT"), help=argparse.SUPPRESS)
    ap.add_argument("--core", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        args.steps = args.steps or 150
        return worker(args)
    steps = args.steps or (20 if args.quick else 150)
    two = not (args.quick or args.no_two_cores)
    options = codegen.CompileOptions(flags=tuple(args.flags))
    have_cc = codegen.have_compiler(options)
    if not have_cc:
        print("no working C compiler: generated variants are skipped", flush=True)
    build = Builder(options, args.cache_dir) if have_cc else None
    doc = {"machine": machine_info(options), "steps": steps,
           "timing": "solver time per closed-loop step, steps 2..N (first step separately)"}
    problems = [p for p in args.problems.split(",") if p]
    for prob in problems:
        if prob not in PROBLEMS:
            raise SystemExit(f"--problems: {prob!r} is not one of {PROBLEMS}")
    wanted = args.variants.split(",") if args.variants else None

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    def save() -> None:                   # after every phase: a crash later loses nothing
        doc["machine"]["loadavg_end"] = loadavg()
        doc["targets"] = targets(doc)
        (out / "solver_bench.json").write_text(json.dumps(doc, indent=2))
        (out / "solver_bench.md").write_text(markdown(doc) + "\n")

    if "benchmark_ocp" in problems:
        print(f"benchmark OCP, {steps} steps, variants in lockstep", flush=True)
        ocp = bo.BenchOCP(Platform())
        variants = [v for v in OCP_VARIANTS if not (wanted and v not in wanted)
                    and not (v.startswith("generated") and not have_cc)]
        ctrls, loops, gens = {}, {}, {}
        for v in variants:
            ctrls[v] = ocp_controller(ocp, v, build)
            loops[v] = {}
            gens[v] = ocp_loop(ocp, ctrls[v][0], steps, loops[v])
        lockstep(gens)
        rows = {}
        for v in variants:
            _, names, twin = ctrls[v]
            rows[v] = ocp_entry(ocp, v, loops[v], build, names, twin)
            _print_row(v, rows[v])
        if args.profile and "generated_rti" in loops:
            doc["profile"] = profile_rti(ocp, build, loops["generated_rti"])
        doc["benchmark_ocp"] = rows
        del loops, gens
        save()

    if "project_nmpc" in problems:
        print(f"project NMPC (Task A, calm, ideal sensor), {steps} s, variants in lockstep",
              flush=True)
        variants = [v for v in NMPC_VARIANTS if not (wanted and v not in wanted)
                    and not (v.startswith("generated") and not have_cc)]
        ctrls, loops, gens = {}, {}, {}
        for v in variants:
            ctrls[v] = nmpc_controller(v, build)
            loops[v] = {}
            gens[v] = nmpc_loop(ctrls[v][0], float(steps), loops[v])
        lockstep(gens)
        rows = {}
        for v in variants:
            ctrl, builds = ctrls[v]
            rows[v] = nmpc_entry(ctrl, v, loops[v], builds)
            _print_row(v, rows[v])
        doc["project_nmpc"] = rows
        del loops, gens
        save()

    for prob in problems:
        rows = doc.get(prob, {})
        ipr = rows.get("ipopt_inmemory") or {}
        ip, ipc = ipr.get("median_ms"), ipr.get("cpu_median_ms")
        for e in rows.values():
            e["ratio_to_ipopt"] = ip / e["median_ms"] if ip and e["median_ms"] else None
            e["ratio_to_ipopt_cpu"] = (ipc / e["cpu_median_ms"] if ipc and e["cpu_median_ms"]
                                       else None)
    save()
    if two:
        for prob in problems:
            for v, e in doc.get(prob, {}).items():
                print(f"two cores: {prob} {v} ...", flush=True)
                try:
                    e["two_cores"] = two_cores(args, prob, v, steps)
                except (RuntimeError, OSError, ValueError) as exc:
                    e["two_cores"] = {"error": str(exc).splitlines()[0]}
                save()
    save()
    md = markdown(doc)
    print(md)
    print(f"written {out / 'solver_bench.json'} and {out / 'solver_bench.md'}")
    return 0


def _print_row(v, e) -> None:
    print(f"  {v:<20} median {fmt(e['median_ms']):>8} ms  p90 {fmt(e['p90_ms']):>8}  "
          f"max {fmt(e['max_ms']):>8}  first {e['first_step_ms']:8.1f}  it "
          f"{fmt(e['iterations_median'], 'g')}  fallbacks {e['fallbacks']}  "
          f"err {e['final_error_m']:.3g} m  viol {e['max_bound_violation']:.1e}", flush=True)


if __name__ == "__main__":
    raise SystemExit(main())
