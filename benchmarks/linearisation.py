"""The real-time step's linearisation: one stage call per interval against two Functions.

``ocp.nmpc.stagewise.linearisation`` gives the NLP's cost, gradient, constraints, Jacobian and
Lagrangian Hessian at one point from one SX Function per stage; ``stagewise.derivatives``
gives the same from sqpmethod's two Functions (``nlp_jac_fg``, ``nlp_hess_l``), each stage's
dynamics swept forward twice. Both are generated to C (codegen's cache, -O2) for the
benchmark OCP and the project NMPC, checked equal bit for bit, and timed alternately on points
near the OCPs' initial guesses: ``--rounds`` rounds, each calling every build ``--calls``
times, in process CPU time. The figure is the median over the rounds of the one-call build's
time over the two-Function one's, measured side by side.

    python benchmarks/linearisation.py [--rounds 15] [--calls 300]
        [--out benchmarks/results/linearisation.json]

Prints a table; writes the JSON (machine info, per OCP the medians and the ratio). Not a test:
nothing is asserted about time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

import bench_ocp as bo  # noqa: E402

import codegen  # noqa: E402
from model import Platform  # noqa: E402
from model.numeric import NumericFunction  # noqa: E402
from ocp.nmpc import NMPCConfig, NMPCProblem, stagewise  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402


def builds(name: str, layout) -> dict:
    """The two-Function and the one-call linearisation of ``layout`` as dense Functions of
    the same inputs (outputs as their nonzeros), generated, compiled and loaded."""
    st = layout.stage_functions
    jac_fg, hess_l = stagewise.derivatives(layout, st, f"{name}_two")
    lin = stagewise.linearisation(layout, st, f"{name}_one")
    x, p = ca.MX.sym("x", layout.nw), ca.MX.sym("p", st.n_p)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", layout.ng)
    two = [*jac_fg(x, p), hess_l(x, p, lam_f, lam_g)]
    one = lin(x, p, lam_f, lam_g)
    out = {}
    for label, outs in (("two Functions", two), ("one call", one)):
        fn = ca.Function(f"{name}_lin_{label.split()[0]}", [x, p, lam_f, lam_g],
                         [o.nz[:] for o in outs])
        out[label] = NumericFunction(codegen.build(fn).function)
    return out


def points(layout, n: int, seed: int = 0) -> list:
    """``n`` points near the OCP's initial guess: noisy variables and multipliers, the
    parameters of a state off the target (the project NMPC's; the benchmark OCP has none)."""
    rng = np.random.default_rng(seed)
    x0 = np.array([3.0, -2.0, 0.3, 0.5, -0.2, 0.01, 5e3, 8e3, 1e3, 0.4, -1.0, 2.0])
    guess = np.asarray(layout.initial_guess(x0), float).reshape(-1)
    par = (np.asarray(layout.parameters(x0, [1.0, 2.0, 0.1], [2e3, -1e3, 5e4])[0],
                      float).reshape(-1)
           if hasattr(layout, "parameters") else np.zeros(layout.stage_functions.n_p))
    return [(guess * (1 + 0.1 * rng.standard_normal(layout.nw))
             + 0.05 * rng.standard_normal(layout.nw), par, np.ones(1),
             rng.standard_normal(layout.ng)) for _ in range(n)]


def measure(fns: dict, pts: list, rounds: int, calls: int) -> dict:
    """Per build the median time per call [ms] over the rounds, and the one-call build's
    time over the two-Function one's (median of the rounds' ratios)."""
    ref = [fns["two Functions"](*a) for a in pts]
    for a, r in zip(pts, ref, strict=True):
        for u, v in zip(fns["one call"](*a), r, strict=True):
            if not np.array_equal(u, v):
                raise SystemExit("linearisation: the one-call build differs from the two "
                                 "Functions")
    times = {k: [] for k in fns}
    for _ in range(rounds):
        for label, fn in fns.items():
            c0 = time.process_time()
            for i in range(calls):
                fn(*pts[i % len(pts)])
            times[label].append(1e3 * (time.process_time() - c0) / calls)
    ratios = [a / b for a, b in zip(times["one call"], times["two Functions"], strict=True)]
    return {"median_ms": {k: statistics.median(v) for k, v in times.items()},
            "ratio_one_over_two": statistics.median(ratios),
            "ratio_min": min(ratios), "ratio_max": max(ratios), "equal_bit_for_bit": True}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--out", default=str(HERE / "results" / "linearisation.json"))
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.calls < 1:
        print(f"--rounds {args.rounds} / --calls {args.calls}: at least 1")
        return 2
    if not codegen.have_compiler():
        print("no working C compiler: the two builds cannot be generated")
        return 1
    doc = {"machine": machine_info(), "rounds": args.rounds, "calls": args.calls, "ocps": []}
    platform = Platform()
    for name, layout in (("bench", bo.BenchOCP(platform)),
                         ("nmpc", NMPCProblem(platform, NMPCConfig()))):
        res = measure(builds(name, layout), points(layout, 20), args.rounds, args.calls)
        doc["ocps"].append({"ocp": "benchmark OCP" if name == "bench" else "project NMPC",
                            "two_functions_ms": res["median_ms"]["two Functions"],
                            "one_call_ms": res["median_ms"]["one call"],
                            "ratio_one_over_two": res["ratio_one_over_two"],
                            "ratio_min": res["ratio_min"], "ratio_max": res["ratio_max"],
                            "equal_bit_for_bit": res["equal_bit_for_bit"]})
    doc["machine"]["loadavg_end"] = loadavg()
    print("| OCP | two Functions [ms] | one call [ms] | one / two (min / median / max) |")
    print("|---|---|---|---|")
    for r in doc["ocps"]:
        print(f"| {r['ocp']} | {r['two_functions_ms']:.4f} | {r['one_call_ms']:.4f} | "
              f"{r['ratio_min']:.3f} / {r['ratio_one_over_two']:.3f} / {r['ratio_max']:.3f} |")
    print(f"written {write_json(doc, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
