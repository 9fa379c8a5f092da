"""The jets' wear of the paper's controllers: azimuth travel, reversals, thrust variation.

Each row is one ``vereniki run`` (a child process, the defaults of the command: the realistic
sea, the GPS sensor, the shipped tunings, 600 s) of Tasks A and B with ``mbpid``, ``bs``,
``lmpc`` and ``nmpc`` (its default, the real-time mode, and ``--set mode=converged``). From
each run's time series (``.npz``) it computes :func:`sim.metrics.wear_metrics` over the whole
run and after a settling time (``--settle``, 100 s), and the time on the angle-rate bound
(:func:`sim.metrics.rate_on_bound_fraction`) and the reversals at other deadbands
(:data:`DEADBANDS`) over the same windows; E, G and PI (always of the whole run) are read from
the run's record.

Not a test: it prints a table and saves it, asserting nothing.

Usage::

    python benchmarks/wear_table.py                       # both tasks, seed 0, 600 s
    python benchmarks/wear_table.py --tasks A --seed 1 --settle 150

Results: ``benchmarks/results/wear_table.json`` (the runs' files in ``--out``, default a
temporary directory).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from model import VerenikiParams  # noqa: E402
from sim.io import machine_info  # noqa: E402
from sim.metrics import rate_on_bound_fraction, reversals, wear_metrics  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
#: Deadbands (shares of the rate bound) at which the reversals are also counted: how much the
#: count depends on :data:`sim.metrics.REVERSAL_DEADBAND`.
DEADBANDS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2)
#: Row name -> the ``vereniki run`` options of its controller.
ROWS = {"mbpid": ["--controller", "mbpid"], "lmpc": ["--controller", "lmpc"],
        "nmpc": ["--controller", "nmpc"],
        "nmpc-converged": ["--controller", "nmpc", "--set", "mode=converged"],
        "bs": ["--controller", "bs"]}



def run(task: str, row: str, seed: int, out: Path) -> tuple[dict, dict]:
    """One ``vereniki run``: its record's metrics and its time series."""
    stem = f"task{task}_{row}_s{seed}"
    cmd = [sys.executable, "-m", "sim.cli", "run", "--task", task, *ROWS[row], "--seed", str(seed),
           "--sensor", "gps", "--quiet", "--no-plots", "--out", str(out), "--name", stem,
           "--overwrite"]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    record = json.loads((out / f"{stem}.json").read_text())
    return record["metrics"], dict(np.load(out / f"{stem}.npz"))


def wear(series: dict, from_s: float, rate_max: float) -> dict:
    """The wear metrics and the time on the rate bound [%] over the window from ``from_s``."""
    t = series["t"]
    k = int(np.searchsorted(t, from_s - 1e-9))
    m = wear_metrics(t, series["x"], series["xdot"], rate_max, from_s)
    m["angle_rate_on_bound_pct"] = [100 * v for v in rate_on_bound_fraction(series["xdot"][k:],
                                                                             rate_max)]
    rate = series["xdot"][k:, 9:12]
    hours = (t[-1] - t[k]) / 3600.0
    m["reversals_total_per_h_by_deadband"] = {
        f"{share:g}": float(reversals(rate, share * rate_max).sum() / hours) for share in DEADBANDS}
    m["record_step_s"] = float(np.median(np.diff(t)))
    return m


def compact_json(doc: dict) -> str:
    """``doc`` as indented JSON with each list of numbers on one line."""
    return re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + " ".join(m.group(1).split()) + "]",
                  json.dumps(doc, indent=1))


def table(rows: list) -> str:
    jets = lambda v: "/".join(f"{x:.0f}" for x in v)          # noqa: E731
    lines = ["| task | controller | window | E [MJ] | G | PI | travel per jet [deg/h] | sum | "
             "range per jet [deg] | reversals per jet [1/h] | sum | thrust var. sum [kN/h] | "
             "on rate bound per jet [%] |", "|" + "---|" * 13]
    for r in rows:
        for name, w in r["windows"].items():
            lines.append(
                f"| {r['task']} | {r['controller']} | {name} | {r['E_J'] / 1e6:.2f} | "
                f"{r['G']:.0f} | {r['PI']:.3g} | {jets(w['azimuth_travel_deg_per_h'])} | "
                f"{w['azimuth_travel_total_deg_per_h']:.0f} | {jets(w['azimuth_range_deg'])} | "
                f"{jets(w['azimuth_reversals_per_h'])} | {w['azimuth_reversals_total_per_h']:.0f} | "
                f"{w['thrust_variation_total_kN_per_h']:.0f} | "
                + "/".join(f"{x:.1f}" for x in w["angle_rate_on_bound_pct"]) + " |")
    lines += ["", "E, G and PI: the whole run. Reversals summed over the jets [1/h] by deadband "
              "(share of the rate bound):", "",
              "| task | controller | window | " + " | ".join(f"{d:g}" for d in DEADBANDS) + " |",
              "|" + "---|" * (3 + len(DEADBANDS))]
    for r in rows:
        for name, w in r["windows"].items():
            lines.append(f"| {r['task']} | {r['controller']} | {name} | " + " | ".join(
                f"{v:.0f}" for v in w["reversals_total_per_h_by_deadband"].values()) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="A,B", help="comma list of tasks (default A,B)")
    ap.add_argument("--controllers", default=",".join(ROWS), help=f"rows, of {', '.join(ROWS)}")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--settle", type=float, default=100.0, help="settling time [s] (default 100)")
    ap.add_argument("--out", default=None, help="directory of the runs' files (default: temporary)")
    ap.add_argument("--results", default=str(RESULTS / "wear_table.json"))
    a = ap.parse_args(argv)
    rate_max = VerenikiParams().phi_rate_max
    doc = {"machine": machine_info(), "seed": a.seed,
           "settle_s": a.settle, "rate_max_rad_s": rate_max, "rows": []}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp)
        for task in a.tasks.split(","):
            for row in a.controllers.split(","):
                m, series = run(task, row, a.seed, out)
                doc["rows"].append({
                    "task": task, "controller": row, "options": ROWS[row],
                    **{k: m[k] for k in ("E_J", "G", "PI", "healthy", "controller_failures")},
                    "windows": {"whole run": wear(series, 0.0, rate_max),
                                f"t >= {a.settle:g} s": wear(series, a.settle, rate_max)}})
                print(f"  {task} {row} done", file=sys.stderr)
    print(table(doc["rows"]))
    Path(a.results).parent.mkdir(parents=True, exist_ok=True)
    Path(a.results).write_text(compact_json(doc) + "\n")
    print(f"\nsaved {a.results}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
