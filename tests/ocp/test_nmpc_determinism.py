"""A simulated NMPC run is a function of its inputs: the same run on a machine whose cores are
kept busy by other processes gives the same trajectory and metrics, bit for bit, as on an idle
one (the solvers are bounded by iteration limits; a clock acts only with ``deadline=True``)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from model import Platform
from sim import TASKS, simulate
from sim.environment import SeaConfig, SeaEnvironment
from sim.sensors import GPSCompassSensor
from sim.study import TIMING_KEYS

PLATFORM = Platform()
# copies 32 MB arrays without end: both cores and the memory bus busy
_LOAD = ("import numpy as np\na = np.ones(4_000_000)\n"
         "while True:\n    b = a.copy()\n    a += 1e-9\n")


def _run(mode: str):
    task = TASKS["A"]
    return simulate(task, "nmpc", controller_settings={"mode": mode},
                    environment=SeaEnvironment(SeaConfig(), task=task),
                    sensor=GPSCompassSensor(PLATFORM, seed=0), seed=0, t_final=20.0)


@pytest.mark.parametrize("mode", ["converged", "rti"])
def test_a_busy_machine_gives_the_same_nmpc_run(mode):
    idle = _run(mode)
    load = [subprocess.Popen([sys.executable, "-c", _LOAD]) for _ in range(2)]
    try:
        busy = _run(mode)
        assert all(p.poll() is None for p in load), "the load ended before the run"
    finally:
        for p in load:
            p.kill()
            p.wait()
    assert idle.metrics["controller_failures"] == 0
    np.testing.assert_array_equal(busy.x, idle.x)
    np.testing.assert_array_equal(busy.u, idle.u)
    assert busy.status == idle.status
    same = {k: v for k, v in idle.metrics.items() if k not in TIMING_KEYS}
    assert {k: v for k, v in busy.metrics.items() if k not in TIMING_KEYS} == same
    assert not busy.config["controller_config"]["deadline"]
