"""A campaign cell from its runs (``sim.study.paper.aggregate``)."""

import pytest

from sim.study.paper.aggregate import aggregate_records


def record(seed: int, **metrics) -> dict:
    return {"key": f"k{seed}", "status": "ok", "spec": {"seed": seed, "settings": {}},
            "metrics": metrics, "config": {}}


def test_a_cell_averages_the_loops_wall_and_cpu_time_over_its_seeds():
    cell = aggregate_records([record(0, wall_time_s=1.0, cpu_time_s=0.5, PI=2.0),
                              record(1, wall_time_s=3.0, cpu_time_s=1.5, PI=4.0)])
    assert cell["wall_time_s"] == pytest.approx(2.0)
    assert cell["cpu_time_s"] == pytest.approx(1.0)
    assert cell["std"]["cpu_time_s"] == pytest.approx(0.7071, rel=1e-4)
    assert cell["PI"] == pytest.approx(3.0) and cell["n_runs"] == 2
