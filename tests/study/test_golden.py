"""Behaviour is kept: golden metrics of a reduced campaign and of ``vereniki reproduce --quick``.

``metrics.json`` of both must match ``tests/study/golden/*.json`` (timing keys excluded) within
each value's tolerance: ten times the spread that rounding-level perturbations give it
(``tests/study/golden/spread.json``), so that the check passes on any x86-64 machine and still
catches a change of behaviour. Bit-identity is the opt-in check for refactors on one machine:
``python tests/study/golden/record.py --check --exact``.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "golden_record", Path(__file__).resolve().parent / "golden" / "record.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)
tolerance = golden.tolerance


@pytest.mark.parametrize("case", sorted(golden.CASES))
def test_metrics_match_the_golden_record_within_their_spread(case, tmp_path):
    new = golden.run_case(case, tmp_path / case)
    diff = golden.differences(golden.load(case), new, case)
    assert not diff, f"{len(diff)} differences, first: " + "; ".join(diff[:5])


def test_the_spread_covers_the_golden_values():
    record = json.loads(golden.SPREAD_FILE.read_text())
    for case in golden.CASES:
        entry = record["cases"][case]
        leaves = tolerance.numeric_leaves(golden.load(case))
        assert set(entry["spread"]) <= set(leaves)           # measured on these very values
        assert entry["moved"] > 0 and not entry["unstable"] and not entry["golden_outside"]
        assert all(v > 0 and math.isfinite(v) for v in entry["spread"].values())


def _mbpid_task_a(tmp: Path, *settings: str) -> dict:
    """``performance.A.mbpid`` of the campaign case run for that one cell."""
    args = ["compare", "--task", "A", "--controllers", "mbpid", "--seeds", "2",
            "--t-final", "120", "--no-figures", "--quiet", *settings]
    return golden.run_cli(args, tmp)["performance"]["A"]["mbpid"]


def test_a_one_percent_gain_change_is_caught(tmp_path):
    from ocp.classical.mbpid import MBPIDConfig
    cell = golden.load("campaign")["performance"]["A"]["mbpid"]
    spread = golden.load_spread("campaign")
    path = ".performance.A.mbpid"
    same = _mbpid_task_a(tmp_path / "same")
    assert tolerance.differences(cell, same, spread, path=path) == []
    kp = ",".join(repr(1.01 * float(k)) for k in MBPIDConfig().kp)
    changed = _mbpid_task_a(tmp_path / "kp", "--set", f"mbpid.kp={kp}")
    caught = tolerance.differences(cell, changed, spread, path=path)
    assert any(".E_J:" in d or ".G:" in d for d in caught), caught


def test_the_comparison_finds_a_changed_value():
    ref = golden.load("campaign")
    spread = golden.load_spread("campaign")
    assert golden.differences(ref, ref, "campaign") == []
    assert golden.differences(ref, ref, exact=True) == []
    # the most chaotic cell's tolerance, and the tightest one, each just passed and just missed
    chaotic = max((p for p in spread if "[" not in p and "#" not in p), key=spread.get)
    for path in (chaotic, ".performance.A.mbpid.E_J"):
        keys = path.lstrip(".").split(".")
        for factor, found in ((0.5, False), (2.0, True)):
            changed = tolerance.deterministic(ref)
            parent = changed
            for k in keys[:-1]:
                parent = parent[k]
            a = parent[keys[-1]]
            parent[keys[-1]] = a + factor * tolerance.allowed(path, a, spread)
            assert bool(golden.differences(ref, changed, "campaign")) is found, (path, factor)
            assert golden.differences(ref, changed, exact=True)        # bit for bit: always
    renamed = tolerance.deterministic(ref)
    renamed["performance"]["A"]["mbpid"]["E_J_renamed"] = renamed["performance"]["A"]["mbpid"].pop("E_J")
    assert any("E_J: only in golden" in d for d in golden.differences(ref, renamed, "campaign"))
    added = tolerance.deterministic(ref)
    added["performance"]["A"]["mbpid"]["a_new_key"] = 1.0          # keys may be added
    assert golden.differences(ref, added, "campaign") == []
    flipped = tolerance.deterministic(ref)
    cell = flipped["performance"]["A"]["mbpid"]
    cell["in_target_at_end"] = not cell["in_target_at_end"]
    assert golden.differences(ref, flipped, "campaign")             # booleans exactly


def test_a_printed_number_may_move_by_its_last_digit_only():
    spread = {}
    same = "Task A: NMPC 40.52 MJ vs MPC (Laguerre) 25.26 MJ (+60.4 %)"
    assert tolerance.differences(same, same.replace("40.52", "40.53"), spread) == []
    assert tolerance.differences(same, same.replace("40.52", "40.54"), spread)
    assert tolerance.differences(same, same.replace("NMPC", "BS"), spread)
    assert tolerance.printed_unit("2.299e+06") == pytest.approx(1e3)
    assert tolerance.printed_unit("1454") == 1.0
