"""Start-up time of the ``vereniki`` command: ``--help``, ``run --help``, ``--version`` and a
one-line option error (the median wall time of N fresh subprocesses each), and the import time
of ``sim.cli``, per source tree, so that one run gives a before/after comparison.

The targets: ``vereniki --help`` <= 0.5 s, ``vereniki run --help`` <= 1 s. This is a timing
script, not a test: it prints a table and writes ``benchmarks/results/cli_startup.json`` with
the machine's description; it asserts nothing about time.

Usage::

    python benchmarks/cli_startup.py                          # this tree
    python benchmarks/cli_startup.py --pythonpath /work/main  # ... and another tree
    python benchmarks/cli_startup.py --runs 21
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results" / "cli_startup.json"
sys.path.insert(0, str(ROOT))
from sim.io import machine_info  # noqa: E402  (the timed trees run in their own processes)

#: What is timed: label -> the command's arguments.
CASES = {
    "vereniki --help": ["--help"],
    "vereniki run --help": ["run", "--help"],
    "vereniki --version": ["--version"],
    "vereniki run --t-final abc (error)": ["run", "--t-final", "abc"],
}
#: The exit code each case should give (a tree without the option gives another: noted).
EXPECTED_EXIT = {"vereniki run --t-final abc (error)": 2}
IMPORT = "import time; t = time.perf_counter(); import sim.cli; print(time.perf_counter() - t)"


def _env(tree: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    env.pop("PYTHONSTARTUP", None)
    return env


def _summary(times: list[float], **extra) -> dict:
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times),
            **extra}


def time_command(trees: list[Path], args: list[str], runs: int, cwd: str) -> dict:
    """Per tree, the median, min and max wall time [s] of ``python -m sim.cli ARGS`` over
    ``runs`` runs; the trees take turns run by run, so that a change of the machine's load
    falls on each alike."""
    times = {t: [] for t in trees}
    last = {}
    for _ in range(runs):
        for tree in trees:
            t = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "sim.cli", *args], capture_output=True,
                               text=True, env=_env(tree), cwd=cwd)
            times[tree].append(time.perf_counter() - t)
            line = (r.stderr.strip().splitlines() or r.stdout.strip().splitlines() or [""])[-1]
            last[tree] = (r.returncode, line[:160])
    return {t: _summary(times[t], exit_code=last[t][0], last_line=last[t][1]) for t in trees}


def time_import(trees: list[Path], runs: int, cwd: str) -> dict:
    """Per tree, the import time [s] of ``sim.cli`` in a fresh interpreter (taking turns)."""
    times = {t: [] for t in trees}
    for _ in range(runs):
        for tree in trees:
            r = subprocess.run([sys.executable, "-c", IMPORT], capture_output=True, text=True,
                               env=_env(tree), cwd=cwd, check=True)
            times[tree].append(float(r.stdout.strip()))
    return {t: _summary(times[t]) for t in trees}


def heavy_modules(tree: Path, cwd: str) -> list[str]:
    """Which of the heavy modules ``vereniki --help`` imports (``-X importtime``)."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "sim.cli", "--help"],
                       capture_output=True, text=True, env=_env(tree), cwd=cwd)
    names = {ln.rsplit("|", 1)[-1].strip() for ln in r.stderr.splitlines() if "|" in ln}
    return sorted(m for m in ("casadi", "scipy", "matplotlib", "sim.study", "numpy") if m in names)


def _commit(tree: Path) -> str:
    """The tree's git commit (short), or "" outside git: what the tree's row measured."""
    r = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                       capture_output=True, text=True)
    return r.stdout.strip() if r.returncode == 0 else ""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=11, help="subprocesses per case (default 11)")
    p.add_argument("--pythonpath", action="append", default=[], metavar="DIR",
                   help="a further source tree to time (repeatable), e.g. the main checkout")
    p.add_argument("--out", type=Path, default=RESULTS, help="results JSON")
    a = p.parse_args(argv)
    trees = [ROOT] + [Path(t).resolve() for t in a.pythonpath]
    results: dict = {str(t): {} for t in trees}
    with tempfile.TemporaryDirectory() as cwd:
        for label, args in CASES.items():
            for tree, r in time_command(trees, args, a.runs, cwd).items():
                results[str(tree)][label] = r
        for tree, r in time_import(trees, a.runs, cwd).items():
            results[str(tree)]["import sim.cli"] = r
        for tree in trees:
            results[str(tree)]["heavy modules on --help"] = heavy_modules(tree, cwd)
    labels = [*CASES, "import sim.cli"]
    w = max(len(x) for x in labels)
    print(f"{'median of ' + str(a.runs) + ' runs [s]':<{w}}  " + "  ".join(
        f"{str(t)[-28:]:>28}" for t in trees))
    for label in labels:
        cells = []
        for t in trees:
            r = results[str(t)][label]
            code = r.get("exit_code", 0)
            note = "" if code == EXPECTED_EXIT.get(label, 0) else f" (exit {code})"
            cells.append(f"{r['median_s']:.3f}{note}".rjust(28))
        print(f"{label:<{w}}  " + "  ".join(cells))
    for t in trees:
        heavy = results[str(t)]["heavy modules on --help"]
        print(f"  {t}: --help imports "
              f"{', '.join(heavy) or 'none of numpy, casadi, scipy, matplotlib, sim.study'}")
    doc = {"benchmark": "cli_startup", "runs": a.runs, "trees": [str(t) for t in trees],
           "tree_commits": {str(t): _commit(t) for t in trees},
           "targets_s": {"vereniki --help": 0.5, "vereniki run --help": 1.0},
           "results": results, "machine": machine_info(),
           "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"written {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
