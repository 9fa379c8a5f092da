"""Wall time of ``vereniki reproduce`` with 1 job and with N jobs, and the cost per run.

Run ``python benchmarks/campaign_timing.py [--quick] [--jobs 1,2] [--out DIR]``. Each setting runs
the whole campaign from scratch into its own directory (no resume), then the script prints a table
(wall time of the campaign, of the report and figures, runs, speed-up) and the mean and max
wall time of one run per controller (from the run records), and writes them as JSON to
``benchmarks/results/campaign_timing.json`` (git-ignored). With ``--estimate-full`` it also
scales the per-run timings of a quick campaign to the full one (T = 600 s, all masses) for
machines where the full run is too long to measure. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from sim.cli import build_parser, campaign_config  # noqa: E402
from sim.study import STUDIES, run_campaign  # noqa: E402
from sim.study.report import build_report  # noqa: E402

#: The studies of the paper's evaluation (Sec. V): ``reproduce`` without the parasitic-thrust
#: study.
PAPER_STUDIES = ("performance", "parasitic", "robustness")


def _run(argv: list[str], out: Path, jobs: int, studies: tuple | None = None) -> dict:
    args = build_parser().parse_args(argv + ["--jobs", str(jobs), "--out", str(out)])
    cfg = campaign_config(args, "reproduce")
    if studies:                 # e.g. the paper's evaluation without the studies added later
        cfg = dataclasses.replace(cfg, studies=studies)
    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = run_campaign(cfg, out, jobs=jobs, progress=True)
    t1 = time.perf_counter()
    build_report(res, "reproduce", argv=argv, jobs=jobs)
    t2 = time.perf_counter()
    per, cpu = {}, {}
    for rec in res.records.values():
        per.setdefault(rec["spec"]["controller"], []).append(rec.get("run_wall_time_s") or 0.0)
        cpu.setdefault(rec["spec"]["controller"], []).append(rec.get("run_cpu_time_s") or 0.0)
    return {"jobs": jobs, "campaign_s": t1 - t0, "report_s": t2 - t1, "total_s": t2 - t0,
            "runs": len(res.records), "failed": sum(r["status"] == "failed"
                                                    for r in res.records.values()),
            "per_run_s": {c: {"n": len(v), "mean": sum(v) / len(v), "max": max(v),
                              "cpu_mean": sum(cpu[c]) / len(v), "cpu_sum": sum(cpu[c])}
                          for c, v in sorted(per.items())},
            "cpu_s": sum(sum(v) for v in cpu.values()),
            "load_after": os.getloadavg()[0],
            "t_final": cfg.t_final, "seeds": cfg.seeds, "masses": list(cfg.mass_increases),
            "studies": list(cfg.studies)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="time `reproduce --quick`")
    ap.add_argument("--jobs", default="1,2", help="comma list of job counts (default 1,2)")
    ap.add_argument("--out", default="benchmarks/results/campaign", help="scratch directory")
    ap.add_argument("--estimate-full", action="store_true",
                    help="scale the quick per-run timings to the full campaign")
    ap.add_argument("--studies", default="",
                    help="comma list of the campaign's studies (default all of reproduce's), "
                         f"from {', '.join(STUDIES)}; e.g. {','.join(PAPER_STUDIES)} for the "
                         "paper's evaluation alone")
    ap.add_argument("extra", nargs="*", help="further reproduce options (after --)")
    a = ap.parse_args()
    studies = tuple(filter(None, a.studies.split(",")))
    if set(studies) - set(STUDIES):
        raise SystemExit(f"campaign_timing: error: --studies={a.studies!r}; choose from "
                         f"{', '.join(STUDIES)}")
    argv = ["reproduce"] + (["--quick"] if a.quick else []) + a.extra
    rows = [_run(argv, Path(a.out) / f"jobs{j}", int(j), studies) for j in a.jobs.split(",")]
    base = rows[0]["total_s"]
    print(f"\nvereniki {' '.join(argv)} (studies {', '.join(rows[0]['studies'])}) on "
          f"{os.cpu_count()} cores "
          f"(load average at the end: {os.getloadavg()[0]:.1f})")
    print(f"{'jobs':>4} {'runs':>5} {'campaign [s]':>13} {'report [s]':>11} {'total [s]':>10} "
          f"{'speed-up':>9} {'CPU of runs [s]':>16} {'load after':>11}")
    for r in rows:
        print(f"{r['jobs']:>4} {r['runs']:>5} {r['campaign_s']:>13.1f} {r['report_s']:>11.1f} "
              f"{r['total_s']:>10.1f} {base / r['total_s']:>9.2f} {r['cpu_s']:>16.1f} "
              f"{r['load_after']:>11.1f}")
    print("\none run (1-job campaign) per controller, wall and CPU time:")
    for c, v in rows[0]["per_run_s"].items():
        print(f"  {c:<18} n={v['n']:<3} wall mean {v['mean']:6.2f} s  max {v['max']:6.2f} s  "
              f"CPU mean {v['cpu_mean']:6.2f} s")
    print(f"  CPU of all runs {rows[0]['cpu_s']:.0f} s: on 2 idle cores the campaign needs about "
          f"{rows[0]['cpu_s'] / 2:.0f} s plus the report (the machine is shared: wall times above "
          "include other users' load)")
    est = None
    if a.estimate_full:
        # the full campaign: T = 600 s (x 600/T per run), 6 masses, the same search length
        r0 = rows[0]
        scale_t = 600.0 / (r0["t_final"] or 600.0)
        full_masses = 6
        n_quick_masses = len(r0["masses"])
        total = 0.0
        for v in r0["per_run_s"].values():
            # runs per controller grow with the extra masses (5 extra instead of len-1 per task)
            n_full = v["n"] + 2 * (full_masses - n_quick_masses)
            total += n_full * v["mean"] * scale_t
        est = {"cpu_s_full_estimate": total, "wall_s_2_jobs_estimate": total / 2}
        print(f"\nestimated full campaign: {total:.0f} s of run time on one core, "
              f"~{total / 2:.0f} s with 2 jobs (+ report)")
    out = Path("benchmarks/results")
    out.mkdir(parents=True, exist_ok=True)
    (out / "campaign_timing.json").write_text(json.dumps(
        {"argv": argv, "rows": rows, "estimate": est, "cpu_count": os.cpu_count()}, indent=1))
    print(f"\nwritten to {out / 'campaign_timing.json'}", file=sys.stderr)


if __name__ == "__main__":
    main()
