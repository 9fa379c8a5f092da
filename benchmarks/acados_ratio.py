"""The generated real-time iteration against acados' SQP-RTI on the benchmark OCP, repeated.

``solver_bench.py --peers acados`` gives one lockstep run; on a shared machine the ratio of two
medians moves from one run to the next by more than the gains it is asked to show. Here the
same lockstep (``solver_bench.ocp_controller``, ``solver_bench.lockstep``: the variants' closed
loops interleaved step by step, every loop from the same start) runs ``--repeats`` times, and
each repeat gives its own ratios: acados SQP-RTI exact's median solve time over ours, ours on the
wheel's libraries and on the host-built ones (``benchmarks/host_blas.py``; left out without
such a build), each with the exact Hessian and with the dynamics' curvature in the jets'
variables alone (``_jets``, :data:`bench_ocp.JET_CURVATURE`). Also the p99 ratios, the
fallbacks (a variant with fallbacks has no ratio that counts) and each closed loop's final
error (ours solve the same OCP, so their loops end within 1e-4 m of each other).

    python benchmarks/acados_ratio.py [--repeats 5] [--steps 150] [--cache-dir DIR]

Prints a table; writes ``benchmarks/results/acados_ratio.json`` (machine info, per repeat
the medians, p99, ratios and final errors, and their least, median and greatest over the
repeats). Needs a C
compiler and the acados peer (``benchmarks/peers``; the run stops with the reason when either
is missing). Not a test: nothing is asserted about time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

import bench_ocp as bo  # noqa: E402
import solver_bench as sb  # noqa: E402
from peers import bench as peer_bench  # noqa: E402

import codegen  # noqa: E402
from model import Platform  # noqa: E402
from sim.io import write_json  # noqa: E402

OURS = ("generated_rti_hpipm", "generated_rti_hpipm_host", "generated_rti_hpipm_jets",
        "generated_rti_hpipm_jets_host")
PEER = "acados_sqp_rti_exact"


def one_repeat(ocp, ctrls: dict, steps: int) -> dict:
    """One lockstep of every controller: per variant its median, p99 [ms] and fallbacks."""
    loops, gens = {}, {}
    for v, ctrl in ctrls.items():
        loops[v] = {}
        gens[v] = sb.ocp_loop(ocp, ctrl, steps, loops[v])
    sb.lockstep(gens)
    out = {}
    for v, loop in loops.items():
        ms = np.asarray(loop["times_s"][1:]) * 1e3
        out[v] = {"median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
                  "fallbacks": int(sum(i["attempts"] > 1 for i in loop["infos"][1:])),
                  "final_error_m": float(np.hypot(*np.asarray(loop["x"][-1])[:2]))}
    ref = out[PEER]
    for v in out:
        out[v]["ratio_to_acados"] = ref["median_ms"] / out[v]["median_ms"]
        out[v]["p99_ratio_to_acados"] = ref["p99_ms"] / out[v]["p99_ms"]
    return out


def spread(values: list[float]) -> dict:
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--cache-dir", default=None)
    ap.add_argument("--out", default=str(HERE / "results" / "acados_ratio.json"))
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.steps < 2:
        print(f"--repeats {args.repeats} --steps {args.steps}: at least 1 repeat of 2 steps")
        return 2
    options = codegen.CompileOptions()
    if not codegen.have_compiler(options):
        print("no working C compiler: the generated variants cannot be built")
        return 1
    build = sb.Builder(options, args.cache_dir)
    ocp = bo.BenchOCP(Platform())
    ctrls = {}
    for v in OURS:
        try:
            ctrls[v] = sb.ocp_controller(ocp, v, build)[0]
        except RuntimeError as exc:            # no host build: the others still run
            print(f"  {v}: skipped: {exc}", flush=True)
    peers = peer_bench.start(args.cache_dir)
    if not peers:
        print("the acados peer is unavailable (the reason is above)")
        return 1
    try:
        ctrls[PEER] = peer_bench.client.PeerController(peers[PEER])
        doc = {"machine": sb.machine_info(options), "steps": args.steps,
               "repeats": args.repeats, "runs": []}
        for r in range(args.repeats):
            doc["runs"].append(one_repeat(ocp, ctrls, args.steps))
            row = doc["runs"][-1]
            print(f"repeat {r + 1}/{args.repeats}: " + ", ".join(
                f"{v} {row[v]['median_ms']:.3f} ms ({row[v]['ratio_to_acados']:.2f}x)"
                for v in ctrls), flush=True)
    finally:
        peer_bench.close(peers)
    doc["machine"]["loadavg_end"] = sb.loadavg()
    doc["summary"] = {v: {**{k: spread([run[v][k] for run in doc["runs"]])
                             for k in ("ratio_to_acados", "p99_ratio_to_acados", "median_ms")},
                          "fallbacks": sum(run[v]["fallbacks"] for run in doc["runs"])}
                      for v in ctrls}
    print("\n| variant | median ms (min / median / max) | x acados (min / median / max) | "
          "p99 x acados (median) | fallbacks |")
    print("|---|---|---|---|---|")
    for v, s in doc["summary"].items():
        m, q = s["median_ms"], s["ratio_to_acados"]
        print(f"| {v} | {m['min']:.3f} / {m['median']:.3f} / {m['max']:.3f} | {q['min']:.2f} / "
              f"{q['median']:.2f} / {q['max']:.2f} | {s['p99_ratio_to_acados']['median']:.2f} | "
              f"{s['fallbacks']} |")
    print(f"written {write_json(doc, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
