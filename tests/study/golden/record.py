"""Golden metrics: a change of behaviour shows, a change of processor does not.

``campaign_reduced.json``: ``vereniki compare`` on both tasks with ``mbpid``, ``bs``, ``lmpc``,
``lmpc+qp``, ``lmpc-constrained`` and ``nmpc`` (generated C), 120 s, 2 seeds, realistic sea and
GPS sensor. ``reproduce_quick.json``: the numbers of ``vereniki reproduce --quick``. Both hold
``metrics.json`` without its timing keys and campaign header (:func:`tolerance.deterministic`).

``spread.json`` holds, per case, how far each value moved when the golden cases were re-run
with rounding-level perturbations (:func:`perturbations`: NumPy's SIMD dispatch lowered one
group at a time, the plant's mass moved by one unit of the last place); the default check
allows each value ten times its spread (:mod:`tolerance`).

Record (only when a change of behaviour is intended; say why in the commit), then measure the
spread anew::

    python tests/study/golden/record.py              # both files
    python tests/study/golden/record.py --only campaign
    python tests/study/golden/record.py --spread [--openblas]

Check the working tree against them (what ``tests/study/test_golden.py`` runs), or bit for bit
on the recording machine (for refactors)::

    python tests/study/golden/record.py --check [--exact] [--only campaign]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"golden_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tolerance = _load("tolerance")
deterministic = tolerance.deterministic

GOLDEN_CONTROLLERS = ("mbpid", "bs", "lmpc", "lmpc+qp", "lmpc-constrained", "nmpc")
CASES = {
    "campaign": ("campaign_reduced.json",
                 ["compare", "--task", "all", "--controllers", ",".join(GOLDEN_CONTROLLERS),
                  "--seeds", "2", "--t-final", "120", "--no-figures", "--quiet"]),
    "quick": ("reproduce_quick.json", ["reproduce", "--quick", "--no-figures", "--quiet"]),
}
SPREAD_FILE = HERE / "spread.json"
#: NumPy's dispatch groups, lowest first (NumPy 2.4 names; older names are ignored silently).
DISPATCH_GROUPS = ("X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR")
_EPS = 2.0 ** -52
#: The plant's mass factors of the perturbed runs: one and two units of the last place above 1,
#: one below (1 - 2**-53 is the next float below 1).
MASS_FACTORS = (1.0 + _EPS, 1.0 + 2 * _EPS, 1.0 - _EPS / 2)

# The CLI with the plant's mass scaled: sim.simulate.simulate wrapped before the study imports it.
_RUNNER = """
import sys
factor = float(sys.argv[1])
if factor != 1.0:
    import importlib
    module = importlib.import_module("sim.simulate")
    plain = module.simulate
    def simulate(*args, mass_factor=1.0, **kwargs):
        return plain(*args, mass_factor=mass_factor * factor, **kwargs)
    module.simulate = simulate
from sim.cli import main
sys.exit(main(sys.argv[2:]))
"""


def dispatch_found() -> list[str]:
    """NumPy's dispatch groups that this CPU runs, lowest first."""
    from numpy._core._multiarray_umath import __cpu_features__
    return [g for g in DISPATCH_GROUPS if __cpu_features__.get(g)]


def dispatch_ladder() -> list[str]:
    """``NPY_DISABLE_CPU_FEATURES`` values that lower NumPy's dispatch one group at a time."""
    found = dispatch_found()
    return [" ".join(found[i:]) for i in range(len(found) - 1, -1, -1)]


def perturbations(openblas: bool = False) -> dict[str, dict]:
    """Name -> ``{"env": ..., "mass_factor": ...}`` of each perturbed run."""
    out = {f"NPY_DISABLE_CPU_FEATURES={v}": {"env": {"NPY_DISABLE_CPU_FEATURES": v}}
           for v in dispatch_ladder()}
    for f in MASS_FACTORS:
        out[f"plant mass x {f!r}"] = {"mass_factor": f}
    if openblas:
        # another OpenBLAS kernel, in this command only: unset where the machine sets one
        if os.environ.get("OPENBLAS_CORETYPE"):
            out["OpenBLAS kernel detected"] = {"unset": ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
        else:
            out["OPENBLAS_CORETYPE=Haswell"] = {"env": {"OPENBLAS_CORETYPE": "Haswell"}}
    return out


def run_case(name: str, out: Path, jobs: int | None = None, **perturbation) -> dict:
    """Run case ``name`` with the CLI into ``out``; its deterministic ``metrics.json``."""
    args = list(CASES[name][1])
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    return run_cli(args, out, **perturbation)


def environment(env: dict | None = None, unset: tuple = (), **fixed) -> dict:
    """This process's environment with a perturbation's variables set (``env``, ``fixed``) and
    removed (``unset``): what a perturbed run is started with."""
    out = dict(os.environ, **fixed, **(env or {}))
    for k in unset:
        out.pop(k, None)
    return out


def run_cli(args: list, out: Path, *, env: dict | None = None, mass_factor: float = 1.0,
            unset: tuple = ()) -> dict:
    """``vereniki ARGS --out OUT`` as a user runs it (the plant's mass times ``mass_factor``);
    its deterministic ``metrics.json``."""
    args = list(args) + ["--out", str(out)]
    full_env = environment(env, unset, VERENIKI_NMPC_CODEGEN="1", MPLBACKEND="Agg")
    subprocess.run([sys.executable, "-c", _RUNNER, repr(mass_factor), *args], check=True,
                   env=full_env)
    return deterministic(json.loads((out / "metrics.json").read_text()))


def load(name: str) -> dict:
    return json.loads((HERE / CASES[name][0]).read_text())


def load_spread(name: str) -> dict:
    """path -> measured deviation of case ``name`` (empty where none was measured)."""
    if not SPREAD_FILE.exists():
        return {}
    return json.loads(SPREAD_FILE.read_text())["cases"].get(name, {}).get("spread", {})


def differences(golden: dict, new: dict, name: str | None = None, exact: bool = False) -> list:
    """The differences of ``new`` from ``golden``: exactly, or within case ``name``'s spread."""
    spread = load_spread(name) if name is not None else {}
    return tolerance.differences(golden, new, spread, exact=exact)


def machine() -> dict:
    """What the spread was measured on."""
    import casadi
    import numpy as np

    from sim.io import cpu_model
    return {"cpu": cpu_model(), "machine": platform.machine(), "numpy": np.__version__,
            "numpy_dispatch": dispatch_found(), "casadi": casadi.__version__,
            "python": platform.python_version(),
            "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE")}


def measure_spread(names, tmp: Path, openblas: bool) -> dict:
    """Run every case plainly and under each perturbation; the spread record."""
    record = {"safety": tolerance.SAFETY, "floor_rel": tolerance.FLOOR_REL,
              "machine": machine(), "cases": {}}
    runs_under = perturbations(openblas)
    for name in names:
        base = run_case(name, tmp / f"{name}-base")
        runs = []
        for i, (label, p) in enumerate(runs_under.items()):
            print(f"{name}: {label}", flush=True)
            runs.append(run_case(name, tmp / f"{name}-{i}", env=p.get("env"),
                                 mass_factor=p.get("mass_factor", 1.0), unset=p.get("unset", ())))
        spread, unstable = tolerance.spread_of(base, runs)
        moved = {p: v for p, v in sorted(spread.items()) if v > 0}
        gold = tolerance.differences(load(name), base, moved)
        record["cases"][name] = {"perturbations": list(runs_under),
                                 "values": len(spread), "moved": len(moved),
                                 "unstable": unstable, "golden_outside": gold, "spread": moved}
        print(f"{name}: {len(moved)} of {len(spread)} values moved; {len(unstable)} differences "
              f"of structure or text; the golden record {'is within' if not gold else 'is NOT within'}"
              f" the tolerances", flush=True)
    return record


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", choices=tuple(CASES))
    p.add_argument("--check", action="store_true", help="compare instead of recording")
    p.add_argument("--exact", action="store_true", help="with --check: bit for bit")
    p.add_argument("--spread", action="store_true", help="measure the spread (spread.json)")
    p.add_argument("--openblas", action="store_true",
                   help="with --spread: one more run with another OpenBLAS kernel")
    p.add_argument("--lowered-dispatch", action="store_true",
                   help="print the NPY_DISABLE_CPU_FEATURES value that lowers NumPy's SIMD "
                        "dispatch by one group on this CPU, and exit")
    a = p.parse_args()
    if a.lowered_dispatch:
        ladder = dispatch_ladder()
        print(ladder[0] if ladder else "")
        return 0
    names = [a.only] if a.only else list(CASES)
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        if a.spread:
            record = measure_spread(names, Path(tmp), a.openblas)
            if SPREAD_FILE.exists() and a.only:
                record["cases"] = {**json.loads(SPREAD_FILE.read_text())["cases"],
                                   **record["cases"]}
            SPREAD_FILE.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
            return 1 if any(c["unstable"] for c in record["cases"].values()) else 0
        for name in names:
            m = run_case(name, Path(tmp) / name)
            if a.check:
                diff = differences(load(name), m, None if a.exact else name, exact=a.exact)
                verdict = (f"{len(diff)} differences" if diff else
                           "identical" if a.exact else "within tolerance")
                print(f"{name}: {verdict}")
                for d in diff[:40]:
                    print("  ", d)
                bad += bool(diff)
            else:
                (HERE / CASES[name][0]).write_text(json.dumps(m, indent=1, sort_keys=True) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
