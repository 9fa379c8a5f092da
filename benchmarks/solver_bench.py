"""Generated C solvers against in-memory CasADi solvers (IPOPT and the structure-suited ones),
on the fixed benchmark OCP and on the project's NMPC, in closed loop, on this machine.

Not a test: it prints and saves tables and asserts nothing about time.

Problems
--------
``benchmark_ocp``: the fixed problem (:mod:`bench_ocp`): 40 x 1 s, RK4, 150
closed-loop steps of 1 s from x = y = -20 m, psi = -20 deg on the model's plant (RK4 at 0.1 s),
calm water, warm-started from the shifted solution (primal and multipliers).
``project_nmpc``: the project's NMPC (:mod:`ocp.nmpc`) on Task A, calm water, ideal sensor,
150 s; the time is the whole control step (EKF, target, solve, checks); for the generated
variants ``solver_call_median_ms`` is the part spent inside the generated solver calls.
``project_nmpc_sea``: the project's NMPC as above in the realistic sea
(:class:`sim.environment.SeaEnvironment`, seed 0).

Variants (one entry each, same names under every problem)
---------------------------------------------------------
``ipopt_inmemory``   IPOPT in memory (defaults: exact Hessian, MUMPS, tol 1e-8) every step —
                     what a typical do-mpc user runs.
``inmemory``         the structure-suited CasADi solver in memory: sqpmethod + qrqp with the
                     exact Hessian, converged (tol 1e-8), warm-started; fatrop for the first step
                     and as fallback.
``generated_converged``  the same solvers generated to C, compiled, loaded by casadi.external.
``generated_rti``    (benchmark OCP; on the NMPC the real-time iteration is one scheme, its
                     ``mode="rti"``: ``generated_rti_hpipm``) a generated real-time
                     iteration: sqpmethod with ``max_iter=1`` and no line
                     search, i.e. one full SQP step per control step (exact Hessian, qrqp), after
                     a converged fatrop first step; a step whose result violates the constraints
                     by more than 1e-2 falls back to the converged SQP (counted in
                     ``fallbacks``).
Extras on the benchmark OCP: ``inmemory_rti`` (the same RTI in memory),
``generated_rti_onejac`` (the same step written as one Function, :meth:`BenchOCP.rti_function`:
identical iterates without sqpmethod's second Jacobian evaluation at the new point — it buys
nothing measurable), ``generated_rti_hpipm_robust`` (the hpipm RTI in hpipm's robust mode,
square-root Riccati, CasADi's own options only) and ``generated_fatrop`` (generated fatrop
every step, the robust interior point).

The structured QP, under both problems: ``generated_rti_hpipm`` the one-Jacobian
real-time iteration whose QP hpipm solves on the OCP's stage structure (``speed_abs``,
``comp_dual_sol_eq=1``, ``inf=1e4``, the classical Riccati ``square_root_alg=0`` set in the
generated C by the codegen fix-up); on the NMPC its ``mode="rti"``. ``generated_converged_hpipm``
the converged sqpmethod with hpipm as its QP solver (same hpipm settings). Both have fatrop for
the first step and the converged SQP (qrqp; on the NMPC fatrop) as rescue. A generated hpipm
that does not solve its QP raises; the step then falls back (counted in ``fallbacks``).
``generated_rti_hpipm_host``: ``generated_rti_hpipm`` linked to BLASFEO/HPIPM built for this
CPU (``benchmarks/host_blas.py``; skipped without such a build).
``generated_rti_hpipm_jets`` and ``generated_rti_hpipm_jets_host``: the same two with the
QP's Hessian keeping the dynamics' curvature in the jets' variables alone
(:data:`bench_ocp.JET_CURVATURE`, ``BenchOCP.rti_function(hessian="jets")``).

Peers (``--peers acados``, benchmark OCP; :mod:`peers.bench`): ``acados_sqp_rti_exact`` and
``acados_sqp_rti_gn``, acados SQP-RTI with HPIPM, exact Hessian and Gauss-Newton, in their own
process and environment, in the same lockstep; ``acados_checks`` holds the check of their
dynamics, costs and bounds against ours and the equivalence check of the first control.

Per variant: ``median_ms``, ``p90_ms``, ``max_ms`` of the solver time per step over steps
2..N (the cold first step is ``first_step_ms``), ``iterations_median`` (generated solvers have no
``stats()``: for the converged ones the in-memory twin is replayed on the recorded inputs, which
also checks that both agree, ``twin_max_abs_diff``; an RTI is 1 by construction),
``final_error_m``, ``max_bound_violation`` (of the applied commands: thrust [kN], angle step
[rad]), ``ratio_to_ipopt`` (IPOPT median / this median, same run), the compile time and library
size of what it loads, and ``two_cores`` (one closed loop alone on core 0 vs two at once, one
per core, in separate processes: solver throughput in solves per second of solver time).
Distributions: ``p99_ms``; ``step_median_ms``, ``step_p99_ms``, ``step_max_ms`` the whole step
as a Python user calls it (data in, solve, data out; benchmark OCP); ``ratio_to_acados``,
``step_ratio_to_acados``, ``p99_ratio_to_acados`` (acados SQP-RTI exact's figure / this one's).

Usage::

    python benchmarks/solver_bench.py                 # everything (compiles once, then cached)
    python benchmarks/solver_bench.py --quick         # 20 steps, no two-core runs, no profile
    python benchmarks/solver_bench.py --problems benchmark_ocp --variants generated_rti
    python benchmarks/solver_bench.py --profile       # also time jac / hess / QP separately
    python benchmarks/solver_bench.py --flags "-O3 -march=native"
    python benchmarks/solver_bench.py --problems benchmark_ocp --peers acados

The cache is codegen's (``$VERENIKI_CACHE_DIR`` or ``--cache-dir``). Results:
``benchmarks/results/solver_bench.json`` and ``.md`` (git-ignored).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

import bench_ocp as bo  # noqa: E402
from peers import bench as peer_bench  # noqa: E402
from solver_bench_report import (  # noqa: E402
    PROBLEMS,
    _print_row,
    describe_builds,
    markdown,
    nmpc_entry,
    ocp_entry,
    targets,
)

import codegen  # noqa: E402
from codegen import hostblas  # noqa: E402
from model import Platform, PowerCurve  # noqa: E402
from ocp.nmpc import make_nmpc  # noqa: E402
from sim import TASKS  # noqa: E402
from sim.environment import CalmWater, make_environment  # noqa: E402
from sim.io import loadavg  # noqa: E402
from sim.io import machine_info as _machine  # noqa: E402
from sim.metrics import compute_metrics  # noqa: E402
from sim.plant import Plant  # noqa: E402
from sim.sensors import IdealSensor  # noqa: E402
from sim.simulate import closed_loop  # noqa: E402

REQUIRED = ("ipopt_inmemory", "inmemory", "generated_converged", "generated_rti")
HPIPM = ("generated_rti_hpipm", "generated_converged_hpipm")
#: the hpipm RTI with the Hessian's dynamics curvature in the jets' variables alone
JETS = ("generated_rti_hpipm_jets", "generated_rti_hpipm_jets_host")
OCP_VARIANTS = REQUIRED + HPIPM + ("generated_rti_hpipm_host", *JETS, "inmemory_rti",
                                   "generated_rti_onejac", "generated_rti_hpipm_robust",
                                   "generated_fatrop")
#: the name of a build linked to the host's BLASFEO/HPIPM (codegen.hostblas)
HOST_SUFFIX = "@host"
#: on the NMPC the real-time iteration is one scheme, its mode="rti" (generated_rti_hpipm)
NMPC_VARIANTS = ("ipopt_inmemory", "inmemory", "generated_converged") + HPIPM
#: hpipm's classical Riccati recursion, set in the generated C (codegen.fixups): the exact,
#: indefinite Hessian needs it in the speed modes
SQRT0 = {"square_root_alg": 0}
# --- helpers -----------------------------------------------------------------------------------
def machine_info(options: codegen.CompileOptions) -> dict:
    """:func:`sim.io.machine_info` plus the compiler and flags the generated variants use."""
    try:
        cc = codegen.compiler_info(options)
        compiler = f"{cc.path}: {cc.version.splitlines()[0]}"
    except RuntimeError as exc:
        compiler = f"unavailable ({exc})"
    info = _machine()
    date = info.pop("date")
    simd = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512bw", "avx512vl")
    host = hostblas.find()
    info.update(compiler=compiler, flags=list(options.flags),
                link_flags=list(options.extra_link_flags),
                simd_flags=[f for f in simd if f in hostblas.cpu_flags()],
                host_blas=(json.loads((host / "manifest.json").read_text()) if host else None),
                date=date)
    return info


class Builder:
    """``codegen.build`` with one compile options / cache, remembering what it built."""

    def __init__(self, options: codegen.CompileOptions, cache_dir, verbose=True):
        self.options, self.cache_dir, self.verbose = options, cache_dir, verbose
        self.built: dict = {}

    def __call__(self, fn: ca.Function, hpipm_arg=(), host_blas="") -> ca.Function:
        name = fn.name() + (HOST_SUFFIX if host_blas else "")
        if name not in self.built:
            if self.verbose:
                print(f"  building {name} ...", flush=True)
            opts = dataclasses.replace(self.options, hpipm_arg=hpipm_arg, host_blas=host_blas)
            res = codegen.build(fn, options=opts, cache_dir=self.cache_dir)
            if self.verbose:
                print("  " + codegen.describe(res), flush=True)
            self.built[name] = res
        return self.built[name].function

    def describe(self, names) -> dict:
        return describe_builds([self.built[n] for n in names])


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
    if variant in ("generated_rti_hpipm", "generated_rti_hpipm_robust"):
        robust = variant.endswith("robust")
        rti = ocp.rti_function("hpipm", mode="robust" if robust else "speed_abs")
        return (C(ocp, build(rti, () if robust else SQRT0), cold=build(fat),
                  rescue=[build(sqp)], accept="rti"), [rti.name(), sqp.name(), fat.name()],
                None)
    if variant in ("generated_rti_hpipm_host", *JETS):   # host: on the host-built libraries
        host = None
        if variant.endswith("_host"):
            host = hostblas.find(cache_dir=build.cache_dir)
            if host is None:
                raise RuntimeError(f"{variant}: no host build of BLASFEO/HPIPM for this CPU "
                                   "(benchmarks/host_blas.py makes one)")
        hessian = "jets" if variant in JETS else "exact"
        rti = ocp.rti_function("hpipm", hessian=hessian, mode="speed_abs")
        rti_name = rti.name() + (HOST_SUFFIX if host else "")
        return (C(ocp, build(rti, SQRT0, str(host) if host else ""), cold=build(fat),
                  rescue=[build(sqp)], accept="rti"), [rti_name, sqp.name(), fat.name()], None)
    if variant == "generated_converged_hpipm":
        shp = ocp.function("sqp", qp="hpipm")
        return C(ocp, build(shp, SQRT0), cold=build(fat)), [shp.name(), fat.name()], None
    if variant == "generated_fatrop":
        return C(ocp, build(fat)), [fat.name()], ("fatrop", {})
    raise ValueError(f"variant={variant!r} is not known; one of {OCP_VARIANTS}")


def ocp_loop(ocp, ctrl, steps, result: dict):
    """Generator: the closed loop of ``ctrl`` on the benchmark OCP, one step per ``next()``."""
    ctrl.reset()
    return bo.closed_loop_steps(ocp, peer_bench.timed(ctrl.step), steps, result)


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


# --- project NMPC ------------------------------------------------------------------------------
def nmpc_settings(variant: str) -> dict:
    if variant == "ipopt_inmemory":
        # IPOPT every step, allowed to converge (the NMPC's max_iter=10 is tuned for the SQP)
        return {"mode": "converged", "solver": "ipopt", "cold_start_solver": "", "max_iter": 200}
    # as on the benchmark OCP: sqpmethod + qrqp warm, fatrop for the first step and the rescue
    # (the converged mode's default is fatrop alone; benchmarks/nmpc_inmemory.py compares them)
    if variant in ("inmemory", "generated_converged"):
        return {"mode": "converged", "solver": "sqp", "cold_start_solver": "fatrop"}
    if variant == "generated_rti_hpipm":          # the NMPC's real-time mode, its one scheme
        return {"mode": "rti"}
    if variant == "generated_converged_hpipm":
        return {"mode": "converged", "solver": "sqp", "cold_start_solver": "fatrop",
                "qp_solver": "hpipm"}
    raise ValueError(f"variant={variant!r} is not known; one of {NMPC_VARIANTS}")


def nmpc_controller(variant: str, build: Builder | None):
    """``(controller, codegen.BuildResult list)`` of ``variant`` on the project's NMPC.

    The generated variants go through the registry's factory (``codegen=True``: it builds or
    loads them through :mod:`ocp.nmpc.codegen`, the same cache entries as ``vereniki run`` /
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

    def prepare(self) -> None:
        """The real-time NMPC's preparation phase (the closed loop calls it after each step;
        its time is in the next step's ``solve_time_s``, ``prepare_time_s``)."""
        prepare = getattr(self.ctrl, "prepare", None)
        if callable(prepare):
            prepare()

    def step(self, t, m):
        before = sum(f.total_s for f in self.timed)
        c0 = time.process_time()
        u, info = self.ctrl.step(t, m)
        info["step_cpu_s"] = time.process_time() - c0
        info["solver_call_s"] = (sum(f.total_s for f in self.timed) - before if self.timed
                                 else None)
        return u, info


def nmpc_loop(ctrl, t_final: float, result: dict, environment: str = "calm"):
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
    env = CalmWater() if environment == "calm" else make_environment(environment, task)
    for st in closed_loop(task, _TimedStep(ctrl), plant, env, IdealSensor(plat), seed=0):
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
        gen = nmpc_loop(ctrl, float(args.steps), loop, "sea" if problem.endswith("_sea") else "calm")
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
    # the structured QP on the same data, and the one-Jacobian hpipm RTI Function
    hqp = build(ocp.qp_parts("hpipm", mode="speed_abs")["qp"], SQRT0)
    try:
        out["qp_hpipm_ms"] = timeit(hqp, args)
    except RuntimeError as exc:
        out["qp_hpipm_ms"] = f"failed: {str(exc).splitlines()[0]}"
    hrti = build(ocp.rti_function("hpipm", mode="speed_abs"), SQRT0)
    try:
        out["rti_hpipm_total_ms"] = timeit(hrti, [x0, w0, i["lam_x0"], lg0])
    except RuntimeError as exc:
        out["rti_hpipm_total_ms"] = f"failed: {str(exc).splitlines()[0]}"
    host = hostblas.find(cache_dir=build.cache_dir)
    if host is not None:                 # the same two on the host-built BLASFEO/HPIPM
        out["host_blas_target"] = host.name.split("-")[0]
        out["qp_hpipm_host_ms"] = timeit(build(ocp.qp_parts("hpipm", mode="speed_abs")["qp"],
                                               SQRT0, str(host)), args)
        out["rti_hpipm_host_total_ms"] = timeit(
            build(ocp.rti_function("hpipm", mode="speed_abs"), SQRT0, str(host)),
            [x0, w0, i["lam_x0"], lg0])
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


def other_problems(old: dict, problems: list) -> list:
    """The problems a saved results file ``old`` has sections of that a run of ``problems``
    does not run."""
    return [p for p in PROBLEMS if p not in problems and p in old]


def kept_sections(old: dict, problems: list, steps: int) -> dict:
    """The sections of a saved results file that a run of ``problems`` keeps (``--keep``): those
    of the other problems (:func:`other_problems`), where the file ran as many steps (the
    benchmark OCP's with its acados checks and profile), and ``kept``: which, and when they
    were measured."""
    if old.get("steps") != steps:
        return {}
    others = other_problems(old, problems)
    sections = {p: old[p] for p in others}
    if "benchmark_ocp" in others:
        sections.update({k: old[k] for k in ("acados_checks", "profile") if k in old})
    if others:
        sections["kept"] = {"problems": others, "from": old.get("machine", {}).get("date")}
    return sections


# --- main --------------------------------------------------------------------------------------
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
    ap.add_argument("--peers", default="",
                    help="peer solvers beside ours on the benchmark OCP: 'acados' (its own "
                         "environment under the cache, made on first use)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    ap.add_argument("--keep", action="store_true",
                    help="keep the saved file's sections of the problems not run now (same "
                         "steps; its acados checks and profile with the benchmark OCP's), e.g. "
                         "the benchmark OCP's and acados' after a change of the project NMPC")
    ap.add_argument("--worker", nargs=2, metavar=("PROBLEM", "VARIANT"), help=argparse.SUPPRESS)
    ap.add_argument("--core", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        args.steps = args.steps or 150
        return worker(args)
    steps = args.steps or (20 if args.quick else 150)
    two = not (args.quick or args.no_two_cores)
    problems = [p for p in args.problems.split(",") if p]
    for prob in problems:
        if prob not in PROBLEMS:
            raise SystemExit(f"--problems: {prob!r} is not one of {PROBLEMS}")
    out = Path(args.out)
    saved = out / "solver_bench.json"
    kept = {}
    if args.keep and saved.is_file():
        old = json.loads(saved.read_text())
        others = other_problems(old, problems)
        kept = kept_sections(old, problems, steps)
        if others and not kept:        # the file would lose them: refused before any run
            print(f"solver_bench: --keep: {saved} has {', '.join(others)} of {old.get('steps')} "
                  f"steps and this run {steps}; run {old.get('steps')} steps, or without --keep")
            return 2
    options = codegen.CompileOptions(flags=tuple(args.flags))
    have_cc = codegen.have_compiler(options)
    if not have_cc:
        print("no working C compiler: generated variants are skipped", flush=True)
    build = Builder(options, args.cache_dir) if have_cc else None
    doc = {"machine": machine_info(options), "steps": steps,
           "timing": "solver time per closed-loop step, steps 2..N (first step separately)",
           **kept}
    wanted = args.variants.split(",") if args.variants else None
    out.mkdir(parents=True, exist_ok=True)

    def save() -> None:                   # after every phase: a crash later loses nothing
        doc["machine"]["loadavg_end"] = loadavg()
        doc["targets"] = targets(doc)
        saved.write_text(json.dumps(doc, indent=2))
        (out / "solver_bench.md").write_text(markdown(doc) + "\n")

    if "benchmark_ocp" in problems:
        print(f"benchmark OCP, {steps} steps, variants in lockstep", flush=True)
        ocp = bo.BenchOCP(Platform())
        variants = [v for v in OCP_VARIANTS if not (wanted and v not in wanted)
                    and not (v.startswith("generated") and not have_cc)]
        ctrls, loops, gens = {}, {}, {}
        peers = peer_bench.start(args.cache_dir) if "acados" in args.peers.split(",") else {}
        for v in variants + list(peers):
            try:
                ctrls[v] = (ocp_controller(ocp, v, build) if v not in peers else
                            (peer_bench.client.PeerController(peers[v]), [], None))
            except RuntimeError as exc:        # e.g. no host build: say so, run the others
                print(f"  {v}: skipped: {exc}", flush=True)
                continue
            loops[v] = {}
            gens[v] = ocp_loop(ocp, ctrls[v][0], steps, loops[v])
        lockstep(gens)
        rows = {}
        for v in ctrls:
            _, names, twin = ctrls[v]
            rows[v] = ocp_entry(ocp, v, loops[v], build, names, twin)
            rows[v].update(peer_bench.extras(loops[v]))
            _print_row(v, rows[v])
        peer_bench.ratios(rows)
        if peers:
            doc["acados_checks"] = peer_bench.checks(peers, ocp, loops)
            print(f"acados checks: {doc['acados_checks']}", flush=True)
            peer_bench.close(peers)
        if args.profile and "generated_rti" in loops:
            doc["profile"] = profile_rti(ocp, build, loops["generated_rti"])
        doc["benchmark_ocp"] = rows
        del loops, gens
        save()

    for prob in [p for p in problems if p.startswith("project_nmpc")]:
        env = "sea" if prob.endswith("_sea") else "calm"
        print(f"project NMPC (Task A, {env}, ideal sensor), {steps} s, variants in lockstep",
              flush=True)
        variants = [v for v in NMPC_VARIANTS if not (wanted and v not in wanted)
                    and not (v.startswith("generated") and not have_cc)]
        ctrls, loops, gens = {}, {}, {}
        for v in variants:
            ctrls[v] = nmpc_controller(v, build)
            loops[v] = {}
            gens[v] = nmpc_loop(ctrls[v][0], float(steps), loops[v], env)
        lockstep(gens)
        rows = {}
        for v in variants:
            ctrl, builds = ctrls[v]
            rows[v] = nmpc_entry(ctrl, v, loops[v], builds, nmpc_settings(v))
            rows[v].update(peer_bench.extras(loops[v]))
            _print_row(v, rows[v])
        doc[prob] = rows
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
    if peer_bench.phases(doc):
        md += "\n" + peer_bench.phases(doc) + "\n"
        (out / "solver_bench.md").write_text(md + "\n")
    print(md)
    print(f"written {out / 'solver_bench.json'} and {out / 'solver_bench.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
