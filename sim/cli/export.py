"""``vereniki export``: the NMPC written out as a standalone C project
(:func:`ocp.nmpc.export.write_project`) and, with ``--verify``, checked against the Python
NMPC on recorded sea runs (:mod:`sim.deploy`)."""

from __future__ import annotations

import json
import shutil
import sys

from ocp.nmpc.codegen import compiler_available
from ocp.nmpc.export import export_config, write_project
from ocp.nmpc.export.library import build_library

from ..deploy import VERIFY_FAULTS, compare, record, replay
from ..io import atomic_write
from ..tasks import PAPER_TASKS
from .options import UsageError
from .outdir import prepare_out

__all__ = ["cmd_export"]


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cmd_export(args) -> int:
    """Write the project; with ``--verify`` build it (the same sources in the codegen cache,
    with the tests' fault hook as well), replay a recorded Python run of each task through its
    ``examples/replay`` and require the same commands (relative 1e-9) and statuses."""
    settings = dict(args.set)
    cfg = export_config(settings)             # a bad setting: one line, exit 2, no files
    if args.verify and not compiler_available(cfg):
        raise UsageError("--verify needs a C compiler (gcc or clang on PATH, or CC)")
    out = prepare_out(args.out, "--out")
    info = write_project(out, settings)
    generated = sum((out / p).stat().st_size for p in info.functions.values())
    print(f"wrote {out}: mode={cfg.mode}, {len(info.functions)} generated Functions "
          f"({generated / 1e6:.1f} MB of C), the driver src/vereniki_nmpc.c, the API "
          f"include/vereniki_nmpc.h, lib/ ({', '.join(info.libraries)}), examples/replay.c")
    print(f"build: make -C {out}   (or cmake -S {out} -B {out}/build)")
    if not args.verify:
        return 0
    project = build_library(settings, notify=_stderr)
    for sub in ("src", "lib", "examples"):       # the build of these sources, into --out
        for f in (project / sub).iterdir():
            if (f.is_file() and not f.is_symlink() and "_hooks" not in f.name
                    and not (out / sub / f.name).exists()):
                shutil.copy(f, out / sub / f.name)   # newer than the sources: make is done
    print(f"built {out / 'lib' / 'libvereniki_nmpc.so'} and {out / 'examples' / 'replay'} "
          "(the cache's build of the same content)")
    results, ok = {}, True
    for task in PAPER_TASKS:
        _stderr(f"verify: Task {task}, {args.t_final:g} s of the Python NMPC in the sea (GPS), "
                "then its replay in C ...")
        rec = record(task, settings, args.t_final, args.seed, VERIFY_FAULTS)
        rep = replay(project, rec, out / "verify")
        cmp = compare(rec, rep)
        faults = {f"{kind}@{k}": rep.status[k] for kind in ("nan", "implausible", "solver")
                  for k in getattr(VERIFY_FAULTS, kind) if k < len(rep.status)}
        results[task] = {**cmp, "faults": faults, "c_timing": rep.summary}
        good = not cmp["beyond_tolerance"] and not cmp["status_differs"]
        ok = ok and good
        s = rep.summary
        print(f"Task {task}: {cmp['steps']} steps, {cmp['bitwise_equal_steps']} bit for bit, "
              f"largest relative difference {cmp['max_rel_diff']:.3g} (allowed {cmp['rtol']:g}), "
              f"statuses {'the same' if not cmp['status_differs'] else 'DIFFER'}; faults "
              + ", ".join(f"{k} -> {v}" for k, v in faults.items()))
        print(f"  C: vn_prepare p50 {s['vn_prepare']['p50_ms']:.3f} ms, p99 "
              f"{s['vn_prepare']['p99_ms']:.3f}, max {s['vn_prepare']['max_ms']:.3f}; "
              f"vn_feedback p50 {s['vn_feedback']['p50_ms']:.3f} ms, p99 "
              f"{s['vn_feedback']['p99_ms']:.3f}, max {s['vn_feedback']['max_ms']:.3f}; "
              f"peak memory {s['peak_memory_kB'] / 1024:.1f} MB")
    text = json.dumps(results, indent=1, default=float)
    atomic_write(out / "verify" / "verify.json", lambda f: f.write(text))
    if not ok:
        print("vereniki: error: the exported NMPC does not reproduce the Python NMPC (see "
              f"{out / 'verify' / 'verify.json'})", file=sys.stderr)
        return 1
    print(f"verified: the export reproduces the Python NMPC ({out / 'verify' / 'verify.json'})")
    return 0
