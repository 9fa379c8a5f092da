"""The NMPC's dynamic capability as a user runs it, timed: the full analysis (36 directions x 4
cases, its real-time mode) and the failure-transient limits at 4 directions next to the Laguerre
MPC's.

Usage::

    python benchmarks/capability_nmpc.py warm        # compile the NMPC's solvers of every case
    python benchmarks/capability_nmpc.py full        # vereniki capability --dynamic --controller nmpc
    python benchmarks/capability_nmpc.py transient   # 4 directions, --quick, nmpc and lmpc
    python benchmarks/capability_nmpc.py full --directions 0,90,180,270   # a feasibility run
    python benchmarks/capability_nmpc.py rti --directions 0,90   # real-time against converged
    python benchmarks/capability_nmpc.py starts      # the searches' two starts, lmpc --quick

Each part runs the command line (``python -m sim.cli capability ...``) in a child process with
``--jobs 2`` (default) into ``--out`` (default ``results/capability-nmpc-bench/<part>``,
never committed) and records: the exact command, its wall time, the CPU time of the whole
process tree (the command and its workers, ``RUSAGE_CHILDREN``), the runs' own CPU time as
``capability.json`` gives it, the load average before and after and its mean over the run
(sampled every 15 s: the machine may be shared), and per case and direction the limits with the
DP numbers. ``warm`` is a 1-direction analysis of 100 s runs: it compiles (or finds in the
cache) every solver the analysis needs, so that ``full`` measures the analysis, not the C
compiler. ``starts`` runs one analysis (``--starts-controller``, default the Laguerre MPC,
36 directions, the quick runs) with ``--search-start neighbour`` and then ``static``: runs per
search, time, and the largest difference of a limit. ``rti`` runs the limit's run and the
failing probe above it again with the converged NMPC: does the real-time mode give the same
verdict at the limit? ``--timeout MIN`` stops a
run that takes longer (its own Ctrl-C) and records what it finished instead: the runs in its
store and, replaying its plan on that store, the limit of every search that finished (the
analysis queues the searches direction by direction, so these are whole directions) and their
rate.

Results: ``benchmarks/results/capability_nmpc.json`` (``warm``, ``full``, ``rti_check``) and
``benchmarks/results/capability_transient.json`` (``transient``), with the machine's info; each
part replaces its own entry. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from process_timing import LoadSampler, children_cpu  # noqa: E402

from model import VerenikiParams  # noqa: E402
from ocp.nmpc.config import NMPCConfig  # noqa: E402
from sim.cli.capability import capability_config, capability_options  # noqa: E402
from sim.io import loadavg, machine_info  # noqa: E402
from sim.study.capability import CapabilityConfig  # noqa: E402
from sim.study.capability.dynamic import TASK, DynamicPlan, SearchSettings, capability_spec  # noqa: E402
from sim.study.capability.footprint import Footprint, judge  # noqa: E402
from sim.study.capability.report import build_document, settings_entry, static_entry  # noqa: E402
from sim.study.capability.run import static_capability, write_outputs  # noqa: E402
from sim.study.engine.schedule import RunQueue  # noqa: E402
from sim.study.engine.spec import execute  # noqa: E402
from sim.study.engine.store import RunStore  # noqa: E402
from sim.tasks import get_task  # noqa: E402

RESULTS = Path("benchmarks/results")
DIRECTIONS_4 = "0,90,180,270"
FAILURES = "jet_A_failed,jet_B_failed,jet_C_failed"
#: The transient's peak radius after the failure in a run's record (sim.transient).
PEAK = "peak_radius_after_failure_m"


def nmpc_cost() -> dict:
    """The NMPC's default cost weights (which NMPC the numbers are of)."""
    return dataclasses.asdict(NMPCConfig().cost)


def timed(args: list, timeout_s: float | None = None) -> dict:
    """Run ``python -m sim.cli capability ARGS``: wall, process-tree CPU, load, exit code."""
    cmd = [sys.executable, "-m", "sim.cli", "capability", *args]
    load0, cpu0, t0 = loadavg(), children_cpu(), time.perf_counter()
    sampler = LoadSampler(every=15.0)
    sampler.start()
    proc = subprocess.Popen(cmd, start_new_session=True)
    try:
        code, finished = proc.wait(timeout=timeout_s), True
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)     # the command's own Ctrl-C: it stops its workers
        try:
            code = proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            code = proc.wait()
        finished = False
    wall = time.perf_counter() - t0
    load = sampler.stop()
    return {"command": "vereniki capability " + " ".join(args), "exit_code": code,
            "finished": finished, "wall_s": wall, "cpu_process_tree_s": children_cpu() - cpu0,
            "loadavg_before": load0, "loadavg_after": loadavg(),
            "load_1min_mean_during": load["load_mean"], "load_1min_max_during": load["load_max"]}


def summary(out: Path) -> dict:
    """Limits, DP numbers and the analysis' own counts from ``out/capability.json``."""
    doc = json.loads((out / "capability.json").read_text())
    res = {"static_dnv_numbers": doc["static"]["dnv_numbers"], "controllers": {}}
    for name, e in doc["dynamic"].items():
        searches = sum(len(c["limit_wind_speed_m_s"]) for c in e["cases"].values())
        res["controllers"][name] = {
            "dnv_numbers": e.get("dnv_numbers"), "directions_deg": e["directions_deg"],
            "limit_wind_speed_m_s": {c: v["limit_wind_speed_m_s"] for c, v in e["cases"].items()},
            "dp_number": {c: v["dp_number"] for c, v in e["cases"].items()},
            "unavailable": e.get("unavailable", {}), "searches": searches,
            "search_start": e["search"].get("start", "static"),
            "runs_per_search": len(e["runs"]) / searches if searches else None,
            "runs": len(e["runs"]), "executed_runs": e.get("executed_runs"),
            "unhealthy_runs": e.get("unhealthy_runs"), "runs_cpu_s": e.get("runs_cpu_time_s"),
            "dynamic_wall_s": e.get("wall_time_s"),
            "transient_peak_radius_m": _peaks(e)}
    return res


def _peaks(entry: dict) -> dict | None:
    """Case -> per direction the peak radius after the failure of the limit's run, where the
    runs carry the transient's metrics."""
    runs = [r for r in entry["runs"] if r.get(PEAK) is not None]
    if not runs:
        return None
    out = {}
    for case, c in entry["cases"].items():
        at = []
        for d, v in zip(entry["directions_deg"], c["limit_wind_speed_m_s"], strict=True):
            hit = [r[PEAK] for r in runs if r["case"] == case
                   and r["direction_deg"] == d and abs(r["wind_speed_m_s"] - v) < 1e-9]
            at.append(max(hit) if hit else None)
        out[case] = at
    return out


def store_count(out: Path) -> dict:
    """Finished runs in a store (for a run that was stopped)."""
    recs = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")] if (
        out / "runs").is_dir() else []
    return {"runs_in_store": len(recs), "runs_ok": sum(r.get("status") == "ok" for r in recs),
            "runs_cpu_s": sum(float(r.get("run_cpu_time_s") or 0.0) for r in recs)}


def finished_searches(args: list, out: Path) -> dict:
    """The searches a stopped analysis finished: its plan replayed on its store (nothing runs;
    each search advances as far as its stored runs take it). Per controller and case the limit
    per direction, ``None`` where the search did not finish."""
    p = argparse.ArgumentParser()
    capability_options(p)
    cfg = capability_config(p.parse_args(args))
    queue = RunQueue(RunStore(out), resume=True)
    plan = DynamicPlan(cfg, static_capability(cfg).curves, queue, SearchSettings())
    for name in cfg.controllers:
        plan.add(name, cfg.cases)
    queue.deliver()
    res = {}
    for name, r in plan.results.items():
        # a neighbour start has not begun the directions after the last one finished
        lim = {c: [r.searches[(c, d)].limit if (c, d) in r.searches and r.searches[(c, d)].done
                   else None for d in cfg.directions_deg] for c in r.settings}
        res[name] = {"directions_deg": list(cfg.directions_deg), "limit_wind_speed_m_s": lim,
                     "searches_finished": sum(v is not None for x in lim.values() for v in x),
                     "searches": len(cfg.directions_deg) * len(r.settings)}
    done = tuple(d for d in cfg.directions_deg
                 if all((c, d) in r.searches and r.searches[(c, d)].done
                        for r in plan.results.values() for c in r.settings))
    if done:
        res["finished_analysis"] = str(write_finished(cfg, plan, done, out / "finished"))
    return {"partial": res}


def write_finished(cfg, plan: DynamicPlan, done: tuple, out: Path) -> Path:
    """The directions whose every search finished as an analysis of its own (``capability.json``,
    ``capability.md``, the static polar plot), so that ``--compare`` can draw them. Its static
    section is solved again on those directions (the same limits to the solver's tolerance)."""
    sub = dataclasses.replace(cfg, directions_deg=done)
    static = static_capability(sub)
    dynamic = {}
    for name, r in plan.results.items():
        r.directions_deg = done
        r.runs = [x for x in r.runs if x["direction_deg"] in done]
        dynamic[name] = {**r.entry(plan.relation, plan.search), "footprint": cfg.footprint()}
    doc = build_document(settings_entry(sub, plan.relation, VerenikiParams().J_max),
                         static_entry(static.curves, static.worst, static.worst_case,
                                      static.cpu_time_s), dynamic, "capability (finished part)")
    out.mkdir(parents=True, exist_ok=True)
    write_outputs(doc, static, out, cfg.utilisation_limit, cfg.convention)
    return out


def part(args: list, out: Path, timeout_s: float | None) -> dict:
    row = timed([*args, "--out", str(out)], timeout_s)
    if row["finished"] and row["exit_code"] in (0, 1):
        row.update(summary(out))
    else:
        row.update(store_count(out))
        row.update(finished_searches(args, out))
    return row


def save(name: str, key: str, row: dict) -> Path:
    """Replace ``key`` in ``benchmarks/results/<name>.json``, with the machine's info and the
    NMPC's cost weights."""
    path = RESULTS / f"{name}.json"
    doc = json.loads(path.read_text()) if path.is_file() else {}
    doc[key] = {**row, "nmpc_cost": nmpc_cost()}
    doc["machine"] = {**row["machine"], "loadavg_end": row["loadavg_after"]}
    RESULTS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path


def report(key: str, row: dict) -> None:
    print(f"\n{key}: {row['command']}")
    print(f"  exit {row['exit_code']}{'' if row['finished'] else ' (stopped at the timeout)'}, "
          f"wall {row['wall_s'] / 60:.1f} min, CPU of the process tree "
          f"{row['cpu_process_tree_s'] / 60:.1f} min, load {row['loadavg_before'][0]:.2f} -> "
          f"{row['loadavg_after'][0]:.2f} (mean {row['load_1min_mean_during'] or 0:.2f})")
    for name, c in row.get("controllers", {}).items():
        n = c["dnv_numbers"]
        print(f"  {name}: (A,B,C,D) = ({n['A']},{n['B']},{n['C']},{n['D']}); {c['searches']} "
              f"searches, {c['runs']} runs, {c['runs_cpu_s']:.0f} s CPU in the runs, "
              f"{c['searches'] / (row['wall_s'] / 60):.2f} cases per minute")
        for case, v in c["limit_wind_speed_m_s"].items():
            print(f"    {case:>13}: " + " ".join(f"{x:5.2f}" for x in v))
    if "runs_in_store" in row:
        print(f"  {row['runs_in_store']} runs finished ({row['runs_in_store'] / (row['wall_s'] / 60):.1f}"
              " per minute)")
    for name, c in row.get("partial", {}).items():
        if name == "finished_analysis":
            print(f"  the finished directions as an analysis: {c}")
            continue
        print(f"  {name}: {c['searches_finished']} of {c['searches']} searches finished "
              f"({c['searches_finished'] / (row['wall_s'] / 60):.2f} cases per minute)")


def rti_check(analysis: Path, directions) -> dict:
    """The real-time mode's verdicts at the limit against the converged NMPC's: per direction
    (intact) the limit's run and the nearest failing probe above it, run again with
    ``mode="converged"`` in the same sea (the default settings of ``vereniki capability``)."""
    doc = json.loads((analysis / "capability.json").read_text())
    entry = doc["dynamic"]["nmpc"]
    cfg = CapabilityConfig(dynamic=True, controllers=("nmpc",))
    fp = Footprint.from_config(cfg)
    target = get_task(TASK).eta_target
    rows = []
    for d in directions:
        runs = [r for r in entry["runs"] if r["case"] == "intact" and r["direction_deg"] == d]
        held = [r for r in runs if r["passed"]]
        above = [r for r in runs if not r["passed"] and held
                 and r["wind_speed_m_s"] > max(h["wind_speed_m_s"] for h in held)]
        picks = ([max(held, key=lambda r: r["wind_speed_m_s"])] if held else []) + (
            [min(above, key=lambda r: r["wind_speed_m_s"])] if above else [])
        for r in picks:
            spec = capability_spec(cfg, "nmpc", "intact", d, r["wind_speed_m_s"],
                                   {"mode": "converged"})
            rec, series = execute(spec)
            conv = judge(series["t"], series["x"], target, fp) if series is not None else {}
            rows.append({"direction_deg": d, "wind_speed_m_s": r["wind_speed_m_s"],
                         "rti_passed": r["passed"], "rti_excursion_ratio": r["excursion_ratio"],
                         "converged_passed": conv.get("passed"),
                         "converged_excursion_ratio": conv.get("excursion_ratio"),
                         "converged_status": rec["status"],
                         "converged_cpu_s": rec.get("run_cpu_time_s")})
            print(f"  {d:5.0f} deg {r['wind_speed_m_s']:6.2f} m/s: rti "
                  f"{r['excursion_ratio']:.3f} ({'held' if r['passed'] else 'left'}), converged "
                  f"{conv.get('excursion_ratio', float('nan')):.3f} "
                  f"({'held' if conv.get('passed') else 'left'})")
    return {"analysis": str(analysis), "rows": rows, "loadavg_after": loadavg()}


def starts(controller: str, common: list, root: Path, timeout_s: float | None) -> dict:
    """The two search starts side by side: the same analysis (``controller``, 36 directions,
    every case, the quick runs) from the neighbour's limit and from the static limit, one after
    the other; their runs per search, wall and CPU time and how far their limits differ."""
    rows, limits = {}, {}
    for start in ("neighbour", "static"):
        args = ["--controller", controller, *common, "--duration", "600", "--settling-time",
                "200", "--search-start", start]
        out = root / start
        if out.exists():
            shutil.rmtree(out)
        row = part(args, out, timeout_s)
        if "controllers" in row:                      # finished (else what it finished)
            c = row["controllers"][controller]
            limits[start] = c["limit_wind_speed_m_s"]
            print(f"  {start:>9}: {c['runs']} runs for {c['searches']} searches "
                  f"({c['runs_per_search']:.2f} per search), wall {row['wall_s'] / 60:.1f} min, "
                  f"CPU {row['cpu_process_tree_s'] / 60:.1f} min, (A,B,C,D) = "
                  f"{tuple(c['dnv_numbers'].values())}")
        rows[start] = row
    diff = None
    if len(limits) == 2:
        diff = max(abs(x - y) for case in limits["static"]
                   for x, y in zip(limits["neighbour"][case], limits["static"][case], strict=True))
        print(f"  largest difference of a limit between the two: {diff:.2f} m/s")
    return {"controller": controller, "runs": rows, "largest_limit_difference_m_s": diff,
            "loadavg_after": loadavg()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=("warm", "full", "transient", "rti", "starts"))
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--directions", default=None, help="full: a direction list instead of all 36")
    ap.add_argument("--controllers", default="nmpc,lmpc", help="transient: the controllers")
    ap.add_argument("--modes", default="transient", help="transient: failure modes (comma list)")
    ap.add_argument("--out", default=None, help="output root (default results/capability-nmpc-bench)")
    ap.add_argument("--timeout", type=float, default=None, metavar="MIN",
                    help="stop a run after MIN minutes and record what it finished")
    ap.add_argument("--key", default=None, help="the entry's name in the results file")
    ap.add_argument("--search-start", default=None, choices=("neighbour", "static"),
                    help="full, transient: the searches' start (default the command's)")
    ap.add_argument("--starts-controller", default="lmpc",
                    help="starts: the controller of the two analyses (default lmpc)")
    ap.add_argument("--analysis", default=None,
                    help="rti: the finished analysis (default the full part's output)")
    a = ap.parse_args()
    root = Path(a.out) if a.out else Path("results/capability-nmpc-bench")
    timeout_s = a.timeout * 60 if a.timeout else None
    common = ["--dynamic", "--jobs", str(a.jobs), "--quiet"]
    if a.search_start:
        common += ["--search-start", a.search_start]
    machine = machine_info()
    if a.part == "starts":
        row = {"machine": machine, **starts(a.starts_controller, common, root / "starts",
                                            timeout_s)}
        path = save("capability_nmpc", a.key or "search_starts", row)
    elif a.part == "rti":
        key = a.key or "rti_check"
        dirs = [float(x) for x in (a.directions or "0,90").split(",")]
        row = {"machine": machine, **rti_check(Path(a.analysis) if a.analysis else root / "full",
                                               dirs)}
        path = save("capability_nmpc", key, row)
    elif a.part in ("warm", "full"):
        args = ["--controller", "nmpc", *common]
        if a.part == "warm":
            args += ["--directions", "0", "--duration", "100", "--settling-time", "50"]
        elif a.directions:
            args += ["--directions", a.directions]
        key = a.key or a.part
        row = {"machine": machine, **part(args, root / key, timeout_s)}
        report(key, row)
        path = save("capability_nmpc", key, row)
    else:
        for mode in a.modes.split(","):
            for ctrl in a.controllers.split(","):
                args = ["--controller", ctrl, *common, "--quick", "--directions", DIRECTIONS_4,
                        "--cases", FAILURES, "--failure", mode]
                row = {"machine": machine, **part(args, root / f"{ctrl}_{mode}", timeout_s)}
                report(f"{ctrl}/{mode}", row)
                path = save("capability_transient", f"{ctrl}/{mode}", row)   # each as it ends
    print(f"\nwritten to {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
