"""Sizes of the default sea's forces on Vereniki at rest, next to the jets' capacity.

For each task and seed: a 600 s sample (sim.sea_forces.rest_forces) of the wind, wave and
current wrenches in {B} at the task's start pose; prints the mean push, RMS and peak of the force
magnitude and of the yaw moment per source (per seed, and the mean/max over seeds) and saves the
table as CSV, and the mean/max summary with the machine it ran on as
``benchmarks/results/disturbance_sizes.json``. Not a test: it asserts nothing.

    python benchmarks/disturbance_sizes.py [--seeds 10] [--out results/benchmarks]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import VerenikiParams  # noqa: E402
from sim.io import all_versions, machine_info  # noqa: E402
from sim.sea_forces import SOURCES, force_sizes, rest_forces  # noqa: E402

KEYS = ("F_push_mean_N", "F_rms_N", "F_peak_N", "N_rms_Nm", "N_peak_Nm")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--out", default="results/benchmarks")
    args = ap.parse_args(argv)
    params = VerenikiParams()
    machine = machine_info()
    rows = []
    for task in ("A", "B"):
        for seed in range(args.seeds):
            sizes = force_sizes(rest_forces(task, seed=seed, duration=args.duration))
            for src in SOURCES:
                rows.append({"task": task, "seed": seed, "source": src,
                             **{k: sizes[src][k] for k in KEYS}})
    print(f"default sea (sim.environment.SeaConfig()), platform at rest at the start pose, "
          f"{args.duration:g} s per seed, {args.seeds} seeds; forces in kN, moments in kN m")
    print(f"jet capacity 3 x {params.J_max / 1e3:g} kN = {params.jet_capacity / 1e3:g} kN")
    hdr = (f"{'task':<5}{'source':<9}{'push mean':>10}{'RMS |F|':>9}{'peak |F|':>15}"
           f"{'RMS |N|':>9}{'peak |N|':>15}")
    print(hdr)
    print(f"{'':<14}{'(mean)':>10}{'(mean)':>9}{'(mean / max)':>15}{'(mean)':>9}"
          f"{'(mean / max)':>15}")
    summary = []
    for task in ("A", "B"):
        for src in SOURCES:
            sel = [r for r in rows if r["task"] == task and r["source"] == src]
            col = {k: np.array([r[k] for r in sel]) for k in KEYS}
            summary.append({"task": task, "source": src,
                            **{f"{k}_mean": float(col[k].mean()) for k in KEYS},
                            **{f"{k}_max": float(col[k].max()) for k in KEYS}})
            print(f"{task:<5}{src:<9}{col['F_push_mean_N'].mean() / 1e3:10.2f}"
                  f"{col['F_rms_N'].mean() / 1e3:9.2f}"
                  f"{col['F_peak_N'].mean() / 1e3:8.1f} / {col['F_peak_N'].max() / 1e3:5.1f}"
                  f"{col['N_rms_Nm'].mean() / 1e3:9.1f}"
                  f"{col['N_peak_Nm'].mean() / 1e3:8.0f} / {col['N_peak_Nm'].max() / 1e3:5.0f}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "disturbance_sizes.csv"
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    res = Path(__file__).parent / "results" / "disturbance_sizes.json"
    res.parent.mkdir(exist_ok=True)
    res.write_text(json.dumps({
        "machine": machine, "versions": all_versions(), "seeds": args.seeds,
        "duration_s": args.duration, "jet_capacity_N": params.jet_capacity,
        "rows": summary}, indent=2))
    print(f"written {path} and {res}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
