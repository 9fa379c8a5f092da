"""Wall and CPU time of ``vereniki reproduce`` with 1 and with N seeds, and what each part costs.

Run ``python benchmarks/reproduce_timing.py [--seeds 1,5] [--jobs 2] [--scratch DIR]
[-- more reproduce options]``. Each seed count runs the whole ``reproduce`` from scratch in a
fresh process (the compiled solvers come from the cache, ``$VERENIKI_CACHE_DIR``: warm after
the first run on a machine), timed by the wall clock and by the CPU time of the process and
its workers, with the machine's load sampled every 5 s. The run records then split the runs'
CPU time into the parts that do not depend on the seed count (the Task B d_max search on the
first seed, the parasitic-thrust study) and the cells of each seed, per controller. On a loaded
machine the wall time measures the load; ``idle_estimate_s`` is what two idle cores would take:
the runs' CPU shared by the jobs, plus every other CPU second (start-up, checks, aggregation,
report, figures) counted as serial, an upper bound.

Writes a table and ``benchmarks/results/reproduce_timing.json`` (``--name``). Not a test:
nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from process_timing import LoadSampler, children_cpu  # noqa: E402

from sim.io import machine_info  # noqa: E402

OUT = Path("benchmarks/results")


def _parts(out: Path) -> dict:
    """CPU seconds of the runs of ``out`` by part: Task B search, parasitic study, each seed's
    cells; per controller; from ``metrics.json`` and the run records."""
    metrics = json.loads((out / "metrics.json").read_text())
    records = {}
    for p in (out / "runs").glob("*.json"):
        rec = json.loads(p.read_text())
        records[rec["key"]] = rec
    cell_keys: set = set()

    def cells(node):
        if isinstance(node, dict):
            if "run_keys" in node and isinstance(node["run_keys"], list):
                cell_keys.update(node["run_keys"])
            for v in node.values():
                cells(v)

    for study in ("performance", "parasitic", "robustness"):
        cells(metrics.get(study, {}))
    study_keys = {k for e in (metrics.get("parasitic_study") or {}).get("runs", [])
                  for k in e["run_keys"].values()}
    parts: dict = {}
    per_controller: dict = {}
    for k, rec in records.items():
        cpu = rec.get("run_cpu_time_s") or 0.0
        seed = rec["spec"]["seed"]
        part = (f"cells, seed {seed}" if k in cell_keys else
                "parasitic-thrust study" if k in study_keys else "Task B d_max search")
        n, c = parts.get(part, (0, 0.0))
        parts[part] = (n + 1, c + cpu)
        n, c = per_controller.get(rec["spec"]["controller"], (0, 0.0))
        per_controller[rec["spec"]["controller"]] = (n + 1, c + cpu)
    return {"parts": {p: {"runs": n, "cpu_s": c} for p, (n, c) in sorted(parts.items())},
            "per_controller": {p: {"runs": n, "cpu_s": c}
                               for p, (n, c) in sorted(per_controller.items())},
            "runs_cpu_s": sum(r.get("run_cpu_time_s") or 0.0 for r in records.values()),
            "n_runs": len(records), "campaign_wall_s": metrics["campaign"]["wall_time_s"],
            "conclusions": [{"id": c["id"], "holds": c["holds"],
                             "seeds_holding": c.get("seeds_holding"),
                             "seeds_total": c.get("seeds_total"),
                             "mean": (c.get("quantity") or {}).get("mean"),
                             "ci95": (c.get("quantity") or {}).get("ci95")}
                            for c in metrics["conclusions"]]}


def measure(seeds: int, jobs: int, scratch: Path, extra: list) -> dict:
    """One fresh ``reproduce --seeds SEEDS --jobs JOBS`` and its parts."""
    out = scratch / f"seeds{seeds}"
    if out.exists():
        shutil.rmtree(out)
    argv = ["reproduce", "--seeds", str(seeds), "--jobs", str(jobs), "--out", str(out),
            "--quiet", *extra]
    load0, cpu0, sampler = os.getloadavg(), children_cpu(), LoadSampler()
    sampler.start()
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sim.cli", *argv], check=True)
    wall = time.perf_counter() - t0
    load = sampler.stop()
    cpu = children_cpu() - cpu0
    parts = _parts(out)
    other_cpu = max(cpu - parts["runs_cpu_s"], 0.0)
    return {"seeds": seeds, "jobs": jobs, "argv": argv, "wall_s": wall, "cpu_s": cpu,
            "other_cpu_s": other_cpu,
            "idle_estimate_s": parts["runs_cpu_s"] / jobs + other_cpu,
            "loadavg_before": list(load0), "loadavg_after": list(os.getloadavg()), **load,
            **parts}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1,5", help="comma list of seed counts (default 1,5)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--scratch", default="/tmp/vereniki-reproduce-timing",
                    help="where the campaigns are written (removed first)")
    ap.add_argument("--name", default="reproduce_timing", help="results file's name")
    ap.add_argument("extra", nargs="*", help="further reproduce options (after --)")
    a = ap.parse_args()
    machine = machine_info()
    rows = [measure(int(n), a.jobs, Path(a.scratch), a.extra) for n in a.seeds.split(",")]
    print(f"\nvereniki reproduce --jobs {a.jobs} on {machine['cpu']} ({machine['cores']} cores), "
          "cache warm")
    print(f"{'seeds':>5} {'runs':>5} {'wall [s]':>9} {'CPU [s]':>8} {'runs CPU [s]':>13} "
          f"{'other CPU [s]':>14} {'idle 2 cores [s]':>17} {'load mean/max':>14}")
    for r in rows:
        print(f"{r['seeds']:>5} {r['n_runs']:>5} {r['wall_s']:>9.1f} {r['cpu_s']:>8.1f} "
              f"{r['runs_cpu_s']:>13.1f} {r['other_cpu_s']:>14.1f} {r['idle_estimate_s']:>17.1f} "
              f"{r['load_mean']:>6.1f}/{r['load_max']:<6.1f}")
    for r in rows:
        print(f"\n{r['seeds']} seed(s), CPU of the runs by part:")
        for part, v in r["parts"].items():
            print(f"  {part:<26} {v['runs']:>4} runs {v['cpu_s']:>8.1f} s")
        print("  by controller: " + ", ".join(f"{c} {v['cpu_s']:.1f} s ({v['runs']})"
                                             for c, v in r["per_controller"].items()))
    table = [{"seeds": r["seeds"], "runs": r["n_runs"], "wall_s": round(r["wall_s"], 1),
              "cpu_s": round(r["cpu_s"], 1), "runs_cpu_s": round(r["runs_cpu_s"], 1),
              "idle_estimate_s": round(r["idle_estimate_s"], 1),
              "load_mean": round(r["load_mean"], 2), "load_max": round(r["load_max"], 2)}
             for r in rows]
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{a.name}.json"
    path.write_text(json.dumps({"machine": machine, "jobs": a.jobs, "rows": table,
                                "details": rows}, indent=1) + "\n")
    print(f"\nwritten to {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
