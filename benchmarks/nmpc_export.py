"""The exported NMPC's timing in C beside the Python NMPC's, on the same 600 s sea runs.

Per task (A and B, the sea, the GPS sensor, seed 0, ``mode=rti``): the Python NMPC's
preparation, feedback and whole step (:mod:`sim.deploy` records its phase times), then the
same measurements through the export's ``examples/replay`` (``vn_prepare``, ``vn_feedback``
and the step timed in C around the calls); p50, p99 and max, the replay's peak memory, how the
commands agree, the size of the exported source and of the built library.

    PYTHONPATH=. python benchmarks/nmpc_export.py [--t-final 600] [--out benchmarks/results/nmpc_export.json]

Prints a table and writes ``benchmarks/results/nmpc_export.json``. Not a test: it asserts
nothing (the agreement is tests/sim/test_deploy.py's).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from ocp.nmpc.codegen import compiler_argv  # noqa: E402
from ocp.nmpc.export import export_config, write_project  # noqa: E402
from ocp.nmpc.export.library import build_library, compiler_identity  # noqa: E402
from sim import deploy  # noqa: E402
from sim.io import machine_info  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _stats_ms(v) -> dict:
    v = 1e3 * np.asarray(v, float)
    v = v[np.isfinite(v)]
    return {"p50_ms": float(np.percentile(v, 50)), "p99_ms": float(np.percentile(v, 99)),
            "max_ms": float(v.max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-final", type=float, default=600.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(RESULTS / "nmpc_export.json"))
    args = ap.parse_args(argv)
    project = build_library()
    with tempfile.TemporaryDirectory() as tmp:
        info = write_project(Path(tmp) / "export")
        generated = sum((info.out / p).stat().st_size for p in info.functions.values())
        sizes = {"source_bytes": info.source_bytes, "generated_c_bytes": generated,
                 "driver_c_bytes": (info.out / "src" / "vereniki_nmpc.c").stat().st_size}
    sizes["library_bytes"] = (project / "lib" / "libvereniki_nmpc.so").stat().st_size
    sizes["solver_libraries_bytes"] = sum(
        f.stat().st_size for f in (project / "lib").iterdir()
        if not f.is_symlink() and not f.name.startswith("libvereniki"))
    tasks = {}
    print(f"{'task':4} {'phase':9} {'Python p50/p99/max [ms]':>26} {'C p50/p99/max [ms]':>26}")
    with tempfile.TemporaryDirectory() as tmp:
        for task in ("A", "B"):
            rec = deploy.record(task, t_final=args.t_final, seed=args.seed)
            rep = deploy.replay(project, rec, tmp)
            cmp = deploy.compare(rec, rep)
            py = {"prepare": _stats_ms(rec.prepare_s), "feedback": _stats_ms(rec.feedback_s),
                  "step": _stats_ms(np.nan_to_num(rec.prepare_s) + rec.feedback_s)}
            c = {"prepare": rep.summary["vn_prepare"], "feedback": rep.summary["vn_feedback"],
                 "step": rep.summary["step"]}
            tasks[task] = {"python": py, "c": c, "peak_memory_kB": rep.summary["peak_memory_kB"],
                           "memory_after_create_kB": rep.summary["memory_after_create_kB"],
                           "allocated_by_create_bytes": rep.summary["allocated_bytes"],
                           "max_rel_diff": cmp["max_rel_diff"],
                           "bitwise_equal_steps": cmp["bitwise_equal_steps"], "steps": cmp["steps"],
                           "rescued_steps": int(rep.rescued.sum())}
            for phase in ("prepare", "feedback", "step"):
                fmt = lambda s: f"{s['p50_ms']:.3f}/{s['p99_ms']:.2f}/{s['max_ms']:.1f}"
                print(f"{task:4} {phase:9} {fmt(py[phase]):>26} {fmt(c[phase]):>26}")
            print(f"     peak memory of the replay {rep.summary['peak_memory_kB'] / 1024:.1f} MB; "
                  f"commands bit for bit on {cmp['bitwise_equal_steps']}/{cmp['steps']} steps")
    print(f"exported source {sizes['source_bytes'] / 1e6:.2f} MB (generated C "
          f"{sizes['generated_c_bytes'] / 1e6:.2f} MB), library {sizes['library_bytes'] / 1e6:.2f} MB "
          f"(+ solver libraries {sizes['solver_libraries_bytes'] / 1e6:.2f} MB)")
    cfg = export_config()
    result = {"settings": {"mode": cfg.mode, "t_final_s": args.t_final, "seed": args.seed,
                           "environment": "sea", "sensor": "gps",
                           "compile_flags": list(cfg.compile_flags) or ["-O2"]},
              "tasks": tasks, "sizes": sizes, "machine": machine_info(),
              "compiler": compiler_identity(cfg).splitlines()[:2],
              "compiler_argv": list(compiler_argv(cfg))}
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
