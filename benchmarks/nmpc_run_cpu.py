"""CPU of a real-time NMPC run as a user runs it: whole process, beyond start-up.

For each seed, ``vereniki run --task A --controller nmpc --set mode=rti --t-final 600`` and the
same with ``--t-final 1`` (start-up: imports, the solvers loaded from the codegen cache, the
first steps, the report and the figures) are run as child processes
(``python -m sim.cli run ...`` with ``PYTHONPATH`` at this checkout), and their whole CPU
(user + sys of the child, ``os.wait4``) is read. The figure is the difference: what 599
simulated seconds of the real-time NMPC in the realistic sea cost. The solvers are compiled
once before the clock (a first run), so the figure never contains a compile. Both runs of a
seed follow each other, so a busy phase of a shared machine falls on both.

Beside it, the same difference of the closed loop's own CPU (``cpu_time_s`` of each run's
record: its thread's CPU from the first step to the last, without the imports, the solvers'
loading, the report and the figures): what the simulated time costs, without the start-up's
noise (on this VM a 1 s run's whole CPU moves by up to 2 s from one run to the next, its loop's
by milliseconds).

Each 600 s run's record also gives its step times (the run's ``solve_time_*_ms``, and
``prepare_time_*_ms``, ``feedback_time_*_ms`` of the two phases, wall clock per step): the
real-time targets are the p99 step against the 1 s control period and the feedback's p99
against the whole step's median. ``--busy`` keeps one more process spinning on the memory bus
during every run (the other core busy, as on a platform computer that does more than DP).

``--compare KEY=VALUE`` (repeatable) adds a second variant, the same settings plus these,
run interleaved with the first one run by run (which of the two goes first alternates from one
repeat to the next), so that the two figures share the machine's spell: this VM's speed moves
by up to 2x between spells, and a start-up's CPU by a second. ``--compare-controller nmpc-c``
makes the second variant the exported C library of the same settings (``vereniki run
--controller nmpc-c``: the same generated Functions behind its own C driver, EKF and guard, no
Python in the step), built before the clock: what the same run costs without the Python
NMPC's own work.

Prints a table and writes ``benchmarks/results/nmpc_run_cpu.json`` (per seed the two CPU times
and their difference, the same of the loops, the step times, the medians over seeds, machine
info; with ``--compare``
the second variant's under ``compare``; ``--busy``: ``nmpc_run_cpu_busy.json``). Not a test: it
asserts nothing. Bad input is refused before any run, in one line with exit 2.

    python benchmarks/nmpc_run_cpu.py [--seeds 0,1,2] [--repeats 1] [--set KEY=VALUE ...]
        [--compare KEY=VALUE ...] [--compare-controller nmpc|nmpc-c] [--busy]
        [--out benchmarks/results/nmpc_run_cpu.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from nmpc_step_kinds import interleaved, parse_settings  # noqa: E402

from ocp.interface import config_from_settings  # noqa: E402
from ocp.nmpc import NMPCConfig  # noqa: E402
from ocp.nmpc.export import export_config  # noqa: E402
from sim.io import loadavg, machine_info, write_json  # noqa: E402
from sim.progress import Progress  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: The other core's load of ``--busy``: copies a 32 MB array without end.
LOAD = "import numpy as np\na = np.ones(4_000_000)\nwhile True:\n    b = a.copy()\n    a += 1e-9\n"
#: Step-time metrics read from each 600 s run's record [ms].
STEP_KEYS = ("solve_time_median_ms", "solve_time_p99_ms", "solve_time_max_ms",
             "prepare_time_p50_ms", "prepare_time_p99_ms", "feedback_time_p50_ms",
             "feedback_time_p99_ms", "feedback_time_max_ms", "controller_failures")
#: The closed loop's own CPU in a run's record [s].
LOOP_KEY = "cpu_time_s"
#: The controllers a variant can run: the Python NMPC and its exported C library.
CONTROLLERS = ("nmpc", "nmpc-c")



def run_cpu(t_final: float, seed: int, variant: tuple,
            out_dir: str) -> tuple[float, float, dict]:
    """User + sys CPU [s] of one ``vereniki run`` child process of ``variant`` (controller,
    settings), its closed loop's own CPU [s] and its run's step times."""
    controller, settings = variant
    cmd = [sys.executable, "-m", "sim.cli", "run", "--task", "A", "--controller", controller,
           "--set", "mode=rti", *[a for s in settings for a in ("--set", s)],
           "--t-final", f"{t_final:g}", "--seed", str(seed), "--out", out_dir, "--name", "run",
           "--overwrite"]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen(cmd, cwd=out_dir, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err}")
    metrics = json.loads((Path(out_dir) / "run.json").read_text())["metrics"]
    return (usage.ru_utime + usage.ru_stime, metrics[LOOP_KEY],
            {k: metrics.get(k) for k in STEP_KEYS})


def settings_problem(settings: list, controller: str = "nmpc") -> str | None:
    """Why the NMPC settings ``KEY=VALUE`` (with ``mode=rti``) are refused for
    ``controller``, or ``None``."""
    try:
        given = {"mode": "rti", **parse_settings(settings)}
        if controller == "nmpc-c":
            export_config(given)            # what the export cannot reproduce, too
        else:
            config_from_settings(NMPCConfig, given)
    except ValueError as exc:
        return f"--set/--compare {settings!r}: {exc} (NAME=VALUE pairs of NMPC settings)"
    return None


def seed_row(seed: int, got: dict) -> dict:
    """One seed's figures from its runs (:func:`measure`'s lists): the least 600 s and 1 s runs
    and their difference, whole process and the loop's own (the least of each over the
    repeats)."""
    full, short, loop_full, loop_short = (got[k] for k in ("full", "short", "loop_full",
                                                           "loop_short"))
    return {"seed": seed, "cpu_600s_s": min(full), "cpu_1s_s": min(short),
            "beyond_startup_s": min(full) - min(short), "all_600s_s": full, "all_1s_s": short,
            "loop_600s_s": min(loop_full), "loop_1s_s": min(loop_short),
            "loop_beyond_s": min(loop_full) - min(loop_short), "all_loop_600s_s": loop_full,
            "all_loop_1s_s": loop_short, "steps_ms": got["steps"][full.index(min(full))]}


def summary(rows: list) -> dict:
    beyond = [r["beyond_startup_s"] for r in rows]
    loop = [r["loop_beyond_s"] for r in rows]
    return {"runs": rows, "beyond_startup_median_s": statistics.median(beyond),
            "beyond_startup_max_s": max(beyond), "loop_beyond_median_s": statistics.median(loop),
            "loop_beyond_max_s": max(loop)}


def measure(seeds: list, repeats: int, variants: list, tmp: str) -> list:
    """Per variant (controller, list of settings) the seeds' rows, the variants interleaved run by run
    (progress on stderr: a pair is a 600 s run and its 1 s run)."""
    with Progress(len(variants) * (1 + len(seeds) * repeats), "nmpc_run_cpu", "pair") as bar:
        for variant in variants:                     # compiles, if anything is missing
            run_cpu(1.0, seeds[0], variant, tmp)
            bar.update()
        rows = [[] for _ in variants]
        for seed in seeds:
            got = [{k: [] for k in ("full", "short", "loop_full", "loop_short", "steps")}
                   for _ in variants]
            for rep in range(repeats):
                for v in interleaved(len(variants), rep):
                    cpu, loop, steps = run_cpu(600.0, seed, variants[v], tmp)
                    got[v]["full"].append(cpu)
                    got[v]["loop_full"].append(loop)
                    got[v]["steps"].append(steps)
                    cpu, loop, _ = run_cpu(1.0, seed, variants[v], tmp)
                    got[v]["short"].append(cpu)
                    got[v]["loop_short"].append(loop)
                    bar.update()
            for v in range(len(variants)):
                rows[v].append(seed_row(seed, got[v]))
    return rows


def print_table(title: str, rows: list) -> None:
    print(title)
    print(f"{'seed':>4} {'600 s run':>10} {'1 s run':>9} {'beyond':>8} {'loop':>6}   [CPU s]  "
          "step p50/p99 | prepare p50/p99 | feedback p50/p99/max [ms], failures")
    for r in rows:
        m = {k: (v if v is not None else float("nan")) for k, v in r["steps_ms"].items()}
        print(f"{r['seed']:>4} {r['cpu_600s_s']:>10.3f} {r['cpu_1s_s']:>9.3f} "
              f"{r['beyond_startup_s']:>8.3f} {r['loop_beyond_s']:>6.3f}   "
              f"{m['solve_time_median_ms']:.2f}/"
              f"{m['solve_time_p99_ms']:.1f} | {m['prepare_time_p50_ms']:.2f}/"
              f"{m['prepare_time_p99_ms']:.2f} | {m['feedback_time_p50_ms']:.2f}/"
              f"{m['feedback_time_p99_ms']:.1f}/{m['feedback_time_max_ms']:.1f}, "
              f"{m['controller_failures']}")
    s = summary(rows)
    print(f"median beyond start-up {s['beyond_startup_median_s']:.3f} s, "
          f"max {s['beyond_startup_max_s']:.3f} s (whole process, user + sys); the loop's own "
          f"{s['loop_beyond_median_s']:.3f} s, max {s['loop_beyond_max_s']:.3f} s")


def command(variant: tuple) -> str:
    controller, settings = variant
    return (f"vereniki run --task A --controller {controller} --set mode=rti "
            + "".join(f"--set {s} " for s in settings) + "--t-final 600 (minus --t-final 1)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--repeats", type=int, default=1, help="pairs per seed (least kept)")
    ap.add_argument("--set", action="append", default=[], dest="settings",
                    help="further NMPC settings KEY=VALUE (besides mode=rti)")
    ap.add_argument("--compare", action="append", default=[],
                    help="a second variant's settings KEY=VALUE on top of --set, interleaved")
    ap.add_argument("--compare-controller", default=None,
                    help=f"the second variant's controller, one of {', '.join(CONTROLLERS)} "
                    "(nmpc-c: the exported C library)")
    ap.add_argument("--busy", action="store_true", help="one more process busy during the runs")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        print(f"--seeds {args.seeds!r}: comma-separated integers")
        return 2
    if args.repeats < 1:
        print(f"--repeats={args.repeats} is not allowed: at least 1")
        return 2
    if args.compare_controller is not None and args.compare_controller not in CONTROLLERS:
        print(f"--compare-controller {args.compare_controller!r} is not allowed; choose one of "
              f"{', '.join(CONTROLLERS)}")
        return 2
    variants = [("nmpc", args.settings)]
    if args.compare or args.compare_controller:
        variants.append((args.compare_controller or "nmpc", args.settings + args.compare))
    for controller, settings in variants:
        why = settings_problem(settings, controller)
        if why:
            print(why)
            return 2
    out = Path(args.out or RESULTS / ("nmpc_run_cpu_busy.json" if args.busy
                                      else "nmpc_run_cpu.json"))
    machine = machine_info()                 # its load average is the start's
    load = (subprocess.Popen([sys.executable, "-c", LOAD]) if args.busy else None)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            rows = measure(seeds, args.repeats, variants, tmp)
    finally:
        if load is not None:
            load.kill()
            load.wait()
    result = {"command": command(variants[0]), **summary(rows[0]), "busy": args.busy,
              "repeats": args.repeats, "machine": machine}
    print_table(command(variants[0]), rows[0])
    if len(variants) > 1:
        result["compare"] = {"settings": args.compare, "controller": variants[1][0],
                             "command": command(variants[1]), **summary(rows[1])}
        print_table(command(variants[1]), rows[1])
    result["machine"]["loadavg_end"] = loadavg()
    print(f"written {write_json(result, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
