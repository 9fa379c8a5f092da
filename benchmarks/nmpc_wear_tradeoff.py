"""The NMPC's azimuth travel against its PI: the trade-off of its travel weight ``w_travel``.

For each weight (0 leaves the term out) the NMPC runs Tasks A and B in the realistic sea (the
campaigns' environment, the GPS sensor, the shipped tunings, the tasks' 600 s) on seeds 0..n-1,
through the campaign's own path (:func:`sim.study.engine.spec.execute`, generated solvers), and
the Laguerre MPC (``lmpc``) alongside. Per task it reports the means over the seeds of the
summed azimuth travel [deg/h] (over the whole run, as ``metrics.json`` has it, and after
``--settle`` s), of E, G and PI, and the ratios of the travel to the Laguerre MPC's and of the
PI to the NMPC's at weight 0.

The weight is a runtime input of the OCP Function: one compiled solver serves every weight.

Not a test: it prints a table and saves it, asserting nothing.

Usage::

    python benchmarks/nmpc_wear_tradeoff.py                         # rti, weights 0,2,4,6
    python benchmarks/nmpc_wear_tradeoff.py --modes converged --weights 0,6 --jobs 1 \
        --results benchmarks/results/nmpc_wear_tradeoff_converged.json
    python benchmarks/nmpc_wear_tradeoff.py --weights 0,0.3,1,3,10 --smoothing 0.01 \
        --results benchmarks/results/nmpc_wear_tradeoff_smoothing_0.01.json
    python benchmarks/nmpc_wear_tradeoff.py --quick                 # 1 seed, weights 0,1,3

Results: ``benchmarks/results/nmpc_wear_tradeoff.json``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.io import loadavg, machine_info  # noqa: E402
from sim.sensors import DEFAULT_SENSOR  # noqa: E402
from sim.study.engine.campaign import DEFAULT_ENVIRONMENT, DEFAULT_ENVIRONMENT_CONFIG  # noqa: E402
from sim.study.engine.spec import RunSpec, execute, pairs  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
METRICS = ("E_J", "G", "PI", "azimuth_travel_total_deg_per_h")


def spec(task: str, controller: str, settings: dict, seed: int, t_final) -> RunSpec:
    """The campaign's run of ``controller`` in the realistic sea."""
    return RunSpec(task=task, controller=controller, settings=pairs(settings), seed=seed,
                   t_final=t_final, environment=DEFAULT_ENVIRONMENT,
                   environment_config=pairs(DEFAULT_ENVIRONMENT_CONFIG), sensor=DEFAULT_SENSOR)


def run(task: str, controller: str, settings: dict, seed: int, t_final, settle: float) -> dict:
    """One run: its E, G, PI, summed travel (whole run and after ``settle``), failed steps."""
    record, series = execute(spec(task, controller, settings, seed, t_final))
    if record["status"] == "failed":
        return {"status": "failed", "error": record["error"]}
    m = record["metrics"]
    out = {"status": record["status"], "failed_steps": record["failed_steps"],
           "cpu_s": record["run_cpu_time_s"], **{k: float(m[k]) for k in METRICS}}
    if series is not None and series["t"][-1] > settle:
        t, phi = series["t"].astype(float), series["x"][:, 9:12].astype(float)
        k = int(np.searchsorted(t, settle - 1e-9))
        hours = (t[-1] - t[k]) / 3600.0
        out["travel_settled_deg_per_h"] = float(np.degrees(np.abs(np.diff(phi[k:], axis=0)).sum())
                                                / hours)
    return out


def _mean(rows: list, key: str) -> float:
    vals = [r[key] for r in rows if key in r]
    return float(np.mean(vals)) if vals else float("nan")


def summarise(doc: dict) -> list:
    """Per task, mode and weight: the means over the seeds and the ratios."""
    out = []
    for task in doc["tasks"]:
        ref = [r for r in doc["runs"] if r["task"] == task and r["controller"] == "lmpc"]
        lm = {k: _mean(ref, k) for k in (*METRICS, "travel_settled_deg_per_h")}
        out.append({"task": task, "controller": "lmpc", "mode": "", "w_travel": None, **lm,
                    "travel_ratio_lmpc": 1.0, "travel_settled_ratio_lmpc": 1.0})
        for mode in doc["modes"]:
            base = None
            for w in doc["weights"]:
                rows = [r for r in doc["runs"] if r["task"] == task and r["controller"] == "nmpc"
                        and r["mode"] == mode and r["w_travel"] == w]
                s = {k: _mean(rows, k) for k in (*METRICS, "travel_settled_deg_per_h")}
                base = s if w == 0 else base
                out.append({
                    "task": task, "controller": "nmpc", "mode": mode, "w_travel": w, **s,
                    "failed_steps": int(sum(r.get("failed_steps") or 0 for r in rows)),
                    "travel_ratio_lmpc": s["azimuth_travel_total_deg_per_h"]
                    / lm["azimuth_travel_total_deg_per_h"],
                    "travel_settled_ratio_lmpc": s["travel_settled_deg_per_h"]
                    / lm["travel_settled_deg_per_h"],
                    "PI_ratio_w0": s["PI"] / base["PI"] if base else float("nan"),
                    "PI_ratio_lmpc": s["PI"] / lm["PI"]})
    return out


def table(summary: list, settle: float) -> str:
    lines = [f"| task | controller | mode | w_travel | travel [deg/h] | after {settle:g} s | "
             "ratio to lmpc | after | E [MJ] | G [m s] | PI [W m] | PI / w=0 | PI / lmpc | "
             "failed steps |", "|" + "---|" * 14]
    for r in summary:
        w = "" if r["w_travel"] is None else f"{r['w_travel']:g}"
        lines.append(
            f"| {r['task']} | {r['controller']} | {r['mode']} | {w} | "
            f"{r['azimuth_travel_total_deg_per_h']:.0f} | {r['travel_settled_deg_per_h']:.0f} | "
            f"{r['travel_ratio_lmpc']:.2f} | {r['travel_settled_ratio_lmpc']:.2f} | "
            f"{r['E_J'] / 1e6:.2f} | {r['G']:.0f} | {r['PI']:.4g} | "
            f"{r.get('PI_ratio_w0', 1.0):.3f} | {r.get('PI_ratio_lmpc', 1.0):.3f} | "
            f"{r.get('failed_steps', '')} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="A,B")
    ap.add_argument("--weights", default="0,2,4,6", help="w_travel values [1/(rad s)]")
    ap.add_argument("--modes", default="rti", help="NMPC modes: rti (the studies'), converged "
                    "(vereniki run's default)")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..n-1 (default 3)")
    ap.add_argument("--t-final", type=float, default=None, help="run length [s] (default 600)")
    ap.add_argument("--settle", type=float, default=100.0, help="settling time [s] (default 100)")
    ap.add_argument("--smoothing", type=float, default=None,
                    help="travel_smoothing [rad] of every NMPC run (default the config's)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel runs (default 2)")
    ap.add_argument("--quick", action="store_true", help="1 seed, weights 0,1,3")
    ap.add_argument("--results", default=str(RESULTS / "nmpc_wear_tradeoff.json"))
    a = ap.parse_args(argv)
    if a.quick:
        a.seeds, a.weights = 1, "0,1,3"
    weights = [float(w) for w in a.weights.split(",") if w]
    if 0.0 not in weights or any(w < 0 for w in weights):
        raise SystemExit("nmpc_wear_tradeoff: error: --weights must be >= 0 and include 0")
    modes, tasks = a.modes.split(","), a.tasks.split(",")
    doc = {"machine": machine_info(), "t_final_s": a.t_final or 600.0, "settle_s": a.settle,
           "environment": DEFAULT_ENVIRONMENT, "sensor": DEFAULT_SENSOR, "seeds": a.seeds,
           "tasks": tasks, "modes": modes, "travel_smoothing_rad": a.smoothing, "weights": weights,
           "runs": []}
    doc["machine"]["loadavg_start"] = loadavg()
    jobs = [dict(task=t, controller="lmpc", mode="", w_travel=None, seed=s)
            for t in tasks for s in range(a.seeds)]
    jobs += [dict(task=t, controller="nmpc", mode=m, w_travel=w, seed=s)
             for m in modes for w in weights for t in tasks for s in range(a.seeds)]
    for m in modes:          # compile (or load) the solvers once, before the workers fork
        run("A", "nmpc", {"mode": m}, 0, 2.0, 0.0)

    def args(j):
        settings = {} if j["controller"] == "lmpc" else {"mode": j["mode"],
                                                         "w_travel": j["w_travel"]}
        if a.smoothing is not None and j["controller"] == "nmpc":
            settings["travel_smoothing"] = a.smoothing
        return j["task"], j["controller"], settings, j["seed"], a.t_final, a.settle

    ctx = mp.get_context("fork")
    with cf.ProcessPoolExecutor(max_workers=a.jobs, mp_context=ctx) as pool:
        futures = {pool.submit(run, *args(j)): j for j in jobs}
        for fut in cf.as_completed(futures):
            j = futures[fut]
            doc["runs"].append({**j, **fut.result()})
            print(f"  {j['task']} {j['controller']} {j['mode']} w={j['w_travel']} "
                  f"seed {j['seed']} done", file=sys.stderr)
    doc["runs"].sort(key=lambda r: (r["task"], r["controller"], r["mode"], r["w_travel"] or 0,
                                    r["seed"]))
    doc["machine"]["loadavg_end"] = loadavg()
    doc["summary"] = summarise(doc)
    doc = {k: doc[k] for k in ("machine", "summary", *[k for k in doc if k not in
                                                         ("machine", "summary")])}
    print(table(doc["summary"], a.settle))
    Path(a.results).parent.mkdir(parents=True, exist_ok=True)
    Path(a.results).write_text(json.dumps(doc, indent=1) + "\n")
    print(f"\nsaved {a.results}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
