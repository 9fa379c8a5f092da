"""In-memory solver comparison of the NMPC in closed loop (Task A, calm water, true state).

For each variant: per-step controller time (median / p90 / max, the whole step: EKF, target,
solve, fallbacks), solver iterations of the step's accepted solve (median / max), how many steps
needed the cold-start solver, failures, and E, G, PI, final error. The generated-C comparison is
``benchmarks/solver_bench.py``; this script measures the in-memory solvers only.
Not a test: it asserts nothing.

    python benchmarks/nmpc_inmemory.py [--t-final 600] [--variants sqp,fatrop,ipopt,rti]
        [--out benchmarks/results]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import Platform  # noqa: E402
from ocp.nmpc import make_nmpc  # noqa: E402
from sim import TASKS, simulate  # noqa: E402
from sim.io import machine_info  # noqa: E402

VARIANTS = {
    # sqpmethod + qrqp (exact Hessian) warm-started, fatrop for the first step and as rescue
    "sqp": {"mode": "converged", "solver": "sqp", "cold_start_solver": "fatrop"},
    # fatrop every step (primal warm start; it ignores multipliers): the converged mode's default
    "fatrop": {"mode": "converged"},
    # IPOPT every step, what a typical user would run
    "ipopt": {"mode": "converged", "solver": "ipopt", "cold_start_solver": ""},
    # the real-time iteration (SQP steps on hpipm's structured QP; in memory its QP is qrqp,
    # ocp/nmpc/rti.py says why), fatrop first step and rescue
    "rti": {"mode": "rti"},
    # sqpmethod with the Gauss-Newton Hessian (convex QPs), fatrop rescue
    "sqp_gn": {"mode": "converged", "solver": "sqp", "cold_start_solver": "fatrop",
               "hessian": "gauss-newton"},
}


def run(name: str, settings: dict, task: str, t_final: float) -> dict:
    plat = Platform()
    ctrl = make_nmpc(plat, TASKS[task].problem(), **settings)
    infos = []
    step = ctrl.step

    def recording_step(t, m):
        u, info = step(t, m)
        infos.append(info)
        return u, info

    ctrl.step = recording_step
    wall = time.perf_counter()
    res = simulate(task, ctrl, t_final=t_final)
    wall = time.perf_counter() - wall
    st = np.array([i["solve_time_s"] for i in infos]) * 1e3
    its = np.array([i["iterations"] for i in infos[1:] if i["iterations"] is not None])
    rescued = sum(len(i["attempts"]) > 1 for i in infos[1:])
    m = res.metrics
    return {
        "variant": name, "settings": settings, "steps": len(infos),
        "first_step_ms": float(st[0]),
        "median_ms": float(np.median(st[1:])), "p90_ms": float(np.percentile(st[1:], 90)),
        "max_ms": float(st[1:].max()),
        "iterations_median": float(np.median(its)) if its.size else None,
        "iterations_max": int(its.max()) if its.size else None,
        "cold_solver_steps": int(rescued), "failures": int(m["controller_failures"]),
        "E_MJ": m["E_J"] / 1e6, "G": m["G"], "PI": m["PI"],
        "final_error_m": m["final_error_m"], "final_heading_deg": m["final_heading_deg"],
        "wall_s": wall,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="A")
    ap.add_argument("--t-final", type=float, default=600.0)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--out", default="benchmarks/results")
    args = ap.parse_args(argv)
    rows = []
    for name in args.variants.split(","):
        rows.append(run(name, VARIANTS[name], args.task, args.t_final))
        r = rows[-1]
        print(f"{name:<8} median {r['median_ms']:7.1f} ms  p90 {r['p90_ms']:7.1f}  "
              f"max {r['max_ms']:8.1f}  first {r['first_step_ms']:7.1f}  "
              f"it med {r['iterations_median']}  max {r['iterations_max']}  "
              f"cold-solver steps {r['cold_solver_steps']}  fails {r['failures']}  "
              f"E {r['E_MJ']:.2f} MJ  G {r['G']:.1f}  PI {r['PI']:.4g}  "
              f"err {r['final_error_m']:.3g} m", flush=True)
    machine = machine_info()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"machine": machine, "task": args.task, "t_final_s": args.t_final,
           "note": "in-memory CasADi solvers; controller time per 1 s step", "variants": rows}
    (out / "nmpc_inmemory.json").write_text(json.dumps(doc, indent=2))
    lines = ["| variant | median ms | p90 ms | max ms | iterations median / max | "
             "cold-solver steps | E MJ | G | PI |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['variant']} | {r['median_ms']:.1f} | {r['p90_ms']:.1f} | "
                     f"{r['max_ms']:.0f} | {r['iterations_median']} / {r['iterations_max']} | "
                     f"{r['cold_solver_steps']} | {r['E_MJ']:.2f} | {r['G']:.1f} | "
                     f"{r['PI']:.4g} |")
    (out / "nmpc_inmemory.md").write_text("\n".join(lines) + "\n")
    print(f"written {out / 'nmpc_inmemory.json'} and .md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
