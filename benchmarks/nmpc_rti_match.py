"""Does the NMPC's real-time mode (``mode="rti"``) close the loop as the converged NMPC does?

In the realistic sea (the campaigns' environment and sensor), Tasks A and B
(B at the campaign's d_max-matched tuning, ``--b-aggressiveness``), 3 seeds, 600 s, E, G and
PI of ``mode="rti"`` must lie within 2 % of the converged NMPC's (``mode="converged"``, the
default fatrop). Every run goes through the campaign's own path
(:class:`sim.study.engine.spec.RunSpec` and :func:`sim.study.engine.spec.execute`), and so through the
generated solvers (``codegen=True``, the default; compiled once into the codegen cache).

Not a test: it prints and saves a table and asserts nothing. Per run it records the metrics,
the CPU time of the run (thread CPU, as the campaigns record it: on a shared machine the wall
time says little) and the failed steps.

Usage::

    python benchmarks/nmpc_rti_match.py                      # A and B, seeds 0-2, 600 s
    python benchmarks/nmpc_rti_match.py --seeds 1 --t-final 120   # a quick look
    python benchmarks/nmpc_rti_match.py --w-travel 6              # at a travel weight
    python benchmarks/nmpc_rti_match.py --rti-feedback predictor  # the sensitivity feedback

Results: ``benchmarks/results/nmpc_rti_match.json`` and ``.md`` (git-ignored), written after
every run (an interrupted run keeps what finished).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import PowerCurve  # noqa: E402
from sim.io import loadavg, machine_info  # noqa: E402
from sim.metrics import energy_by_window  # noqa: E402
from sim.sensors import DEFAULT_SENSOR  # noqa: E402
from sim.study.engine.campaign import DEFAULT_ENVIRONMENT, DEFAULT_ENVIRONMENT_CONFIG  # noqa: E402
from sim.study.engine.spec import RunSpec, execute, pairs  # noqa: E402

MODES = ("converged", "rti")
METRICS = ("E_J", "G", "PI")
TOLERANCE = 0.02

#: Where a run's E is split [s]: Task A enters its target circle in the first minute, and its
#: jets settle in the second (each run also gives its E by window, to see where two part).
WINDOW_EDGES_S = (0.0, 60.0, 120.0)


#: Task B's NMPC tuning in ``vereniki reproduce``: the aggressiveness its d_max = 13 m search
#: finds (``metrics.json`` ``tuning.B.nmpc``; 0.209 in the real-time mode at the shipped
#: horizon, ``nmpc_horizon.json``'s search).
B_AGGRESSIVENESS = 0.209


def spec(task: str, mode: str, seed: int, t_final: float | None,
         b_aggressiveness: float = B_AGGRESSIVENESS, extra: dict | None = None) -> RunSpec:
    """The campaign's run of the NMPC in ``mode`` (the campaigns' sea and sensor; Task B at
    the campaign's tuning; ``extra``: further NMPC settings)."""
    settings = {"mode": mode, **(extra or {})}
    if task == "B" and b_aggressiveness != 1.0:
        settings["aggressiveness"] = b_aggressiveness
    return RunSpec(task=task, controller="nmpc", settings=pairs(settings), seed=seed,
                   t_final=t_final, environment=DEFAULT_ENVIRONMENT,
                   environment_config=pairs(DEFAULT_ENVIRONMENT_CONFIG), sensor=DEFAULT_SENSOR)


def windows(t_final: float) -> list[float]:
    """Edges of the windows that E is split into [s]: the approach, the settling and the station
    keeping of Task A (``WINDOW_EDGES_S``, then the run's end)."""
    return [e for e in WINDOW_EDGES_S if e < t_final] + [t_final]


def run(task: str, mode: str, seed: int, t_final: float | None,
        b_aggressiveness: float = B_AGGRESSIVENESS, extra: dict | None = None) -> dict:
    """One run: its metrics, its E by window (:func:`windows`), CPU time [s] and failed
    steps."""
    record, series = execute(spec(task, mode, seed, t_final, b_aggressiveness, extra))
    if record["status"] == "failed":
        return {"status": "failed", "error": record["error"]}
    m = record["metrics"]
    row = {"status": record["status"], "failed_steps": record["failed_steps"],
           "cpu_s": record["run_cpu_time_s"], "wall_s": record["run_wall_time_s"],
           **{k: float(m[k]) for k in METRICS}, "error": record.get("error")}
    if series is not None:          # the campaigns' runs keep them (RunSpec.wants_series)
        t = np.asarray(series["t"], float)
        row["E_windows_s"] = windows(float(t[-1]))
        row["E_windows_J"] = energy_by_window(t, series["x"], PowerCurve(), row["E_windows_s"])
    return row


def compare(rows: dict) -> dict:
    """Relative differences of the real-time mode's metrics to the converged ones, per run, and
    their largest magnitudes per metric."""
    out, worst = {}, dict.fromkeys(METRICS, 0.0)
    for key, r in rows.items():
        c, t = r.get("converged"), r.get("rti")
        if not c or not t or "PI" not in c or "PI" not in t:
            continue
        out[key] = {k: (t[k] - c[k]) / abs(c[k]) if c[k] else float("nan") for k in METRICS}
        for k in METRICS:
            worst[k] = max(worst[k], abs(out[key][k]))
    return {"relative": out, "max_abs_relative": worst,
            "within_tolerance": bool(out) and all(v <= TOLERANCE for v in worst.values())}


def window_lines(runs: dict) -> list[str]:
    """The runs' E by window [MJ], the real-time mode's beside the converged one's."""
    rows = []
    for key, r in runs.items():
        c, t = r.get("converged") or {}, r.get("rti") or {}
        if "E_windows_J" not in c or "E_windows_J" not in t or c["E_windows_s"] != t["E_windows_s"]:
            continue
        edges = c["E_windows_s"]
        cells = [f"{ec / 1e6:.2f} / {et / 1e6:.2f} ({100 * (et - ec) / ec:+.1f} %)" if ec else
                 f"{ec / 1e6:.2f} / {et / 1e6:.2f}"
                 for ec, et in zip(c["E_windows_J"], t["E_windows_J"], strict=True)]
        rows.append((key, edges, cells))
    if not rows:
        return []
    edges = rows[0][1]
    head = [f"{lo:g}-{hi:g} s" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    lines = ["", "E by window [MJ], converged / rti:", "",
             "| task/seed | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    lines += [f"| {key} | " + " | ".join(cells) + " |" for key, e, cells in rows if e == edges]
    return lines


def markdown(doc: dict) -> str:
    lines = [f"NMPC real-time mode against converged, {doc['t_final_s']:g} s, realistic sea "
             f"({doc['environment']}, sensor {doc['sensor']}; Task B at aggressiveness "
             f"{doc.get('b_aggressiveness', 1.0):g}); CPU time of each run (thread "
             f"CPU), machine load average {doc['machine']['loadavg_start']} at the start.", "",
             "| task | seed | mode | E [MJ] | G | PI | CPU s | failed steps |",
             "|---|---|---|---|---|---|---|---|"]
    for key, r in doc["runs"].items():
        task, seed = key.split("/")
        for mode in MODES:
            e = r.get(mode)
            if not e:
                continue
            if e["status"] == "failed":
                lines.append(f"| {task} | {seed} | {mode} | failed: {e['error']} |||||")
                continue
            lines.append(f"| {task} | {seed} | {mode} | {e['E_J'] / 1e6:.3f} | {e['G']:.4g} | "
                         f"{e['PI']:.4g} | {e['cpu_s']:.2f} | {e['failed_steps']} |")
    cmp_ = doc.get("comparison") or {}
    if cmp_.get("relative"):
        lines += ["", "| task/seed | ΔE | ΔG | ΔPI |", "|---|---|---|---|"]
        for key, d in cmp_["relative"].items():
            lines.append(f"| {key} | " + " | ".join(f"{100 * d[k]:+.2f} %" for k in METRICS)
                         + " |")
        w = cmp_["max_abs_relative"]
        lines += ["", "Largest |difference|: " + ", ".join(f"{k} {100 * v:.2f} %"
                                                          for k, v in w.items())
                  + f" — {'within' if cmp_['within_tolerance'] else 'NOT within'} "
                  f"{100 * TOLERANCE:g} %."]
    lines += window_lines(doc["runs"])
    cpu = doc.get("cpu_per_run_s") or {}
    if cpu:
        lines += ["", "CPU time per run [s], mean over the runs: " + ", ".join(
            f"{m} {v:.2f}" for m, v in cpu.items())]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="A,B")
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..n-1 (default 3)")
    ap.add_argument("--t-final", type=float, default=None, help="run length [s] (default 600)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    ap.add_argument("--modes", default=",".join(MODES), help="modes to run (default both)")
    ap.add_argument("--keep", action="store_true",
                    help="keep the saved runs of the modes not run now (same length of run), "
                         "e.g. the converged ones after a change of the real-time mode alone")
    ap.add_argument("--b-aggressiveness", type=float, default=B_AGGRESSIVENESS,
                    help="Task B's NMPC aggressiveness (default %(default)s, the campaign's "
                         "d_max-matched tuning; 1 for the shipped one)")
    ap.add_argument("--w-travel", type=float, default=None,
                    help="the NMPC's w_travel (default the config's; written to "
                         "nmpc_rti_match_w_travel_<value>.json)")
    ap.add_argument("--rti-feedback", choices=("qp", "predictor"), default=None,
                    help="the real-time mode's rti_feedback (default the config's; written to "
                         "nmpc_rti_match_rti_feedback_<value>.json)")
    args = ap.parse_args(argv)
    extra = {} if args.w_travel is None else {"w_travel": args.w_travel}
    rti_extra = {} if args.rti_feedback is None else {"rti_feedback": args.rti_feedback}
    stem = ("nmpc_rti_match" + ("" if args.w_travel is None else f"_w_travel_{args.w_travel:g}")
            + ("" if args.rti_feedback is None else f"_rti_feedback_{args.rti_feedback}"))
    if not args.b_aggressiveness > 0:
        raise SystemExit("nmpc_rti_match: error: --b-aggressiveness must be > 0")
    modes = [m for m in args.modes.split(",") if m]
    if not modes or set(modes) - set(MODES):
        raise SystemExit(f"nmpc_rti_match: error: --modes={args.modes!r}; choose from {MODES}")
    tasks = [t for t in args.tasks.split(",") if t]
    if args.seeds < 1:
        raise SystemExit("nmpc_rti_match: error: --seeds must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"machine": machine_info(), "t_final_s": args.t_final or 600.0,
           "environment": DEFAULT_ENVIRONMENT, "sensor": DEFAULT_SENSOR,
           "tolerance": TOLERANCE, "b_aggressiveness": args.b_aggressiveness,
           "settings": extra, "rti_settings": rti_extra, "runs": {}}
    doc["machine"]["loadavg_start"] = loadavg()
    saved = out / f"{stem}.json"
    if args.keep and saved.is_file():
        old = json.loads(saved.read_text())
        if (old.get("t_final_s"), old.get("b_aggressiveness")) == (doc["t_final_s"],
                                                                  args.b_aggressiveness):
            doc["runs"] = {k: {m: r[m] for m in r if m not in modes}
                           for k, r in old.get("runs", {}).items()}
            doc["kept"] = {"modes": [m for m in MODES if m not in modes],
                           "from": old["machine"].get("date")}
    jobs = [(t, s, m) for t in tasks for s in range(args.seeds) for m in modes]
    for task, seed, mode in tqdm(jobs, desc="nmpc runs", file=sys.stderr):
        settings = {**extra, **(rti_extra if mode == "rti" else {})}
        doc["runs"].setdefault(f"{task}/{seed}", {})[mode] = run(task, mode, seed, args.t_final,
                                                                 args.b_aggressiveness, settings)
        doc["comparison"] = compare(doc["runs"])
        cpu = {m: [r[m]["cpu_s"] for r in doc["runs"].values() if "cpu_s" in r.get(m, {})]
               for m in MODES}
        doc["cpu_per_run_s"] = {m: sum(v) / len(v) for m, v in cpu.items() if v}
        doc["machine"]["loadavg_end"] = loadavg()
        saved.write_text(json.dumps(doc, indent=2))
        (out / f"{stem}.md").write_text(markdown(doc) + "\n")
    print(markdown(doc))
    print(f"written {saved} and {out / (stem + '.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
