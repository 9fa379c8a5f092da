"""The NMPC's fatrop with its derivatives stage by stage against CasADi's whole-graph ones.

fatrop is the NMPC's converged solver: the real-time mode's first step and its rescue, and the
whole of ``mode="converged"``. Its Jacobian and Lagrangian Hessian come from
``ocp.nmpc.stagewise.fatrop_functions`` (one SX Function per interval, passed through the
nlpsol's ``cache``); without them CasADi differentiates the NLP graph as a whole. This script
records the inputs of every fatrop call in a Task A sea run of the default NMPC (GPS sensor,
the first ``--t-final`` seconds, where the rescues are), generates both builds (codegen's cache,
-O2), checks that they give the same solutions, and times them alternately on the recorded
inputs: ``--rounds`` rounds, each solving every recorded problem once with each build, in
thread CPU time. The figure is the median over the rounds of the stagewise build's total time
over the whole-graph one's, measured side by side.

    python benchmarks/fatrop_derivatives.py [--seeds 0,1,2] [--t-final 60] [--rounds 5]
        [--out benchmarks/results/fatrop_derivatives.json]

Prints a table; writes the JSON (machine info; per seed the calls, each build's time per call
and in all, the largest difference of the two builds' solutions, and per call fatrop's
iterations from the call's guess and from the cold guess, in memory). Exits 1 when a run
failed or the builds disagree, 2 on bad input. Not a test: nothing is asserted about time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

from nmpc_step_kinds import runs_problem  # noqa: E402

import codegen  # noqa: E402
from model import Platform  # noqa: E402
from model.numeric import NumericFunction  # noqa: E402
from ocp.nmpc import NMPCConfig, NMPCProblem  # noqa: E402
from ocp.nmpc.phases import RealTimePhases  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.study.engine.spec import RunSpec, execute  # noqa: E402

#: Largest difference of the two builds' primal solutions [scaled units] that counts as the
#: same solution: their derivatives agree to rounding (1e-12 relative, tests/ocp/test_stagewise.py),
#: measured 1e-13 on the primal; a thousand times that is still rounding.
SAME_SOLUTION = 1e-9


def recorded_calls(seed: int, t_final: float) -> tuple[list, dict, str]:
    """The inputs of every fatrop call of the run of ``seed``, the overrides of its cold
    calls, and the run's status."""
    calls, overrides, original = [], {}, RealTimePhases._call

    def call(self, solver, x0, d_hat, w0, lx, lg, ov):
        if solver == "fatrop":
            ocp = self.ocp
            calls.append([np.array(a, float) for a in (
                x0, self.eta_ref, d_hat, w0, np.zeros(ocp.nw) if lx is None else lx,
                np.zeros(ocp.ng) if lg is None else lg, ocp.pose_weights)])
            overrides.update(ov)
        return original(self, solver, x0, d_hat, w0, lx, lg, ov)

    spec = RunSpec(task="A", controller="nmpc", settings=(), environment="sea", sensor="gps",
                   seed=seed, t_final=t_final)
    RealTimePhases._call = call
    try:
        record, _ = execute(spec)
    finally:
        RealTimePhases._call = original
    return calls, overrides, record["status"]


def builds(overrides: dict) -> dict:
    """The NMPC's fatrop (stagewise derivatives) and the same without them (CasADi's
    whole-graph ones), generated, compiled and loaded."""
    out = {}
    for label in ("stagewise", "whole graph"):
        ocp = NMPCProblem(Platform.shared(), NMPCConfig())
        if label == "whole graph":
            ocp.__dict__["fatrop_derivatives"] = {}      # an empty cache: CasADi's own
        fn = ocp.function("fatrop", **overrides)
        out[label] = NumericFunction(codegen.build(fn).function)
    return out


def measure(fns: dict, calls: list, rounds: int) -> dict:
    """Per call the least time over the rounds [ms] of each build, the stagewise build's total
    over the whole-graph one's per round (median, min, max), and the largest difference of the
    two builds' primal solutions."""
    sols = {k: [fn(*a)[0] for a in calls] for k, fn in fns.items()}
    diff = max(float(np.max(np.abs(a - b)))
               for a, b in zip(sols["stagewise"], sols["whole graph"], strict=True))
    times = {k: np.zeros((rounds, len(calls))) for k in fns}
    for r in range(rounds):
        for i, a in enumerate(calls):
            for label, fn in fns.items():
                c0 = time.thread_time()
                fn(*a)
                times[label][r, i] = time.thread_time() - c0
    ratios = [float(times["stagewise"][r].sum() / times["whole graph"][r].sum())
              for r in range(rounds)]
    return {"calls": len(calls), "max_primal_difference": diff,
            "stagewise_ms": (1e3 * times["stagewise"].min(0)).round(2).tolist(),
            "whole_graph_ms": (1e3 * times["whole graph"].min(0)).round(2).tolist(),
            "stagewise_total_ms": float(1e3 * times["stagewise"].min(0).sum()),
            "whole_graph_total_ms": float(1e3 * times["whole graph"].min(0).sum()),
            "ratio_stagewise_over_whole": statistics.median(ratios),
            "ratio_min": min(ratios), "ratio_max": max(ratios)}


def iterations(calls: list, overrides: dict) -> dict:
    """Per call fatrop's iterations from the call's own guess and from the cold guess
    (:meth:`NMPCProblem.initial_guess`), solved in memory with a limit of 1000 (negative: not
    converged): how far the shifted guess of a rescue is from the cold start's."""
    ocp = NMPCProblem(Platform.shared(), NMPCConfig(codegen=False))
    S = ocp.nlpsol("fatrop", **{**overrides, "max_iter": 1000})
    out = {"from_guess": [], "from_cold_guess": []}
    for x0, eta_ref, d_hat, w0, _, _, pw in calls:
        par = ocp.parameters(x0, eta_ref, d_hat, pw)[0]
        lbw, ubw = ocp.bounds(x0)
        for key, start in (("from_guess", w0), ("from_cold_guess", ocp.initial_guess(x0))):
            S(x0=start, p=par, lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg)
            st = S.stats()
            out[key].append(int(st["iter_count"]) * (1 if st["success"] else -1))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--t-final", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=str(HERE / "results" / "fatrop_derivatives.json"))
    args = ap.parse_args(argv)
    seeds, why = runs_problem(args.seeds, args.t_final)
    if why:
        print(why)
        return 2
    if args.rounds < 1:
        print(f"--rounds {args.rounds}: at least 1")
        return 2
    if not codegen.have_compiler():
        print("no working C compiler: the two builds cannot be generated")
        return 1
    doc = {"machine": machine_info(), "t_final_s": args.t_final, "rounds": args.rounds,
           "runs": []}
    doc["machine"]["loadavg_start"] = loadavg()
    fns, failed = None, False
    for seed in seeds:
        calls, overrides, status = recorded_calls(seed, args.t_final)
        fns = fns or builds(overrides)
        res = measure(fns, calls, args.rounds) if calls else {"calls": 0}
        res["fatrop_iterations"] = iterations(calls, overrides) if calls else {}
        res.update(seed=seed, run_status=status)
        doc["runs"].append(res)
        if status != "ok" or res.get("max_primal_difference", 0.0) > SAME_SOLUTION:
            failed = True
    doc["machine"]["loadavg_end"] = loadavg()
    print("| seed | fatrop calls | whole graph [ms] | stagewise [ms] | stagewise / whole "
          "(min / median / max) | max primal difference | iterations from the guess / the "
          "cold guess |")
    print("|---|---|---|---|---|---|---|")
    for r in doc["runs"]:
        if not r["calls"]:
            print(f"| {r['seed']} | 0 | – | – | – | – | – |")
            continue
        it = r["fatrop_iterations"]
        print(f"| {r['seed']} | {r['calls']} | {r['whole_graph_total_ms']:.1f} | "
              f"{r['stagewise_total_ms']:.1f} | {r['ratio_min']:.3f} / "
              f"{r['ratio_stagewise_over_whole']:.3f} / {r['ratio_max']:.3f} | "
              f"{r['max_primal_difference']:.1e} | {it['from_guess']} / "
              f"{it['from_cold_guess']} |")
    if failed:
        print("a run failed or the two builds disagree: the results file is not written")
        return 1
    print(f"written {write_json(doc, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
