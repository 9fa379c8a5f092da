"""The acados peer (benchmarks/peers) solves the benchmark OCP itself: its dynamics and costs
equal the project's on random points, and the equivalence check of its first control passes
for the same problem and fails when one of its weights is perturbed.

Needs the ``comma-deps-acados`` wheel (installed on first use into the project's cache, so a
network the first time) and a C compiler; skipped with the reason otherwise. It builds acados'
solvers (about 30 s each problem on first use), so it is kept out of the default run:
``python -m pytest -m peer tests/benchmarks``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path[:0] = [str(BENCH), str(BENCH / "peers")]

import bench_ocp as bo  # noqa: E402
import client  # noqa: E402

from model import Platform  # noqa: E402

pytestmark = pytest.mark.peer

STEPS = 21


@pytest.fixture(scope="module")
def ocp():
    return bo.BenchOCP(Platform())


def _peer(perturb=None):
    try:
        return client.AcadosPeer("exact", perturb=perturb, log=lambda s: print(s))
    except client.PeerUnavailable as exc:
        print(f"acados peer unavailable: {exc}")
        pytest.skip(f"acados peer unavailable: {exc}")


def _run(peer, ocp):
    ctrl = client.PeerController(peer)
    ctrl.reset()
    res: dict = {}
    for _ in bo.closed_loop_steps(ocp, ctrl.step, STEPS, res):
        pass
    return res, client.equivalence(peer, ocp, res["x"][:STEPS], every=10)


def test_the_peer_solves_the_projects_ocp(ocp):
    peer = _peer()
    try:
        chk = client.check_expressions(peer, ocp)
        res, eq = _run(peer, ocp)
    finally:
        peer.close()
    assert chk["dynamics_max_rel_diff"] < 1e-12
    assert chk["stage_cost_max_rel_diff"] < 1e-12 and chk["terminal_cost_max_rel_diff"] < 1e-12
    assert chk["bounds_max_abs_diff"] == 0.0 and chk["other_commands_unbounded"]
    assert eq["passed"], eq
    # the loop is the benchmark's: it approaches the origin from 28 m
    assert np.hypot(*res["x"][-1, :2]) < np.hypot(*res["x"][0, :2]) - 5.0


def test_the_equivalence_check_fails_for_a_perturbed_weight(ocp):
    peer = _peer(perturb=(2, 1.01))          # the heading weight, one per cent more
    try:
        _, eq = _run(peer, ocp)
    finally:
        peer.close()
    assert not eq["passed"]
    assert eq["max_rel_diff"] > 10 * eq["rtol"]
