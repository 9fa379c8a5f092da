"""QP allocation and constrained Laguerre MPC against the paper's choices: metrics and solve times.

For each task (A, B), each condition (calm water, constant 0.5 m/s current against the task) and
each variant, one closed-loop run; the table gives E, G (psi in rad), PI, d_max, the share of
time a thrust command sits on J_max and a jet's angle rate on its bound, the controller's
median / max compute time per step (the whole ``step``: feedback, QP(s), allocation) and the
number of steps that fell back from a failed OSQP solve. The NMPC is included when it is
registered.

Not a test: nothing is asserted. The machine is shared (2 cores), so times are noisy; the
median is the robust figure. Prints the table and writes ``benchmarks/results/osqp_report.csv``
and ``.json`` (git-ignored).

Usage::

    python benchmarks/osqp_report.py                           # all variants, both tasks
    python benchmarks/osqp_report.py --tasks A --currents 0.5 --aggressiveness 2
    python benchmarks/osqp_report.py --variants lmpc,lmpc-constrained --t-final 200
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from ocp.registry import available_controllers  # noqa: E402
from sim import TASKS, simulate  # noqa: E402
from sim.environment import CalmWater, ConstantCurrent  # noqa: E402

# label -> (registry name, settings)
VARIANTS = {
    "mbpid": ("mbpid", {}),
    "mbpid+qp": ("mbpid", {"allocation": "qp"}),
    "bs": ("bs", {}),
    "bs+qp": ("bs", {"allocation": "qp"}),
    "lmpc": ("lmpc", {}),
    "lmpc+qp": ("lmpc+qp", {}),
    "lmpc-constrained": ("lmpc-constrained", {}),
    "lmpc-constrained+qp": ("lmpc-constrained", {"allocation": "qp"}),
    "nmpc": ("nmpc", {}),
}


def run(task: str, current: float, label: str, aggressiveness: float | None,
        t_final: float | None) -> dict:
    name, settings = VARIANTS[label]
    settings = dict(settings)
    if aggressiveness is not None:
        settings["aggressiveness"] = aggressiveness
    env = ConstantCurrent(current, TASKS[task].disturbance_direction) if current else CalmWater()
    t0 = time.perf_counter()
    res = simulate(task, name, controller_settings=settings, environment=env, t_final=t_final)
    wall = time.perf_counter() - t0
    m = res.metrics
    st = res.solve_time_s[np.isfinite(res.solve_time_s)] * 1e3
    return {
        "task": task, "current_m_s": current, "variant": label,
        "aggressiveness": aggressiveness if aggressiveness is not None else 1.0,
        "E_MJ": m["E_J"] / 1e6, "G_m_s": m["G"], "PI_W_m": m["PI"], "d_max_m": m["d_max_m"],
        "time_to_target_s": m["time_to_target_s"], "in_target_at_end": m["in_target_at_end"],
        "max_cmd_thrust_kN": m["max_commanded_thrust_N"] / 1e3,
        "thrust_cmd_on_bound_pct": 100 * float(np.max(m["thrust_command_on_bound_fraction"])),
        "rate_on_bound_pct": 100 * float(np.mean(m["angle_rate_on_bound_fraction"])),
        "step_median_ms": float(np.median(st)), "step_p99_ms": float(np.percentile(st, 99)),
        "step_max_ms": float(np.max(st)),
        "fallbacks": int(sum(s == "fallback" for s in res.status)),
        "failures": m["controller_failures"], "wall_s": wall,
    }


COLUMNS = [("task", "{}"), ("current_m_s", "{:.1f}"), ("variant", "{}"),
           ("E_MJ", "{:.2f}"), ("G_m_s", "{:.0f}"), ("PI_W_m", "{:.4g}"), ("d_max_m", "{:.1f}"),
           ("max_cmd_thrust_kN", "{:.1f}"), ("thrust_cmd_on_bound_pct", "{:.1f}"),
           ("rate_on_bound_pct", "{:.1f}"), ("step_median_ms", "{:.3f}"),
           ("step_max_ms", "{:.1f}"), ("fallbacks", "{}")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="A,B")
    ap.add_argument("--currents", default="0,0.5", help="current speeds [m/s], comma list")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--aggressiveness", type=float, default=None)
    ap.add_argument("--t-final", type=float, default=None)
    ap.add_argument("--out", default="benchmarks/results")
    args = ap.parse_args(argv)
    known = available_controllers()
    labels = [v for v in args.variants.split(",") if v]
    for v in labels:
        if v not in VARIANTS:
            raise SystemExit(f"unknown variant {v!r}; choose from {', '.join(VARIANTS)}")
    skipped = [v for v in labels if VARIANTS[v][0] not in known]
    if skipped:
        print(f"# not registered here, skipped: {', '.join(skipped)}")
    labels = [v for v in labels if v not in skipped]
    rows = []
    print(" | ".join(c for c, _ in COLUMNS))
    for task in args.tasks.split(","):
        for cur in (float(c) for c in args.currents.split(",")):
            for label in labels:
                r = run(task, cur, label, args.aggressiveness, args.t_final)
                rows.append(r)
                print(" | ".join(f.format(r[c]) for c, f in COLUMNS), flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "osqp_report" + (f"_agg{args.aggressiveness:g}" if args.aggressiveness else "")
    with open(out / f"{stem}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / f"{stem}.json").write_text(json.dumps(rows, indent=2))
    print(f"# written {out / stem}.csv and .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
