"""Short sea and calm closed-loop runs keep their recorded trajectories
(``tests/sim/reference/record.py``), each series within the spread that rounding-level
perturbations give it, so that a change of processor passes and a change of behaviour does not.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

_spec = importlib.util.spec_from_file_location(
    "trajectory_record", Path(__file__).resolve().parent / "reference" / "record.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)


@pytest.fixture(scope="module")
def recorded():
    with np.load(reference.FILE) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def spread():
    return reference.load_spread()


def excess(name: str, new: np.ndarray, ref: np.ndarray, spread: dict) -> float:
    """The worst column's deviation beyond its tolerance (<= 0: within)."""
    return float((reference.column_deviation(new, ref) - reference.tolerance(name, spread)).max())


@pytest.mark.parametrize("case", reference.CASES, ids=lambda c: reference.case_name(*c))
def test_trajectory_matches_the_recording(case, recorded, spread):
    new = reference.run_case(*case)
    name = reference.case_name(*case)
    for key, value in new.items():
        ref = recorded[f"{name}.{key}"]
        assert value.shape == ref.shape, key
        dev = reference.column_deviation(value, ref).max()
        assert excess(f"{name}.{key}", value, ref, spread) <= 0, (
            f"{name}.{key}: relative deviation {dev:.3g} beyond its tolerance")


def test_the_spread_covers_every_series(recorded, spread):
    assert set(spread) == set(recorded)
    for name, s in spread.items():
        assert len(s) == recorded[name].shape[1] and min(s) >= 0
    for case in reference.CASES:
        # a perturbation of the last bit moves a 30 s closed loop, or it did not run
        name = reference.case_name(*case)
        assert max(max(spread[f"{name}.{k}"]) for k in ("x", "u")) > 0, name


def test_a_one_percent_gain_change_is_caught(recorded, spread):
    from ocp.classical.mbpid import MBPIDConfig
    kp = tuple(1.01 * k for k in MBPIDConfig().kp)
    case = ("A", "mbpid", "sea")
    new = reference.run_case(*case, settings={"kp": kp})
    name = reference.case_name(*case)
    assert excess(f"{name}.x", new["x"], recorded[f"{name}.x"], spread) > 0
    assert excess(f"{name}.u", new["u"], recorded[f"{name}.u"], spread) > 0
