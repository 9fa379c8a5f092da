"""Speed of the static capability: 36 directions x 4 cases (intact and each single
jet failure), the target being <= 10 s on the project's 2-core machine.

Measured side by side in one run: building the mean-load model (the sea's wave-velocity table
and the CasADi expressions), building the two IPOPT problems, the 144 solves of the direct
problem, the whole ``static_capability`` call, and (for scale) the bisection fallback on the
convex problem for a few directions. Both CPU time (``time.process_time``: what a shared
machine does not distort) and wall time are reported. Prints a table and writes
``benchmarks/results/capability_static.{json,md}``. Not a test: it asserts nothing about time.

    python benchmarks/capability_static.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from sim.io import all_versions, machine_info  # noqa: E402
from sim.study.capability import (  # noqa: E402
    CASES,
    DEFAULT_DIRECTIONS,
    CapabilityConfig,
    IntensityRelation,
    MeanLoads,
    StaticCapability,
    static_capability,
)
from sim.study.capability import loads as loads_module  # noqa: E402


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    relation = IntensityRelation.default()
    samples: dict[str, list] = {}

    def add(what, cpu, wall, n):
        samples.setdefault(what, []).append((cpu, wall, n))

    for _ in range(args.repeats):
        loads_module._sigma_table.cache_clear()        # a cold build each time
        loads, c, w = _timed(lambda: MeanLoads(relation))
        add("mean-load model (sigma_u table, CasADi)", c, w, 1)
        solver, c, w = _timed(lambda loads=loads: StaticCapability(loads))
        add("two IPOPT problems (nlpsol)", c, w, 1)
        n = len(DEFAULT_DIRECTIONS) * len(CASES)
        curves, c, w = _timed(lambda solver=solver: solver.curves(DEFAULT_DIRECTIONS, 0.8))
        add("144 direct solves (36 directions x 4 cases)", c, w, n)
        loads_module._sigma_table.cache_clear()
        _, c, w = _timed(lambda: static_capability(CapabilityConfig()))
        add("static_capability(CapabilityConfig()) total", c, w, n)
        few = DEFAULT_DIRECTIONS[::9]
        _, c, w = _timed(lambda solver=solver, few=few: [
            solver._bisect(math.radians(d), "intact", 0.8) for d in few])
        add(f"bisection fallback ({len(few)} directions, for scale)", c, w, len(few))

    rows, out = [], []
    for what, vals in samples.items():
        cpu = statistics.median(v[0] for v in vals)
        wall = statistics.median(v[1] for v in vals)
        n = vals[0][2]
        rows.append(f"| {what} | {cpu:.3f} | {wall:.3f} | {n} | {1e3 * cpu / n:.1f} |")
        out.append({"what": what, "cpu_s": cpu, "wall_s": wall, "solves": n,
                    "cpu_ms_per_solve": 1e3 * cpu / n})
    table = "\n".join(["| what | CPU [s] | wall [s] | solves | CPU ms/solve |",
                       "|---|---|---|---|---|", *rows])
    machine = machine_info()
    note = (f"median of {args.repeats}; target: the total <= 10 s "
            f"(36 directions x 4 cases); CPU = time.process_time")
    print(table)
    print(note)
    print(f"machine: {machine}")
    res_dir = Path(__file__).parent / "results"
    res_dir.mkdir(exist_ok=True)
    (res_dir / "capability_static.json").write_text(json.dumps(
        {"machine": machine, "versions": all_versions(), "repeats": args.repeats, "rows": out},
        indent=2))
    (res_dir / "capability_static.md").write_text(f"{table}\n\n{note}\n\nmachine: {machine}\n")


if __name__ == "__main__":
    main()
