"""CPU of a real-time NMPC run as a user runs it: whole process, beyond start-up.

For each seed, ``vereniki run --task A --controller nmpc --set mode=rti --t-final 600`` and the
same with ``--t-final 1`` (start-up: imports, the solvers loaded from the codegen cache, the
first steps, the report and the figures) are run as child processes
(``python -m sim.cli run ...`` with ``PYTHONPATH`` at this checkout), and their whole CPU
(user + sys of the child, ``os.wait4``) is read. The figure is the difference: what 599
simulated seconds of the real-time NMPC in the realistic sea cost. The solvers are compiled
once before the clock (a first run), so the figure never contains a compile. Both runs of a
seed follow each other, so a busy phase of a shared machine falls on both.

Prints a table and writes ``benchmarks/results/nmpc_run_cpu.json`` (per seed the two CPU times
and their difference, the median over seeds, machine info). Not a test: it asserts nothing.

    python benchmarks/nmpc_run_cpu.py [--seeds 0,1,2] [--repeats 1] [--set KEY=VALUE ...]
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

from sim.io import machine_info

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def simd_flags() -> list:
    """The CPU's SIMD flags (``/proc/cpuinfo``), the ones a BLAS or a compiler may use."""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next(ln.split(":", 1)[1].split() for ln in f if ln.startswith("flags"))
    except (OSError, StopIteration):
        return []
    keep = ("sse", "avx", "fma", "neon", "asimd")
    return sorted(f for f in flags if f.startswith(keep))


def run_cpu(t_final: float, seed: int, settings: list, out_dir: str) -> float:
    """User + sys CPU [s] of one ``vereniki run`` child process."""
    cmd = [sys.executable, "-m", "sim.cli", "run", "--task", "A", "--controller", "nmpc",
           "--set", "mode=rti", *[a for s in settings for a in ("--set", s)],
           "--t-final", f"{t_final:g}", "--seed", str(seed), "--out", out_dir]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen(cmd, cwd=out_dir, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err}")
    return usage.ru_utime + usage.ru_stime


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--repeats", type=int, default=1, help="pairs per seed (least kept)")
    ap.add_argument("--set", action="append", default=[], dest="settings",
                    help="further NMPC settings KEY=VALUE (besides mode=rti)")
    ap.add_argument("--out", default=str(RESULTS / "nmpc_run_cpu.json"))
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        run_cpu(1.0, seeds[0], args.settings, tmp)          # compiles, if anything is missing
        for seed in seeds:
            full, short = [], []
            for _ in range(args.repeats):
                full.append(run_cpu(600.0, seed, args.settings, tmp))
                short.append(run_cpu(1.0, seed, args.settings, tmp))
            rows.append({"seed": seed, "cpu_600s_s": min(full), "cpu_1s_s": min(short),
                         "beyond_startup_s": min(full) - min(short),
                         "all_600s_s": full, "all_1s_s": short})
    beyond = [r["beyond_startup_s"] for r in rows]
    result = {"command": "vereniki run --task A --controller nmpc --set mode=rti "
                         + " ".join(f"--set {s}" for s in args.settings)
                         + " --t-final 600 (minus --t-final 1)",
              "runs": rows, "beyond_startup_median_s": statistics.median(beyond),
              "beyond_startup_max_s": max(beyond),
              "machine": {**machine_info(), "simd": simd_flags()}}
    print(f"{'seed':>4} {'600 s run':>10} {'1 s run':>9} {'beyond':>8}   [CPU s, user+sys]")
    for r in rows:
        print(f"{r['seed']:>4} {r['cpu_600s_s']:>10.3f} {r['cpu_1s_s']:>9.3f} "
              f"{r['beyond_startup_s']:>8.3f}")
    print(f"median beyond start-up {result['beyond_startup_median_s']:.3f} s, "
          f"max {result['beyond_startup_max_s']:.3f} s")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()
