"""Does the dynamic capability's run length move its limit? The limit found with one duration
against a run three times longer, on a few directions and seeds.

Run ``python benchmarks/capability_duration.py [--controller lmpc] [--directions 0,180]
[--seeds 0,1,2] [--duration 1200] [--factor 3] [--settling-time 300] [--jobs 2] [--name NAME]``
(the defaults: ``vereniki capability --dynamic``'s run; ``--duration 600 --settling-time 200
--name capability_duration_quick``: ``--quick``'s). For each seed
and each of the two durations the script searches the intact limits of the directions from
scratch (``vereniki capability --dynamic --seed S`` with the static limits as starts, into
``benchmarks/results/capability_duration/``), then prints per direction and seed the two limits,
their difference and the width of the Beaufort row the shorter run's limit falls in (on the
DNV-ST-0111 Table 2-1 scale), and writes it all with the machine to
``benchmarks/results/<NAME>.json`` (default ``capability_duration``). A longer run meets more
gusts and more wave groups, so its largest excursion tends to grow: the difference says how much
the shorter duration overstates the limit. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from sim.io import all_versions, loadavg, machine_info  # noqa: E402
from sim.study.capability import CapabilityConfig  # noqa: E402
from sim.study.capability.config import DEFAULT_DURATION_S, DEFAULT_SETTLING_TIME_S  # noqa: E402
from sim.study.capability.dynamic import run_dynamic  # noqa: E402
from sim.study.capability.run import static_capability  # noqa: E402

OUT = Path("benchmarks/results")


def row_width(relation, speed: float) -> float:
    """Width [m/s] of the Beaufort row ``speed`` falls in (upper limits of the table's rows)."""
    w = list(relation.wind_speed_m_s)
    for lo, hi in zip([0.0] + w[:-1], w, strict=True):
        if speed <= hi:
            return hi - lo
    return w[-1] - w[-2]



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="lmpc")
    ap.add_argument("--directions", default="0,180", help="comma list [deg] (default 0,180)")
    ap.add_argument("--seeds", default="0,1,2", help="comma list (default 0,1,2)")
    ap.add_argument("--duration", type=float, default=DEFAULT_DURATION_S,
                    help="shorter run [s] (default %(default)g)")
    ap.add_argument("--factor", type=float, default=3.0, help="longer / shorter (default 3)")
    ap.add_argument("--settling-time", type=float, default=DEFAULT_SETTLING_TIME_S,
                    help="[s] (default %(default)g)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--name", default="capability_duration", help="results file's name")
    a = ap.parse_args()
    directions = tuple(float(d) for d in a.directions.split(","))
    seeds = [int(s) for s in a.seeds.split(",")]
    durations = (a.duration, a.duration * a.factor)
    machine = machine_info()
    scratch = OUT / a.name
    if scratch.exists():
        shutil.rmtree(scratch)
    base = CapabilityConfig(directions_deg=directions, dynamic=True, controllers=(a.controller,),
                            settling_time_s=a.settling_time, duration_s=a.duration,
                            cases=("intact",))
    relation = base.relation()
    static = static_capability(base).curves
    limits, cost, t0 = {}, {}, time.perf_counter()
    for seed in seeds:
        for dur in durations:
            cfg = CapabilityConfig(directions_deg=directions, dynamic=True,
                                   controllers=(a.controller,), settling_time_s=a.settling_time,
                                   duration_s=dur, seed0=seed, cases=("intact",))
            run = run_dynamic(cfg, static, scratch / f"s{seed}_d{dur:g}", cases=("intact",),
                              jobs=a.jobs, progress=False)
            entry = run.entries()[a.controller]
            limits[(seed, dur)] = entry["cases"]["intact"]["limit_wind_speed_m_s"]
            cost[(seed, dur)] = {"runs": len(entry["runs"]), "cpu_s": run.runs_cpu_time_s}
            print(f"seed {seed}, {dur:g} s: limits {limits[(seed, dur)]} m/s, "
                  f"{len(entry['runs'])} runs, {run.runs_cpu_time_s:.0f} s CPU", file=sys.stderr)
    rows = []
    for i, d in enumerate(directions):
        for seed in seeds:
            short, long_ = limits[(seed, durations[0])][i], limits[(seed, durations[1])][i]
            rows.append({"direction_deg": d, "seed": seed, "limit_short_m_s": short,
                         "limit_long_m_s": long_, "difference_m_s": long_ - short,
                         "beaufort_short": relation.beaufort(short),
                         "beaufort_long": relation.beaufort(long_),
                         "row_width_m_s": row_width(relation, short)})
    print(f"\n{a.controller}, intact, judged after {a.settling_time:g} s; limits [m/s] with "
          f"{durations[0]:g} s and {durations[1]:g} s runs")
    print(f"{'dir':>5} {'seed':>5} {'short':>7} {'long':>7} {'long-short':>11} {'Bft':>7} "
          f"{'row width':>10}")
    for r in rows:
        print(f"{r['direction_deg']:>5g} {r['seed']:>5} {r['limit_short_m_s']:>7.2f} "
              f"{r['limit_long_m_s']:>7.2f} {r['difference_m_s']:>11.2f} "
              f"{r['beaufort_short']:>3}->{r['beaufort_long']:<3} {r['row_width_m_s']:>10.2f}")
    diffs = [abs(r["difference_m_s"]) for r in rows]
    within = sum(abs(r["difference_m_s"]) < r["row_width_m_s"] for r in rows)
    summary = {"max_abs_difference_m_s": max(diffs), "mean_difference_m_s":
               sum(r["difference_m_s"] for r in rows) / len(rows),
               "within_one_row": within, "cases": len(rows),
               "same_beaufort": sum(r["beaufort_short"] == r["beaufort_long"] for r in rows),
               "wall_s": time.perf_counter() - t0,
               "cpu_s": {f"{dur:g}": sum(cost[(s, dur)]["cpu_s"] for s in seeds)
                         for dur in durations},
               "runs": {f"{dur:g}": sum(cost[(s, dur)]["runs"] for s in seeds)
                        for dur in durations}}
    print(f"\nlargest |difference| {summary['max_abs_difference_m_s']:.2f} m/s, mean "
          f"{summary['mean_difference_m_s']:+.2f} m/s; {within}/{len(rows)} under one Beaufort "
          f"row's width, {summary['same_beaufort']}/{len(rows)} the same Beaufort number; "
          f"CPU in the runs {summary['cpu_s']} s")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{a.name}.json"
    path.write_text(json.dumps({"argv": sys.argv[1:], "machine": {**machine,
                                                                   "loadavg_end": loadavg()},
                                "versions": all_versions(), "controller": a.controller,
                                "settling_time_s": a.settling_time, "durations_s": durations,
                                "rows": rows, "summary": summary}, indent=1))
    print(f"written to {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
