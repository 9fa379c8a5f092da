"""Compile time, C size and solve time of generated NLP solvers, per formulation and flag set.

Reproduces the numbers quoted in ``codegen/__init__.py``: a multiple-shooting NLP (N intervals,
6 states with a heading rotation and quadratic drag, 3 inputs, RK4 with 4 sub-steps per
interval, sqpmethod + qrqp) written either in MX calling an SX stage Function per interval
("mx") or entirely in SX ("sx"), compiled with several flag sets. This is a timing script, not a
test: it prints a table and saves it to ``benchmarks/results/codegen_flags.csv``; it asserts
nothing about time (only that generated and in-memory solutions agree).

Usage::

    python benchmarks/codegen_flags.py                    # mx only, -O1 -O2 -O3
    python benchmarks/codegen_flags.py --forms mx,sx --flags="-O2,-O2 -march=native"
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

import codegen  # noqa: E402

NX, NU, DT, SUBSTEPS = 6, 3, 0.5, 4


def ode(x, u):
    psi, nu = x[2], x[3:6]
    c, s = ca.cos(psi), ca.sin(psi)
    eta_dot = ca.vertcat(c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2])
    drag = ca.vertcat(*(k * nu[i] * ca.fabs(nu[i]) for i, k in enumerate((0.1, 0.2, 0.3))))
    return ca.vertcat(eta_dot, u - drag - 0.05 * nu)


def rk4(x, u):
    h = DT / SUBSTEPS
    for _ in range(SUBSTEPS):
        k1 = ode(x, u)
        k2 = ode(x + h / 2 * k1, u)
        k3 = ode(x + h / 2 * k2, u)
        k4 = ode(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def make_solver(form: str, N: int) -> ca.Function:
    xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    F = ca.Function("F", [xs, us], [rk4(xs, us)])
    L = ca.Function("L", [xs, us], [ca.sumsqr(xs) + 0.1 * ca.sumsqr(us)])
    S = ca.SX if form == "sx" else ca.MX
    X, U, P = S.sym("X", NX, N + 1), S.sym("U", NU, N), S.sym("p", NX)
    g, J = [X[:, 0] - P], 0
    for k in range(N):
        if form == "sx":  # everything inlined into one SX graph
            g.append(X[:, k + 1] - rk4(X[:, k], U[:, k]))
            J += ca.sumsqr(X[:, k]) + 0.1 * ca.sumsqr(U[:, k])
        else:  # MX graph calling the SX stage Functions
            g.append(X[:, k + 1] - F(X[:, k], U[:, k]))
            J += L(X[:, k], U[:, k])
    J += 10 * ca.sumsqr(X[:, N])
    nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U)), "p": P, "f": J, "g": ca.vertcat(*g)}
    opts = {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        "print_iteration": False, "print_header": False, "print_status": False,
        "print_time": False, "max_iter": 30,
    }
    return ca.nlpsol(f"bench_{form}", "sqpmethod", nlp, opts)


def time_solve(fn: ca.Function, args: dict, repeats: int) -> tuple[float, dict]:
    out = fn(**args)  # warm-up
    t0 = time.perf_counter()
    for _ in range(repeats):
        out = fn(**args)
    return (time.perf_counter() - t0) / repeats, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--forms", default="mx", help="comma list of mx,sx (sx is slow to compile)")
    ap.add_argument("--flags", default="-O1,-O2,-O3",
                    help="comma-separated flag sets; write --flags=... since they start with '-'")
    ap.add_argument("--N", type=int, default=20, help="number of intervals")
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).resolve().parent / "results" / "codegen_flags.csv")
    a = ap.parse_args()
    if not codegen.have_compiler():
        raise SystemExit("no C compiler: nothing to benchmark")
    args = {"x0": 0, "p": [1, 2, 0.5, 0, 0, 0], "lbx": -10, "ubx": 10, "lbg": 0, "ubg": 0}
    rows = []
    # A fresh cache so that every compile is real.
    with tempfile.TemporaryDirectory(prefix="vereniki-bench-") as cache:
        for form in a.forms.split(","):
            solver = make_solver(form, a.N)
            t_mem, ref = time_solve(solver, args, a.repeats)
            for flags in a.flags.split(","):
                opts = codegen.CompileOptions(flags=tuple(flags.split()))
                res = codegen.build(solver, options=opts, cache_dir=cache)
                t_gen, out = time_solve(res.function, args, a.repeats)
                diff = max(float(np.max(np.abs(ref[k].full() - out[k].full()))) for k in ref)
                assert diff <= 1e-6, f"generated and in-memory differ by {diff:g}"
                rows.append({
                    "form": form, "N": a.N, "flags": flags,
                    "c_MB": round(res.c_size_bytes / 1e6, 3),
                    "so_MB": round(res.so_path.stat().st_size / 1e6, 3),
                    "compile_s": round(res.compile_time_s, 2),
                    "solve_ms": round(t_gen * 1e3, 3),
                    "in_memory_ms": round(t_mem * 1e3, 3),
                    "max_diff": diff,
                })
                print("  ".join(f"{k}={v}" for k, v in rows[-1].items()), flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"saved {a.out}")


if __name__ == "__main__":
    main()
