"""Record the golden metrics that the architecture refactor must keep bit-identical.

Run from the repository root on the code whose behaviour is the reference::

    python tests/golden/record.py            # both files
    python tests/golden/record.py --only campaign

``campaign_reduced.json``: both tasks, ``mbpid``, ``bs``, ``lmpc``, ``lmpc+qp``,
``lmpc-constrained`` and ``nmpc``, 120 s, 2 seeds, realistic sea and GPS sensor (performance
study). ``reproduce_quick.json``: the numbers of ``vereniki reproduce --quick``. Both hold the
deterministic view of ``metrics.json`` (no timing keys, no campaign header). Regenerate them only
when a change of behaviour is intended, and say why in the commit.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

GOLDEN_CONTROLLERS = ("mbpid", "bs", "lmpc", "lmpc+qp", "lmpc-constrained", "nmpc")
GOLDEN_ARGS = ["compare", "--task", "all", "--controllers", ",".join(GOLDEN_CONTROLLERS),
               "--seeds", "2", "--t-final", "120", "--no-figures", "--quiet"]
QUICK_ARGS = ["reproduce", "--quick", "--no-figures", "--quiet"]


def deterministic(metrics: dict) -> dict:
    from sim.campaign import deterministic_view   # the module that provides it at record time

    return deterministic_view(metrics)


def run_cli(args: list[str], out: Path) -> dict:
    cmd = [sys.executable, "-m", "sim.cli", *args, "--out", str(out)]
    subprocess.run(cmd, check=True)
    return json.loads((out / "metrics.json").read_text())


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--only", choices=("campaign", "quick"))
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if a.only in (None, "campaign"):
            m = run_cli(GOLDEN_ARGS, Path(tmp) / "c")
            (HERE / "campaign_reduced.json").write_text(
                json.dumps(deterministic(m), indent=1, sort_keys=True) + "\n")
        if a.only in (None, "quick"):
            m = run_cli(QUICK_ARGS, Path(tmp) / "q")
            (HERE / "reproduce_quick.json").write_text(
                json.dumps(deterministic(m), indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
