"""The planned sea's cost in a real-time NMPC run: its time-only parts row by row or as blocks.

A closed loop announces its sub-step times to the sea (:meth:`sim.environment.SeaEnvironment.plan`),
which then computes what depends on time alone for blocks of periods. The shipped way keeps
the angle-addition parts (:class:`sim.harmonics.Phasors`) and combines each period when it is
sampled; the other way, measured beside it, holds each block's waves' time factors and gusts'
cosines as whole (n, m, N) arrays (65 MB for 512 periods of 20 sub-steps and 200 waves), the
same numbers. Each variant runs ``vereniki run --task A --controller nmpc --t-final 600``'s
simulation (sea, GPS, seed 0) in its own fresh process after a 1 s run that loads the solvers,
alternately, ``--repeats`` times: the run's process CPU, the CPU inside the sea's ``sample``
and the page faults. Where memory is first touched costs what the machine's kernel makes it
cost (zeroing, transparent huge pages), which is why it is measured inside the run.

    python benchmarks/sea_plan.py [--repeats 5] [--out benchmarks/results/sea_plan.json]

Prints a table; writes the JSON (machine info, per variant every repeat and the least).
Exits 1 when a run failed, 2 on bad input. Not a test: nothing is asserted about time.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from model.validation import check_int  # noqa: E402
from sim.environment import SeaEnvironment  # noqa: E402
from sim.harmonics import Phasors  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.sea import GustyWind, IrregularWaves, combine_time_factors  # noqa: E402
from sim.study.engine.spec import RunSpec, execute  # noqa: E402

VARIANTS = ("row by row", "whole block")
SPEC = RunSpec(task="A", controller="nmpc", environment="sea", sensor="gps", seed=0,
               t_final=600.0)


def time_factors_whole(waves: IrregularWaves, times) -> np.ndarray:
    """Every row's time factors at once: an array (n, 2 m, 2 N)."""
    return combine_time_factors(*Phasors(waves.omega, waves.eps, times).all(), waves._av,
                                waves._aa)


def speed_whole(wind: GustyWind, times) -> np.ndarray:
    """Every row's wind speeds from one (n, m, N) array of cosines."""
    cos, _ = Phasors(2.0 * math.pi * wind.freq, wind.eps, times).all()
    return np.clip(wind.mean + cos @ wind.amp, 0.0, wind.cfg.wind_max)


def one(variant: str) -> dict:
    """The run in this process: its process CPU [s], the sea's and the page faults."""
    if variant == "whole block":
        IrregularWaves.time_factors_periods = time_factors_whole
        GustyWind.speed_periods = speed_whole
    sample, sea = SeaEnvironment.sample, [0.0]

    def timed(self, t, x):
        c0 = time.thread_time()
        W = sample(self, t, x)
        sea[0] += time.thread_time() - c0
        return W

    SeaEnvironment.sample = timed
    execute(SPEC.replace(t_final=1.0))                 # compiles and loads the solvers
    sea[0] = 0.0
    faults0, c0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.process_time()
    record, _ = execute(SPEC)
    return {"status": record["status"], "run_cpu_s": time.process_time() - c0,
            "sea_cpu_s": sea[0],
            "page_faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(HERE / "results" / "sea_plan.json"))
    ap.add_argument("--one", choices=VARIANTS, help=argparse.SUPPRESS)   # a child process
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one)))
        return 0
    try:
        check_int("--repeats", args.repeats, 1, 100)
    except ValueError as exc:
        print(exc)
        return 2
    runs = {v: [] for v in VARIANTS}
    load0 = loadavg()
    for r in range(args.repeats):
        for v in VARIANTS:
            out = subprocess.run([sys.executable, __file__, "--one", v], capture_output=True,
                                 text=True)
            if out.returncode != 0:
                print(f"{v}: the run's process failed: {out.stderr.strip().splitlines()[-1:]}")
                return 1
            run = json.loads(out.stdout.strip().splitlines()[-1])
            runs[v].append(run)
            print(f"repeat {r + 1}/{args.repeats} {v:12s} run {run['run_cpu_s']:.3f} s, sea "
                  f"{run['sea_cpu_s']:.3f} s, {run['page_faults']} page faults, "
                  f"{run['status']}", flush=True)
    print(f"\n{SPEC.t_final:g} s Task A NMPC run (sea, GPS, seed {SPEC.seed}), process CPU")
    print(f"{'variant':12s} {'run least / median [s]':>23s} {'sea least / median [s]':>23s} "
          f"{'page faults':>12s}")
    summary = {}
    for v in VARIANTS:
        def mid(key, rs=runs[v]):
            vals = sorted(r[key] for r in rs)
            return vals[0], vals[len(vals) // 2]
        (r0, r1), (s0, s1), (_, pf) = mid("run_cpu_s"), mid("sea_cpu_s"), mid("page_faults")
        summary[v] = {"run_cpu_least_s": r0, "run_cpu_median_s": r1, "sea_cpu_least_s": s0,
                      "sea_cpu_median_s": s1, "page_faults_median": pf}
        print(f"{v:12s} {r0:11.3f} / {r1:.3f} {s0:11.3f} / {s1:.3f} {pf:12d}")
    doc = {"machine": machine_info(), "loadavg": [load0, loadavg()],
           "command": "vereniki run --task A --controller nmpc --t-final 600 (sea, GPS, seed 0)",
           "repeats": args.repeats, "runs": runs, "summary": summary}
    write_json(doc, args.out)
    print(f"written {args.out}")
    failed = [v for v in VARIANTS for r in runs[v] if r["status"] != "ok"]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
