"""The benchmark OCP's real-time step with the dynamics' curvature in the jets' variables alone
(``benchmarks/bench_ocp.py``, ``hessian="jets"``): the closed loop of the exact-Hessian step,
in memory, to well within the plant's own scale, with no fallback."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))

import bench_ocp as bo  # noqa: E402

from model import Platform  # noqa: E402


@pytest.fixture(scope="module")
def ocp():
    return bo.BenchOCP(Platform(), N=20)


def _loop(ocp, hessian, steps=12):
    rti = ocp.rti_function("qrqp", hessian=hessian)
    ctrl = bo.BenchController(ocp, rti, cold=bo.InMemory(ocp, "fatrop"),
                              rescue=[bo.InMemory(ocp, "sqp")], accept="rti")
    return bo.closed_loop(ocp, ctrl.step, steps)


def test_the_jets_hessian_step_follows_the_exact_ones_closed_loop(ocp):
    exact, jets = _loop(ocp, "exact"), _loop(ocp, "jets")
    for loop in (exact, jets):
        assert [i["attempts"] for i in loop["infos"][1:]] == [1] * (len(loop["infos"]) - 1)
    # the same start (the converged first step), then the platform within 1 cm of the exact
    # step's on the 28 m approach: the Hessians differ, the fixed point does not
    np.testing.assert_array_equal(exact["x"][1], jets["x"][1])
    dx = np.abs(np.asarray(exact["x"]) - np.asarray(jets["x"]))[:, :2].max()
    assert 0 < dx < 1e-2, dx
    H = {h: ocp.rti_function("qrqp", hessian=h) for h in bo.RTI_HESSIANS}
    assert H["jets"].name() != H["exact"].name()        # two generated builds, two names


def test_an_unknown_hessian_is_refused(ocp):
    with pytest.raises(ValueError, match="hessian='gn' is not known"):
        ocp.rti_function("qrqp", hessian="gn")
