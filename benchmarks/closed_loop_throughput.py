"""Throughput of the closed loop: CPU seconds per 600 simulated seconds, per controller, calm and sea.

Each run is a campaign's run (:func:`sim.study.spec.execute` of a :class:`RunSpec`: Task A, the
GPS/compass sensor, seed 0, in calm water and in the realistic sea), timed in thread CPU time
(``time.thread_time``: what the run itself costs, whatever else loads the machine). Every
controller runs once briefly first, so that the NMPC's generated C is compiled and loaded
before the clock starts.

``--baseline REV`` (default ``dfa1750``, the commit before issue 17's closed-loop work) measures
the same runs, in the same invocation and alternating with the working tree, on that commit's
code: ``git archive REV`` unpacked in a temporary directory and imported first through
``PYTHONPATH`` in a child process. ``--profile`` adds the split of a sea run's CPU time between
the environment (waves, current, wind speed, wind load), the sensor, the controller (command
guard, control law, allocation), the plant and the rest (the loop, ``Step``, metrics), timed by
wrapping those methods (exclusive times; the wrappers' own cost, about 1 us per call, is in
them), for the working tree and the baseline.

Prints a table and writes ``benchmarks/results/closed_loop_throughput.json`` (keys
``<controller>.<calm|sea>.cpu_s_per_600s``, and the same under ``baseline``) and ``.md``. Not a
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
import subprocess
import sys
import tarfile
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from sim.io import machine_info
from sim.study.spec import RunSpec, execute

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
    ("ocp.mbpid", "MBPID", "step", "controller: law"),
    ("ocp.laguerre_mpc", "LaguerreMPC", "step", "controller: law"),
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


def measure(jobs: list[dict], t_final: float, profile: bool, repeats: int = 1) -> dict:
    """Thread CPU [s] per 600 simulated s of each job (``label``, ``controller``, ``settings``,
    ``environment``), the least of ``repeats`` runs; with ``profile`` also the split of each
    sea run (of its last repeat)."""
    out = {}
    for job in jobs:
        spec = RunSpec(task="A", controller=job["controller"], settings=job["settings"],
                       environment=job["environment"], sensor="gps", seed=0, t_final=t_final)
        execute(spec.replace(t_final=1.0))            # warm: generated C compiled and loaded
        cpus = []
        for _ in range(repeats):
            split = Split() if profile and job["environment"] == "sea" else None
            if split is not None:
                split.install()
            t0 = time.thread_time()
            try:
                record, _ = execute(spec)
            finally:
                cpus.append(time.thread_time() - t0)
                if split is not None:
                    split.remove()
        cpu = min(cpus)
        scale = 600.0 / t_final
        entry = {"cpu_s_per_600s": cpu * scale, "status": record["status"],
                 "sim_s_per_cpu_s": t_final / cpu if cpu > 0 else None,
                 "repeats_cpu_s_per_600s": [c * scale for c in cpus]}
        if split is not None:
            parts = {k: v * scale for k, v in sorted(split.exclusive.items())}
            parts["rest (loop, Step, metrics, run record)"] = cpus[-1] * scale - sum(parts.values())
            entry["profile_cpu_s_per_600s"] = parts
        out.setdefault(job["label"], {})[job["environment"]] = entry
    return out


def run_baseline(rev: str, jobs: list[dict], t_final: float, profile: bool, repeats: int) -> dict:
    """:func:`measure` on commit ``rev``'s code, in a child process."""
    with tempfile.TemporaryDirectory(prefix="vereniki-baseline-") as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                                 capture_output=True).stdout
        tar_path = Path(tmp) / "src.tar"
        tar_path.write_bytes(archive)
        with tarfile.open(tar_path) as tar:
            tar.extractall(Path(tmp) / "src", filter="data")
        env = dict(os.environ, PYTHONPATH=str(Path(tmp) / "src"))
        args = [sys.executable, __file__, "--worker", json.dumps(jobs), "--t-final", str(t_final),
                "--repeats", str(repeats)]
        if profile:
            args.append("--profile")
        done = subprocess.run(args, check=True, capture_output=True, text=True, env=env, cwd=tmp)
        return json.loads(done.stdout.strip().splitlines()[-1])


def table(results: dict, baseline: dict | None) -> str:
    head = "| controller | environment | CPU s / 600 s | sim s / CPU s |"
    rule = "|---|---|---|---|"
    if baseline is not None:
        head += " baseline CPU s / 600 s | speed-up |"
        rule += "---|---|"
    rows = [head, rule]
    for label, per_env in results.items():
        for env_kind, r in per_env.items():
            row = (f"| {label} | {env_kind} | {r['cpu_s_per_600s']:.3f} | "
                   f"{r['sim_s_per_cpu_s']:.0f} |")
            b = (baseline or {}).get(label, {}).get(env_kind)
            if baseline is not None:
                # a run that failed there (e.g. a setting the old code does not know) has no time
                if b and b.get("status") == "failed":
                    row += " (failed there) | - |"
                elif b:
                    row += (f" {b['cpu_s_per_600s']:.3f} | "
                            f"{b['cpu_s_per_600s'] / r['cpu_s_per_600s']:.2f}x |")
                else:
                    row += " - | - |"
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
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker is not None:                 # the baseline's child process
        print(json.dumps(measure(json.loads(args.worker), args.t_final, args.profile,
                                 args.repeats)))
        return
    variants = [(c, c, {}) for c in filter(None, args.controllers.split(","))]
    if args.variant is None:
        args.variant = [DEFAULT_VARIANT] if any(c == "nmpc" for _, c, _ in variants) else []
    variants += [parse_variant(v) for v in args.variant]
    jobs = [{"label": label, "controller": c, "settings": s, "environment": e}
            for label, c, s in variants for e in args.environments.split(",")]
    results, baseline = {}, ({} if not args.no_baseline else None)
    for job in jobs:                            # alternate: both see the same machine load
        results.update({k: {**results.get(k, {}), **v}
                        for k, v in measure([job], args.t_final, args.profile,
                                            args.repeats).items()})
        if baseline is not None:
            b = run_baseline(args.baseline, [job], args.t_final, args.profile, args.repeats)
            baseline.update({k: {**baseline.get(k, {}), **v} for k, v in b.items()})
        print(f"{job['label']:>12} {job['environment']:>4}: "
              f"{results[job['label']][job['environment']]['cpu_s_per_600s']:.3f} CPU s / 600 s",
              file=sys.stderr)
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
