"""Where a real-time NMPC run's CPU goes, step by step: ordinary steps, further SQP steps, rescues.

One 600 s run as ``vereniki run --task A --controller nmpc`` makes it (the sea, GPS sensor,
generated solvers, the default ``mode="rti"``), after a 1 s run that compiles and loads them.
Every feedback phase is timed in thread CPU and sorted by what it took: one SQP step (the
prepared QP), two or three (the plan still violated the constraints; the last one applied
within ``rti_last_violation``), or the converged rescue (``cold_start_solver``) after a
violation or an hpipm failure.

``--compare name=value`` (repeatable) runs a second variant, the same settings plus these, and
``--repeats R`` each seed R times per variant, the variants interleaved run by run (which goes
first alternates), so that both share the machine's spell; per seed and variant the run of the
least thread CPU is kept, with every run's CPU beside it.

    python benchmarks/nmpc_step_kinds.py [--seeds 0,1,2] [--t-final 600] [--repeats 1]
        [--set name=value ...] [--compare name=value ...]
        [--out benchmarks/results/nmpc_step_kinds.json]

Prints a table per run; writes the JSON (machine info; per run the whole run's thread CPU, the
feedback phases' CPU by kind, the ten slowest steps; the second variant's under ``compare``).
Exits 1 when a run failed (its error is in the JSON), 2 on bad input. Not a test: nothing is
asserted about time.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from model.validation import check_range  # noqa: E402
from ocp.interface import config_from_settings, parse_setting_value  # noqa: E402
from ocp.nmpc import NMPCConfig  # noqa: E402
from ocp.nmpc.controller import NMPC  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.limits import T_FINAL_MAX  # noqa: E402
from sim.progress import Progress  # noqa: E402
from sim.study.engine.spec import RunSpec, execute  # noqa: E402


def kind(attempts: list) -> str:
    """What a feedback phase took, from its ``info["attempts"]``."""
    if not attempts:
        return "none"
    first = attempts[0]
    if len(attempts) > 1:
        cause = "an hpipm failure" if first["status"] == "exception" else "a violation"
        return f"rescue after {cause}"
    n = first["iterations"] or 1
    last = ", the last applied" if first["status"] == "real_time_last" else ""
    return f"{n} SQP step" + ("s" if n > 1 else "") + last


def runs_problem(seeds: str, t_final: float) -> tuple[list, str | None]:
    """The seeds that ``--seeds`` names (comma-separated integers) and why ``--seeds`` or
    ``--t-final`` (:func:`t_final_problem`) cannot be these runs, ``None`` where both can (no
    seeds where ``--seeds`` is bad)."""
    try:
        return [int(s) for s in seeds.split(",")], t_final_problem(t_final)
    except ValueError:
        return [], f"--seeds {seeds!r}: comma-separated integers"


def t_final_problem(t_final: float) -> str | None:
    """Why ``--t-final`` cannot be a run of these benchmarks, or ``None``: a run's own range,
    at least 2 s (a 1 s run loads the solvers first)."""
    try:
        check_range("--t-final", t_final, 2.0, T_FINAL_MAX, " s")
    except ValueError as exc:
        return str(exc)
    return None


def one_run(seed: int, t_final: float, settings: dict) -> dict:
    """The run of ``seed``: thread CPU, the feedback phases by kind, the slowest steps."""
    steps, original = [], NMPC.feedback

    def feedback(self, t, m):
        c0 = time.thread_time()
        u, info = original(self, t, m)
        steps.append({"t": float(t), "cpu_s": time.thread_time() - c0,
                      "kind": kind(info["attempts"])})
        return u, info

    spec = RunSpec(task="A", controller="nmpc", settings=tuple(sorted(settings.items())),
                   environment="sea", sensor="gps", seed=seed, t_final=t_final)
    NMPC.feedback = feedback
    try:
        execute(spec.replace(t_final=1.0))            # compiles and loads the solvers
        steps.clear()
        c0 = time.thread_time()
        record, _ = execute(spec)
        cpu = time.thread_time() - c0
    finally:
        NMPC.feedback = original
    later = steps[1:]                                  # the first step is the cold solve
    kinds = collections.defaultdict(lambda: {"steps": 0, "cpu_s": 0.0})
    for s in later:
        kinds[s["kind"]]["steps"] += 1
        kinds[s["kind"]]["cpu_s"] += s["cpu_s"]
    for k in kinds.values():
        k["cpu_per_step_ms"] = 1e3 * k["cpu_s"] / k["steps"]
    slow = sorted(later, key=lambda s: -s["cpu_s"])[:10]
    return {"seed": seed, "status": record["status"], "error": record.get("error"),
            "run_cpu_s": cpu,
            "feedback_cpu_s": sum(s["cpu_s"] for s in later), "kinds": dict(sorted(kinds.items())),
            "slowest": [{"t": s["t"], "cpu_ms": 1e3 * s["cpu_s"], "kind": s["kind"]}
                        for s in slow]}


def parse_settings(items: list) -> dict:
    """``NAME=VALUE`` pairs as NMPC settings (``ValueError`` for a malformed pair or value)."""
    return {k.strip(): parse_setting_value(v) for k, v in (item.split("=", 1) for item in items)}


def interleaved(n_variants: int, repeat: int) -> list:
    """The order of the variants in repeat ``repeat`` (from 0): forward, then backward, so that
    neither variant always runs first."""
    order = list(range(n_variants))
    return order if repeat % 2 == 0 else order[::-1]


def print_run(label: str, run: dict) -> None:
    print(f"{label}seed {run['seed']}: {run['status']}, run {run['run_cpu_s']:.3f} s of thread "
          f"CPU, feedback {run['feedback_cpu_s']:.3f} s"
          + (f" ({run['error']})" if run["error"] else ""), flush=True)
    for k, v in run["kinds"].items():
        print(f"  {k:40s} {v['steps']:4d} steps {v['cpu_s']:7.3f} s "
              f"({v['cpu_per_step_ms']:.2f} ms each)", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--t-final", type=float, default=600.0)
    ap.add_argument("--repeats", type=int, default=1, help="runs per seed and variant")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--compare", action="append", default=[], metavar="NAME=VALUE",
                    help="a second variant's settings on top of --set, interleaved")
    ap.add_argument("--out", default=str(HERE / "results" / "nmpc_step_kinds.json"))
    args = ap.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
        settings = parse_settings(args.set)
        variants = [settings] + ([{**settings, **parse_settings(args.compare)}]
                                 if args.compare else [])
    except ValueError:
        print(f"--seeds {args.seeds!r} / --set {args.set!r} / --compare {args.compare!r}: "
              "comma-separated integers, and NAME=VALUE pairs whose value is a number, a comma "
              "list, a boolean or a word")
        return 2
    try:                              # the NMPC's own check of its settings, before any run
        for v in variants:
            config_from_settings(NMPCConfig, v)
    except ValueError as exc:
        print(f"--set/--compare: {exc}")
        return 2
    if args.repeats < 1:
        print(f"--repeats={args.repeats} is not allowed: at least 1")
        return 2
    why = t_final_problem(args.t_final)
    if why:
        print(why)
        return 2
    doc = {"machine": machine_info(), "command": "vereniki run --task A --controller nmpc "
           f"--t-final {args.t_final:g} (sea, GPS)", "settings": settings,
           "repeats": args.repeats, "runs": []}
    if args.compare:
        doc["compare"] = {"settings": variants[1], "runs": []}
    outs = [doc["runs"]] + ([doc["compare"]["runs"]] if args.compare else [])
    with Progress(len(seeds) * args.repeats * len(variants), "nmpc_step_kinds", "run") as bar:
        for seed in seeds:
            got = [[] for _ in variants]
            for rep in range(args.repeats):
                for v in interleaved(len(variants), rep):
                    got[v].append(one_run(seed, args.t_final, variants[v]))
                    bar.update(failed=int(got[v][-1]["status"] == "failed"))
            for v, runs in enumerate(got):
                run = min(runs, key=lambda r: r["run_cpu_s"])
                run["run_cpu_all_s"] = [r["run_cpu_s"] for r in runs]
                outs[v].append(run)
                print_run("" if v == 0 else "compare: ", run)
    doc["machine"]["loadavg_end"] = loadavg()
    print(f"written {write_json(doc, args.out)}")
    failed = any(r["status"] == "failed" for runs in outs for r in runs)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
