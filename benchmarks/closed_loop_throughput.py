"""Throughput of the closed loop: CPU seconds per 600 simulated seconds, per controller, calm and sea.

Each run is a campaign's run (:func:`sim.study.engine.spec.execute` of a :class:`RunSpec`: Task A, the
GPS/compass sensor, seed 0, in calm water and in the realistic sea), timed in thread CPU time
(``time.thread_time``: what the run itself costs, whatever else loads the machine). Every
controller runs once briefly first, so that the NMPC's generated C is compiled and loaded
before the clock starts.

``--baseline REV`` (default ``dfa1750``, a commit before the closed loop's speed-ups) measures
the same runs, in the same invocation, on that commit's code: ``git archive REV`` unpacked in a
temporary directory and imported first through ``PYTHONPATH`` in a child process that runs one
request at a time. The repeats alternate run by run (tree, baseline, tree, ...), so that a slow
phase of a shared machine falls on both; the table gives the ratio of the least times and the
median of the paired ratios. ``--profile`` adds the split of a sea run's CPU time between
the environment (waves, current, wind speed, wind load), the sensor, the controller (command
guard, control law, allocation), the plant and the rest (the loop, ``Step``, metrics), timed by
wrapping those methods (exclusive times; the wrappers' own cost, about 1 us per call, is in
them), for the working tree and the baseline.

Prints a table and writes ``benchmarks/results/closed_loop_throughput.json`` (keys
``<controller>.<calm|sea>.cpu_s_per_600s``, and the same under ``baseline`` with
``paired_speedup_median``) and ``.md``. Not a
test: it asserts nothing about time.

    python benchmarks/closed_loop_throughput.py [--controllers mbpid,lmpc,nmpc] [--t-final 600]
        [--variant nmpc-rti=nmpc:mode=rti] [--baseline dfa1750 | --no-baseline] [--profile]
        [--environments calm,sea] [--repeats 1] [--out benchmarks/results/closed_loop_throughput.json]
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from sim.io import machine_info  # noqa: E402
from sim.study.engine.spec import RunSpec, execute  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
ENVIRONMENTS = ("calm", "sea")
#: (owner module, class, method, label) wrapped by --profile; absent ones are skipped, so the
#: same list profiles the baseline's code.
PROFILED = (
    ("sim.environment", "SeaEnvironment", "sample", "environment (rest)"),
    ("sim.environment", "SeaEnvironment", "_block", "environment: planned blocks (time only)"),
    ("sim.sea", "IrregularWaves", "kinematics", "environment: waves"),
    ("sim.sea", "GaussMarkovCurrent", "at", "environment: current"),
    ("sim.sea", "GustyWind", "speed", "environment: wind speed"),
    ("model.wind", "WindLoad", "many", "environment: wind load"),
    ("sim.sensors", "GPSCompassSensor", "measure", "sensor (rest)"),
    ("sim.sensors", "ButterworthFilter", "step", "sensor: Butterworth"),
    ("sim.sensors", "ButterworthFilter", "step_values", "sensor: Butterworth"),
    ("ocp.guard", "GuardedController", "step", "controller: guard"),
    ("ocp.guard", "GuardedController", "_check", "controller: guard's measurement check"),
    ("ocp.classical.mbpid", "MBPID", "step", "controller: law"),
    ("ocp.lmpc.controller", "LaguerreMPC", "step", "controller: law"),
    ("ocp.nmpc", "NMPC", "step", "controller: law"),
    ("ocp.allocation", "PseudoInverseAllocator", "allocate", "controller: allocation"),
    ("ocp.model_based", "ModelBasedWrench", "command", "controller: wrench and allocation"),
    ("sim.plant", "Plant", "advance", "plant: advance (RK4)"),
    ("sim.plant", "Plant", "xdot", "plant: xdot"),
    ("sim.plant", "Plant", "period", "plant: period (xdot and RK4)"),
    ("model.numeric", "NumericFunction", "__call__", "casadi"),
)


#: The NMPC as the studies run it (``ocp.registry.study_settings``), beside the converged one.
DEFAULT_VARIANT = "nmpc-rti=nmpc:mode=rti"


def parse_variant(text: str) -> tuple[str, str, dict]:
    """``LABEL=CONTROLLER[:KEY=VALUE,...]`` -> (label, controller, settings)."""
    label, _, rest = text.partition("=")
    controller, _, pairs = rest.partition(":")
    if not label or not controller:
        raise SystemExit(f"--variant {text!r}: expected LABEL=CONTROLLER[:KEY=VALUE,...]")
    settings = {}
    for pair in filter(None, pairs.split(",")):
        key, _, value = pair.partition("=")
        settings[key] = json.loads(value) if value[:1] in "0123456789-[{tf" else value
    return label, controller, settings


class Split:
    """Exclusive thread-CPU time per label of the wrapped methods (nested calls subtracted)."""

    def __init__(self):
        self.exclusive = defaultdict(float)
        self.calls = defaultdict(int)
        self._stack: list[list] = []        # [label, time spent in wrapped children]
        self._restore = []

    def wrap(self, owner, attr: str, label: str) -> None:
        original = owner.__dict__[attr]

        def wrapper(*args, **kwargs):
            # a nested CasADi call is charged to whoever made it
            name = label if label != "casadi" or not self._stack else \
                f"{self._stack[-1][0]} > casadi"
            self._stack.append([name, 0.0])
            t0 = time.thread_time()
            try:
                return original(*args, **kwargs)
            finally:
                dt = time.thread_time() - t0
                _, child = self._stack.pop()
                self.exclusive[name] += dt - child
                self.calls[name] += 1
                if self._stack:
                    self._stack[-1][1] += dt

        setattr(owner, attr, wrapper)
        self._restore.append((owner, attr, original))

    def install(self) -> None:
        for module, cls, attr, label in PROFILED:
            try:
                owner = getattr(importlib.import_module(module), cls)
            except (ImportError, AttributeError):
                continue
            if attr in owner.__dict__:
                self.wrap(owner, attr, label)

    def remove(self) -> None:
        for owner, attr, original in reversed(self._restore):
            setattr(owner, attr, original)
        self._restore.clear()


#: Prefix of the baseline worker's answer lines (anything else a library prints is skipped).
ANSWER = "@@closed_loop_throughput "


def job_spec(job: dict, t_final: float) -> RunSpec:
    return RunSpec(task="A", controller=job["controller"], settings=job["settings"],
                   environment=job["environment"], sensor="gps", seed=0, t_final=t_final)


def warm(job: dict) -> None:
    """A 1 s run of ``job``: its generated C compiled and loaded before the clock starts."""
    execute(job_spec(job, 1.0))


def run_once(job: dict, t_final: float, profile: bool) -> dict:
    """One timed run: its thread CPU [s], status and (``profile``, sea) exclusive split."""
    split = Split() if profile and job["environment"] == "sea" else None
    if split is not None:
        split.install()
    t0 = time.thread_time()
    try:
        record, _ = execute(job_spec(job, t_final))
    finally:
        cpu = time.thread_time() - t0
        if split is not None:
            split.remove()
    return {"cpu": cpu, "status": record["status"],
            "profile": dict(split.exclusive) if split is not None else None}


def summarise(runs: list[dict], t_final: float) -> dict:
    """A cell of the table from its runs: the least CPU counts; the profile of the last run."""
    scale = 600.0 / t_final
    cpus = [r["cpu"] for r in runs]
    cpu = min(cpus)
    entry = {"cpu_s_per_600s": cpu * scale, "status": runs[-1]["status"],
             "sim_s_per_cpu_s": t_final / cpu if cpu > 0 else None,
             "repeats_cpu_s_per_600s": [c * scale for c in cpus]}
    if runs[-1]["profile"]:
        parts = {k: v * scale for k, v in sorted(runs[-1]["profile"].items())}
        parts["rest (loop, Step, metrics, run record)"] = cpus[-1] * scale - sum(parts.values())
        entry["profile_cpu_s_per_600s"] = parts
    return entry


class BaselineWorker:
    """Commit ``rev``'s code in a child process that runs one request at a time (JSON lines on
    its stdin, answers on its stdout), so that the baseline's repeats alternate with the
    working tree's run by run: a slow phase of the machine then falls on both."""

    def __init__(self, rev: str):
        self._tmp = tempfile.TemporaryDirectory(prefix="vereniki-baseline-")
        tmp = Path(self._tmp.name)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                                 capture_output=True).stdout
        (tmp / "src.tar").write_bytes(archive)
        with tarfile.open(tmp / "src.tar") as tar:
            tar.extractall(tmp / "src", filter="data")
        self._log = open(tmp / "stderr.log", "w+")           # noqa: SIM115 - closed in close()
        self._proc = subprocess.Popen(
            [sys.executable, __file__, "--serve"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            stderr=self._log, text=True, cwd=tmp, env=dict(os.environ, PYTHONPATH=str(tmp / "src")))

    def request(self, **req) -> dict:
        self._proc.stdin.write(json.dumps(req) + "\n")
        self._proc.stdin.flush()
        for line in self._proc.stdout:
            if line.startswith(ANSWER):
                return json.loads(line[len(ANSWER):])
        self._log.seek(0)
        tail = self._log.read().strip().splitlines()[-1:] or ["(no output)"]
        raise SystemExit(f"the baseline worker stopped: {tail[0]}")

    def close(self) -> None:
        if self._proc.poll() is None:
            self._proc.stdin.close()
            self._proc.wait(timeout=60)
        self._log.close()
        self._tmp.cleanup()


def serve() -> None:
    """The baseline worker's loop (``--serve``): one request per line of stdin."""
    for line in sys.stdin:
        req = json.loads(line)
        if req.get("warm"):
            warm(req["job"])
            answer = {}
        else:
            answer = run_once(req["job"], req["t_final"], req["profile"])
        print(ANSWER + json.dumps(answer), flush=True)


def measure(jobs: list[dict], t_final: float, profile: bool, repeats: int,
            worker: BaselineWorker | None = None) -> tuple[dict, dict | None]:
    """The table's cells for the working tree and (with ``worker``) the baseline: each job warmed
    on both, then its repeats alternating, tree then baseline."""
    results, baseline = {}, ({} if worker is not None else None)
    for job in jobs:
        warm(job)
        if worker is not None:
            worker.request(warm=True, job=job)
        tree, base = [], []
        for _ in range(repeats):
            tree.append(run_once(job, t_final, profile))
            if worker is not None:
                base.append(worker.request(job=job, t_final=t_final, profile=profile))
        results.setdefault(job["label"], {})[job["environment"]] = summarise(tree, t_final)
        if worker is not None:
            cell = summarise(base, t_final)
            ratios = [b["cpu"] / t["cpu"] for t, b in zip(tree, base, strict=True) if t["cpu"] > 0]
            cell["paired_speedup_median"] = statistics.median(ratios) if ratios else None
            baseline.setdefault(job["label"], {})[job["environment"]] = cell
        print(f"{job['label']:>12} {job['environment']:>4}: "
              f"{results[job['label']][job['environment']]['cpu_s_per_600s']:.3f} CPU s / 600 s",
              file=sys.stderr)
    return results, baseline


def table(results: dict, baseline: dict | None) -> str:
    head = "| controller | environment | CPU s / 600 s | sim s / CPU s |"
    rule = "|---|---|---|---|"
    if baseline is not None:
        head += " baseline CPU s / 600 s | speed-up | paired speed-up (median) |"
        rule += "---|---|---|"
    rows = [head, rule]
    for label, per_env in results.items():
        for env_kind, r in per_env.items():
            row = (f"| {label} | {env_kind} | {r['cpu_s_per_600s']:.3f} | "
                   f"{r['sim_s_per_cpu_s']:.0f} |")
            b = (baseline or {}).get(label, {}).get(env_kind)
            if baseline is not None:
                # a run that failed there (e.g. a setting the old code does not know) has no time
                if b and b.get("status") == "failed":
                    row += " (failed there) | - | - |"
                elif b:
                    paired = b.get("paired_speedup_median")
                    row += (f" {b['cpu_s_per_600s']:.3f} | "
                            f"{b['cpu_s_per_600s'] / r['cpu_s_per_600s']:.2f}x | "
                            f"{'-' if paired is None else f'{paired:.2f}x'} |")
                else:
                    row += " - | - | - |"
            rows.append(row)
    return "\n".join(rows)


def profile_table(results: dict, baseline: dict | None) -> str:
    rows = []
    for label, per_env in results.items():
        parts = per_env.get("sea", {}).get("profile_cpu_s_per_600s")
        if not parts:
            continue
        base = (baseline or {}).get(label, {}).get("sea", {}).get("profile_cpu_s_per_600s", {})
        rows += [f"\n{label}, sea, 600 s: CPU s per part (exclusive)\n",
                 "| part | now | baseline |", "|---|---|---|"]
        for key in sorted(set(parts) | set(base), key=lambda k: -max(parts.get(k, 0),
                                                                      base.get(k, 0))):
            now, old = parts.get(key), base.get(key)
            rows.append(f"| {key} | {'-' if now is None else f'{now:.3f}'} | "
                        f"{'-' if old is None else f'{old:.3f}'} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="mbpid,lmpc,nmpc")
    ap.add_argument("--variant", action="append", default=None,
                    help="LABEL=CONTROLLER[:KEY=VALUE,...] (repeatable; default "
                         f"{DEFAULT_VARIANT} with nmpc: the mode the studies run)")
    ap.add_argument("--environments", default=",".join(ENVIRONMENTS))
    ap.add_argument("--t-final", type=float, default=600.0)
    ap.add_argument("--baseline", default="dfa1750")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--repeats", type=int, default=1, help="runs per cell; the least CPU counts")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "closed_loop_throughput.json"),
                    help="the JSON file (a .md table goes next to it)")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:                              # the baseline's child process
        serve()
        return
    if args.repeats < 1:
        raise SystemExit(f"--repeats {args.repeats}: give at least 1")
    variants = [(c, c, {}) for c in filter(None, args.controllers.split(","))]
    if args.variant is None:
        args.variant = [DEFAULT_VARIANT] if any(c == "nmpc" for _, c, _ in variants) else []
    variants += [parse_variant(v) for v in args.variant]
    jobs = [{"label": label, "controller": c, "settings": s, "environment": e}
            for label, c, s in variants for e in args.environments.split(",")]
    worker = None if args.no_baseline else BaselineWorker(args.baseline)
    try:
        results, baseline = measure(jobs, args.t_final, args.profile, args.repeats, worker)
    finally:
        if worker is not None:
            worker.close()
    text = table(results, baseline) + "\n" + profile_table(results, baseline)
    machine = machine_info()
    print(text)
    print(f"\nthread CPU time; t_final {args.t_final:g} s scaled to 600 s; load average "
          f"{os.getloadavg()[0]:.1f}; machine: {machine}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {**results, "repeats": args.repeats, "baseline": {"rev": args.baseline, **(baseline or {})}
           if baseline is not None else None,
           "t_final_s": args.t_final, "cpu_clock": "time.thread_time",
           "load_average": os.getloadavg()[0], "machine": machine}
    out.write_text(json.dumps(doc, indent=2))
    out.with_suffix(".md").write_text(text + f"\n\nmachine: {machine}\n")


if __name__ == "__main__":
    main()
