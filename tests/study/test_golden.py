"""The refactor keeps behaviour: golden metrics recorded before the architecture change.

A reduced campaign (both tasks, six controllers, 120 s, 2 seeds, sea and GPS, the NMPC's
generated C) and ``vereniki reproduce --quick`` must give ``metrics.json`` bit-identical to
``tests/study/golden/*.json`` (timing keys excluded). How they were recorded, and how to
re-record them when a change of behaviour is intended: ``tests/study/golden/record.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "golden_record", Path(__file__).resolve().parent / "golden" / "record.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


@pytest.mark.parametrize("case", sorted(golden.CASES))
def test_metrics_are_bit_identical_to_the_golden_record(case, tmp_path):
    new = golden.run_case(case, tmp_path / case)
    diff = golden.differences(golden.load(case), new)
    assert not diff, f"{len(diff)} differences, first: " + "; ".join(diff[:5])


def test_the_comparison_finds_a_changed_value():
    ref = golden.load("campaign")
    changed = golden.deterministic(ref)
    cell = changed["performance"]["A"]["mbpid"]
    key = next(k for k, v in cell.items() if isinstance(v, float))
    cell[key] = cell[key] * (1 + 1e-15) + 1e-300
    assert golden.differences(ref, changed)
    assert golden.differences(ref, ref) == []
    renamed = golden.deterministic(ref)
    renamed["performance"]["A"]["mbpid"]["E_J_renamed"] = renamed["performance"]["A"]["mbpid"].pop("E_J")
    assert any("E_J: only in golden" in d for d in golden.differences(ref, renamed))
    added = golden.deterministic(ref)
    added["performance"]["A"]["mbpid"]["a_new_key"] = 1.0          # keys may be added
    assert golden.differences(ref, added) == []
