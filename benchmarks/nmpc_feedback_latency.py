"""The real-time NMPC's feedback latency: the feedback phase against the whole step, for both
feedbacks (``rti_feedback="qp"``, the default, and ``"predictor"``).

A 600 s run as ``vereniki run --task A --controller nmpc [--set rti_feedback=...]`` makes each
figure (the sea, GPS sensor, generated solvers), after a 1 s run that compiles and loads the
solvers; the two feedbacks run interleaved seed by seed, so that both see the same spell of the
machine. Per run, from the run record: the step's median, p99 and max (preparation plus
feedback, wall clock), the preparation's and the feedback's p50, p99 and max, the ratio of the
feedback's p99 to the step's median (the target: at most 1/3), E, G and PI, the run's thread
CPU and its failed steps.

    python benchmarks/nmpc_feedback_latency.py [--seeds 0,1,2] [--t-final 600]
        [--out benchmarks/results/nmpc_feedback_latency.json]

Prints a table; writes the JSON (machine info, the runs, per feedback the ratio's spread).
Exits 1 when a run failed (its error is in the JSON), 2 on bad input. Not a test: nothing is
asserted about time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]

from nmpc_step_kinds import runs_problem  # noqa: E402

from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.study.engine.spec import RunSpec, execute  # noqa: E402

FEEDBACKS = ("qp", "predictor")
#: The target: the feedback's p99 at most this fraction of the whole step's median.
TARGET_RATIO = 1.0 / 3.0
TIMES = ("solve_time_median_ms", "solve_time_p99_ms", "solve_time_max_ms",
         "prepare_time_p50_ms", "prepare_time_p99_ms", "prepare_time_max_ms",
         "feedback_time_p50_ms", "feedback_time_p99_ms", "feedback_time_max_ms")


def spec(feedback: str, seed: int, t_final: float) -> RunSpec:
    """The run of ``vereniki run --task A --controller nmpc`` with ``rti_feedback``."""
    settings = () if feedback == "qp" else (("rti_feedback", feedback),)
    return RunSpec(task="A", controller="nmpc", settings=settings, environment="sea",
                   sensor="gps", seed=seed, t_final=t_final)


def one_run(feedback: str, seed: int, t_final: float) -> dict:
    """One run's times, metrics and thread CPU."""
    c0 = time.thread_time()
    record, _ = execute(spec(feedback, seed, t_final))
    cpu = time.thread_time() - c0
    if record["status"] == "failed":
        return {"feedback": feedback, "seed": seed, "status": "failed",
                "error": record["error"]}
    m = record["metrics"]
    out = {"feedback": feedback, "seed": seed, "status": record["status"],
           "error": record.get("error"), "failed_steps": record["failed_steps"],
           "run_cpu_s": cpu, **{k: float(m[k]) for k in TIMES},
           "E_J": float(m["E_J"]), "G": float(m["G"]), "PI": float(m["PI"])}
    out["ratio"] = out["feedback_time_p99_ms"] / out["solve_time_median_ms"]
    return out


def summary(runs: list) -> dict:
    """Per feedback: the ratio's min, median and max over the runs, and whether every run
    meets the target."""
    out = {}
    for fb in FEEDBACKS:
        r = [x["ratio"] for x in runs if x["feedback"] == fb and "ratio" in x]
        if r:
            out[fb] = {"ratio_min": min(r), "ratio_median": statistics.median(r),
                       "ratio_max": max(r), "runs": len(r),
                       "meets_target": all(v <= TARGET_RATIO for v in r)}
    return out


def table(doc: dict) -> str:
    lines = ["| feedback | seed | step median / p99 / max [ms] | preparation p50 / p99 [ms] | "
             "feedback p50 / p99 / max [ms] | feedback p99 / step median | E [MJ] | G | PI | "
             "thread CPU [s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in doc["runs"]:
        if r["status"] == "failed":
            lines.append(f"| {r['feedback']} | {r['seed']} | failed: {r['error']} |||||||")
            continue
        lines.append(
            f"| {r['feedback']} | {r['seed']} | {r['solve_time_median_ms']:.2f} / "
            f"{r['solve_time_p99_ms']:.1f} / {r['solve_time_max_ms']:.0f} | "
            f"{r['prepare_time_p50_ms']:.2f} / {r['prepare_time_p99_ms']:.1f} | "
            f"{r['feedback_time_p50_ms']:.2f} / {r['feedback_time_p99_ms']:.2f} / "
            f"{r['feedback_time_max_ms']:.0f} | {r['ratio']:.3f} | {r['E_J'] / 1e6:.2f} | "
            f"{r['G']:.0f} | {r['PI']:.4g} | {r['run_cpu_s']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--t-final", type=float, default=600.0)
    ap.add_argument("--out", default=str(HERE / "results" / "nmpc_feedback_latency.json"))
    args = ap.parse_args(argv)
    seeds, why = runs_problem(args.seeds, args.t_final)
    if why:
        print(why)
        return 2
    doc = {"machine": machine_info(), "command": "vereniki run --task A --controller nmpc "
           f"[--set rti_feedback=predictor] --t-final {args.t_final:g} (sea, GPS)",
           "target_ratio": TARGET_RATIO, "runs": []}
    for fb in FEEDBACKS:                   # compiles and loads each feedback's solvers
        execute(spec(fb, seeds[0], 1.0))
    for seed in seeds:
        for fb in FEEDBACKS:
            run = one_run(fb, seed, args.t_final)
            doc["runs"].append(run)
            print(f"seed {seed} {fb}: {run['status']}"
                  + (f", feedback p99 / step median {run['ratio']:.3f}" if "ratio" in run
                     else f" ({run['error']})"), flush=True)
    doc["summary"] = summary(doc["runs"])
    doc["machine"]["loadavg_end"] = loadavg()
    print(table(doc))
    for fb, s in doc["summary"].items():
        print(f"{fb}: feedback p99 / step median {s['ratio_min']:.3f} / {s['ratio_median']:.3f}"
              f" / {s['ratio_max']:.3f} (min / median / max), target <= 1/3: "
              f"{'met' if s['meets_target'] else 'missed'}")
    print(f"written {write_json(doc, args.out)}")
    return 1 if any(r["status"] == "failed" for r in doc["runs"]) else 0


if __name__ == "__main__":
    raise SystemExit(main())
