"""The NMPC's horizon against its closed loop: what a shorter horizon saves, and what it costs.

For each horizon N (``--horizons``, intervals of the shipped 1 s) the real-time NMPC (the
default ``mode="rti"``) runs 600 s in the realistic sea (the campaigns' environment and sensor,
through the campaign's own path, :func:`sim.study.engine.spec.execute`, generated solvers) on
seeds 0..n-1, in four cases: Task A and Task B at the shipped tuning; Task B at one fixed
aggressiveness, :data:`FIXED_B_AGGRESSIVENESS` (the scale that gives the paper's d_max of 13 m
with 40 intervals), which shows what the horizon alone does to the weak-weight tuning; and Task
B under the studies' protocol, each horizon tuned to d_max = 13 m first (``vereniki
reproduce``'s search, :class:`sim.study.DmaxSearch`, on seed 0 with its tolerance and run
limit), the seeds then run at the scale found. Per case and horizon it reports the means over
the seeds of E, G, PI and d_max, their differences relative to the first horizon's, the failed
steps, and the closed loop's own thread CPU per run (the metrics' ``cpu_time_s``: from the first step to
the last, without loading the solvers). The
horizons of one case and seed run back to back, the order alternating from seed to seed, so that
their CPU shares the machine's spell (in the protocol's case the searches come first, one
horizon after the other); each horizon's solvers are compiled before the clock (a
1 s run each). The whole-process figure of the 600 s target is ``nmpc_run_cpu.py --compare
horizon=N``.

Not a test: it prints a table and saves it, asserting nothing. Bad input is refused before any
run, in one line with exit 2.

    python benchmarks/nmpc_horizon.py [--horizons 40,35,30] [--seeds 3]
        [--out benchmarks/results/nmpc_horizon.json]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from nmpc_rti_match import spec  # noqa: E402

from ocp.nmpc.sections import Discretisation  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.progress import Progress  # noqa: E402
from sim.sensors import DEFAULT_SENSOR  # noqa: E402
from sim.study import DmaxSearch  # noqa: E402
from sim.study.engine.campaign import DEFAULT_ENVIRONMENT  # noqa: E402
from sim.study.engine.spec import execute  # noqa: E402
from sim.study.paper.options import PAPER_DMAX_B  # noqa: E402
from sim.study.presets import FULL  # noqa: E402

RESULTS = HERE / "results"
#: Task B's NMPC aggressiveness that gives d_max = 13 m with 40 intervals of 1 s (``vereniki
#: reproduce``'s search; 0.190 in either mode).
FIXED_B_AGGRESSIVENESS = 0.19
#: (label, task, aggressiveness) of each case at a fixed tuning.
CASES = (("A", "A", 1.0), ("B", "B", 1.0),
         (f"B at {FIXED_B_AGGRESSIVENESS:g}", "B", FIXED_B_AGGRESSIVENESS))
#: The case tuned to the paper's d_max per horizon (the studies' protocol).
MATCHED = f"B at d_max {PAPER_DMAX_B:g} m"
METRICS = ("E_J", "G", "PI", "d_max_m")


def run(task: str, aggressiveness: float, horizon: int, seed: int, t_final: float) -> dict:
    """One campaign run of the real-time NMPC with ``horizon`` intervals
    (:func:`nmpc_rti_match.spec`; ``aggressiveness`` applies to Task B): its metrics, the
    loop's thread CPU [s] and its failed steps."""
    record, _ = execute(spec(task, "rti", seed, t_final, aggressiveness, {"horizon": horizon}))
    if record["status"] == "failed":
        return {"status": "failed", "error": record["error"]}
    m = record["metrics"]
    return {"status": record["status"], "failed_steps": record["failed_steps"],
            "cpu_s": float(m["cpu_time_s"]), **{k: float(m[k]) for k in METRICS}}


def matched_scale(horizon: int, t_final: float) -> dict:
    """The studies' Task B search for ``horizon``: the aggressiveness whose seed-0 run gives
    the paper's d_max (:meth:`sim.study.DmaxSearch.to_dict`, the runs' d_max in it)."""
    search = DmaxSearch(PAPER_DMAX_B, FULL.match_tolerance, FULL.match_max_evals)
    while not search.done:
        scale = search.next_scale
        r = run("B", scale, horizon, 0, t_final)
        search.update(scale, r.get("d_max_m"), r.get("error"))
    return search.to_dict()


def order(horizons: list, seed: int) -> list:
    """The horizons in the order seed ``seed`` runs them: forward, then backward."""
    return list(horizons) if seed % 2 == 0 else list(horizons)[::-1]


def summary(runs: list, horizons: list) -> dict:
    """Per case and horizon: the means of the metrics over the seeds, their differences relative
    to the first horizon's means, the loop's CPU (least, median) and the failed steps."""
    out = {}
    for label in [c[0] for c in CASES] + [MATCHED]:
        case = {}
        for n in horizons:
            rows = [r for r in runs if r["case"] == label and r["horizon"] == n
                    and r["status"] != "failed"]
            if not rows:
                continue
            means = {k: statistics.fmean(r[k] for r in rows) for k in METRICS}
            cpu = [r["cpu_s"] for r in rows]
            case[str(n)] = {**means, "seeds": len(rows), "cpu_least_s": min(cpu),
                            "cpu_median_s": statistics.median(cpu),
                            "failed_steps": sum(r["failed_steps"] for r in rows),
                            "failed_runs": sum(1 for r in runs if r["case"] == label
                                               and r["horizon"] == n and r["status"] == "failed")}
        first = case.get(str(horizons[0]))
        for v in case.values():
            v["relative"] = ({k: (v[k] - first[k]) / abs(first[k]) if first[k] else float("nan")
                              for k in METRICS} if first else None)
        if case:
            out[label] = case
    return out


def print_table(doc: dict) -> None:
    print(f"{'case':>10} {'N':>4} {'E [MJ]':>8} {'G':>8} {'PI':>10} {'d_max':>6}   "
          f"{'dE':>7} {'dG':>7} {'dPI':>7}   loop CPU least/median [s], failed steps")
    for label, case in doc["summary"].items():
        for n, v in case.items():
            rel = v["relative"] or {}
            print(f"{label:>10} {n:>4} {v['E_J'] / 1e6:8.3f} {v['G']:8.1f} {v['PI']:10.4g} "
                  f"{v['d_max_m']:6.2f}   "
                  + " ".join(f"{100 * rel.get(k, float('nan')):+6.2f}%" for k in METRICS[:3])
                  + f"   {v['cpu_least_s']:.3f} / {v['cpu_median_s']:.3f}, {v['failed_steps']}")


def parse(argv=None):
    """The options, or the one line that refuses them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="40,35,30",
                    help="the horizons N to compare, the first the reference (default 40,35,30)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..n-1 (default 3)")
    ap.add_argument("--t-final", type=float, default=600.0, help="run length [s] (default 600)")
    ap.add_argument("--out", default=str(RESULTS / "nmpc_horizon.json"))
    args = ap.parse_args(argv)
    try:
        horizons = [int(h) for h in args.horizons.split(",")]
    except ValueError:
        return args, f"--horizons {args.horizons!r}: comma-separated integers"
    if len(set(horizons)) != len(horizons):
        return args, f"--horizons {args.horizons!r}: each horizon once"
    for n in horizons:
        try:
            Discretisation(horizon=n)
        except ValueError as exc:
            return args, f"--horizons: {exc}"
    if args.seeds < 1:
        return args, f"--seeds={args.seeds} is not allowed: at least 1"
    if not 2.0 <= args.t_final <= 86400.0:
        return args, f"--t-final={args.t_final:g} is outside the allowed range [2, 86400] s"
    args.horizons = horizons
    return args, None


def main(argv=None) -> int:
    args, why = parse(argv)
    if why:
        print(why)
        return 2
    horizons, seeds = args.horizons, list(range(args.seeds))
    doc = {"command": "python benchmarks/nmpc_horizon.py --horizons "
                      + ",".join(map(str, horizons)) + f" --seeds {args.seeds}",
           "horizons": horizons, "seeds": seeds, "t_final_s": args.t_final,
           "environment": DEFAULT_ENVIRONMENT, "sensor": DEFAULT_SENSOR,
           "cases": [{"label": c[0], "task": c[1], "aggressiveness": c[2]} for c in CASES],
           "machine": machine_info(), "runs": []}
    total = len(horizons) * (2 + (len(CASES) + 1) * len(seeds))
    with Progress(total, "nmpc_horizon") as bar:
        for n in horizons:                          # compiles, if anything is missing
            run("A", 1.0, n, 0, 1.0)
            bar.update()
        for label, task, aggressiveness in CASES:
            for seed in seeds:
                for n in order(horizons, seed):
                    r = run(task, aggressiveness, n, seed, args.t_final)
                    doc["runs"].append({"case": label, "horizon": n, "seed": seed, **r})
                    bar.update(failed=r["status"] == "failed")
        doc["searches"] = {}
        for n in horizons:                          # one search a unit: its runs vary
            doc["searches"][str(n)] = found = matched_scale(n, args.t_final)
            bar.update(failed=not found["matched"])
        for seed in seeds:
            for n in order(horizons, seed):
                scale = doc["searches"][str(n)]["aggressiveness"]
                r = (run("B", scale, n, seed, args.t_final) if scale is not None
                     else {"status": "failed", "error": "no scale found"})
                doc["runs"].append({"case": MATCHED, "horizon": n, "seed": seed,
                                    "aggressiveness": scale, **r})
                bar.update(failed=r["status"] == "failed")
    doc["summary"] = summary(doc["runs"], horizons)
    doc["machine"]["loadavg_end"] = loadavg()
    print_table(doc)
    print(f"written {write_json(doc, args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
