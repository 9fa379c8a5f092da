"""Time of the dynamic capability: 36 directions for one allocation-based controller, intact
(target: <= 15 min on 2 cores), and what the NMPC would take.

Run ``python benchmarks/capability_dynamic.py [--quick] [--controller lmpc] [--jobs 2]
[--nmpc-sample]``. The search runs from scratch into ``benchmarks/results/capability_dynamic/``
(the static limits first, as ``vereniki capability`` does), then the script prints a table
(directions, runs, runs per direction, wall time, CPU time of the runs and per run, the
projection on 2 idle cores = CPU / 2) and writes it to
``benchmarks/results/capability_dynamic.json`` (git-ignored). With ``--nmpc-sample`` it also
runs one NMPC run and one run of the controller at the same case (intact, 0 deg, the static
limit) side by side in this process and scales the measured total by their CPU ratio: the
NMPC's projected time for the same search. ``--quick``: 12 directions and 600 s runs judged
after 200 s. CPU times are ``time.thread_time`` of each run (what a shared machine cannot
inflate much); wall times include other users' load. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from sim.study.capability import QUICK_DIRECTIONS, CapabilityConfig  # noqa: E402
from sim.study.capability.config import QUICK_DURATION_S, QUICK_SETTLING_TIME_S  # noqa: E402
from sim.study.capability.dynamic import capability_spec, run_dynamic  # noqa: E402
from sim.study.capability.run import static_capability  # noqa: E402
from sim.study.engine.spec import execute  # noqa: E402

OUT = Path("benchmarks/results")


def _sample(cfg: CapabilityConfig, controller: str, speed: float) -> dict:
    """CPU time of one run of ``controller`` and of the NMPC at the same case, in this process."""
    out = {}
    for name in (controller, "nmpc"):
        rec, _ = execute(capability_spec(cfg, name, "intact", 0.0, speed))
        out[name] = {"cpu_s": rec.get("run_cpu_time_s"), "wall_s": rec.get("run_wall_time_s"),
                     "status": rec["status"], "error": rec.get("error")}
    out["ratio"] = out["nmpc"]["cpu_s"] / out[controller]["cpu_s"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="12 directions, 600 s runs")
    ap.add_argument("--controller", default="lmpc", help="controller (default lmpc)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--nmpc-sample", action="store_true",
                    help="time one NMPC run against one run of the controller")
    a = ap.parse_args()
    kw = ({"directions_deg": QUICK_DIRECTIONS, "duration_s": QUICK_DURATION_S,
           "settling_time_s": QUICK_SETTLING_TIME_S} if a.quick else {})
    cfg = CapabilityConfig(dynamic=True, controllers=(a.controller,), **kw)
    scratch = OUT / "capability_dynamic"
    if scratch.exists():
        shutil.rmtree(scratch)
    static = static_capability(cfg)
    t0 = time.perf_counter()
    run = run_dynamic(cfg, static.curves, scratch, cases=("intact",), jobs=a.jobs)
    wall = time.perf_counter() - t0
    entry = run.entries()[a.controller]
    n_dir, n_runs = len(cfg.directions_deg), len(entry["runs"])
    row = {"controller": a.controller, "directions": n_dir, "runs": n_runs,
           "runs_per_direction": n_runs / n_dir, "duration_s": cfg.duration_s,
           "settling_time_s": cfg.settling_time_s, "jobs": a.jobs, "wall_s": wall,
           "runs_cpu_s": run.runs_cpu_time_s, "cpu_per_run_s": run.runs_cpu_time_s / n_runs,
           "projected_2_idle_cores_s": run.runs_cpu_time_s / 2,
           "static_cpu_s": static.cpu_time_s, "load_after": os.getloadavg()[0],
           "limits_m_s": entry["cases"]["intact"]["limit_wind_speed_m_s"]}
    print(f"\ndynamic capability, {a.controller}, intact, {n_dir} directions, "
          f"{cfg.duration_s:g} s runs (judged after {cfg.settling_time_s:g} s), {a.jobs} jobs, "
          f"{os.cpu_count()} cores, load average at the end {row['load_after']:.1f}")
    print(f"{'runs':>5} {'runs/dir':>9} {'wall [s]':>9} {'CPU runs [s]':>13} {'CPU/run [s]':>12} "
          f"{'2 idle cores [min]':>19}")
    print(f"{n_runs:>5} {row['runs_per_direction']:>9.2f} {wall:>9.0f} "
          f"{run.runs_cpu_time_s:>13.0f} {row['cpu_per_run_s']:>12.2f} "
          f"{row['projected_2_idle_cores_s'] / 60:>19.1f}")
    sample = None
    if a.nmpc_sample:
        i = 0
        sample = _sample(cfg, a.controller, static.curves["intact"].limit_wind_speed_m_s[i])
        nmpc_total = run.runs_cpu_time_s * sample["ratio"]
        sample["nmpc_projected_2_idle_cores_s"] = nmpc_total / 2
        print(f"\none run side by side (intact, 0 deg, static limit): {a.controller} "
              f"{sample[a.controller]['cpu_s']:.1f} s CPU, nmpc {sample['nmpc']['cpu_s']:.1f} s "
              f"CPU (x{sample['ratio']:.1f}): the same search with the NMPC ~"
              f"{nmpc_total / 2 / 60:.0f} min on 2 idle cores")
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "capability_dynamic.json"
    path.write_text(json.dumps({"argv": sys.argv[1:], "row": row, "nmpc_sample": sample},
                               indent=1))
    print(f"\nwritten to {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
