"""Golden metrics that the architecture refactor (issue 14) keeps bit-identical.

``campaign_reduced.json``: ``vereniki compare`` on both tasks with ``mbpid``, ``bs``, ``lmpc``,
``lmpc+qp``, ``lmpc-constrained`` and ``nmpc`` (generated C), 120 s, 2 seeds, realistic sea and
GPS sensor. ``reproduce_quick.json``: the numbers of ``vereniki reproduce --quick``. Both hold
``metrics.json`` without its timing keys and campaign header (:func:`deterministic`, written
here on purpose rather than imported, so that it cannot move with the code it checks).

Record (only when a change of behaviour is intended; say why in the commit)::

    python tests/study/golden/record.py              # both files
    python tests/study/golden/record.py --only campaign

Check the working tree against them (what ``tests/study/test_golden.py`` runs)::

    python tests/study/golden/record.py --check [--only campaign]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

GOLDEN_CONTROLLERS = ("mbpid", "bs", "lmpc", "lmpc+qp", "lmpc-constrained", "nmpc")
CASES = {
    "campaign": ("campaign_reduced.json",
                 ["compare", "--task", "all", "--controllers", ",".join(GOLDEN_CONTROLLERS),
                  "--seeds", "2", "--t-final", "120", "--no-figures", "--quiet"]),
    "quick": ("reproduce_quick.json", ["reproduce", "--quick", "--no-figures", "--quiet"]),
}
#: Keys whose values measure compute time (or the campaign's bookkeeping), never behaviour.
TIMING_KEYS = frozenset({"solve_time_median_ms", "solve_time_max_ms", "wall_time_s",
                         "sim_seconds_per_wall_second", "campaign", "std_timing"})


def deterministic(obj):
    """``obj`` without :data:`TIMING_KEYS`, recursively."""
    if isinstance(obj, dict):
        return {k: deterministic(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [deterministic(v) for v in obj]
    return obj


def run_case(name: str, out: Path, jobs: int | None = None) -> dict:
    """Run case ``name`` with the CLI into ``out``; its deterministic ``metrics.json``."""
    args = list(CASES[name][1]) + ["--out", str(out)]
    if jobs is not None:
        args += ["--jobs", str(jobs)]
    env = dict(os.environ, VERENIKI_NMPC_CODEGEN="1", MPLBACKEND="Agg")  # as a user runs it
    subprocess.run([sys.executable, "-m", "sim.cli", *args], check=True, env=env)
    return deterministic(json.loads((out / "metrics.json").read_text()))


def load(name: str) -> dict:
    return json.loads((HERE / CASES[name][0]).read_text())


def differences(a, b, path: str = "", out: list | None = None) -> list[str]:
    """Paths at which ``b`` (new) differs from ``a`` (golden), values compared exactly.

    A key only in ``b`` is not a difference: ``metrics.json`` may gain keys (e.g. a new
    controller setting recorded in ``controllers.<name>.config``), never lose or rename one.
    """
    out = [] if out is None else out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(a):
            if k not in b:
                out.append(f"{path}.{k}: only in golden")
            else:
                differences(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            differences(x, y, f"{path}[{i}]", out)
    elif a != b or type(a) is not type(b):
        out.append(f"{path}: golden {a!r} != new {b!r}")
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--only", choices=tuple(CASES))
    p.add_argument("--check", action="store_true", help="compare instead of recording")
    a = p.parse_args()
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name in ([a.only] if a.only else CASES):
            m = run_case(name, Path(tmp) / name)
            if a.check:
                diff = differences(load(name), m)
                print(f"{name}: {'identical' if not diff else f'{len(diff)} differences'}")
                for d in diff[:40]:
                    print("  ", d)
                bad += bool(diff)
            else:
                (HERE / CASES[name][0]).write_text(json.dumps(m, indent=1, sort_keys=True) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
