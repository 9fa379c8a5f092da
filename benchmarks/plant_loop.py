"""Speed of the closed-loop simulator: simulated seconds per wall second.

Runs ``vereniki run --task A --controller mbpid``'s simulation (600 s) a few times and, side by
side in the same run, the bare plant integrator (one CasADi call per 0.1 s period) and the
controller step alone, so the share of each is visible. Prints a table and writes
``benchmarks/results/plant_loop.{json,md}``. Not a test: it asserts nothing about time.

    python benchmarks/plant_loop.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import Platform  # noqa: E402
from ocp.registry import make_controller  # noqa: E402
from sim import simulate  # noqa: E402
from sim.io import machine_info  # noqa: E402
from sim.plant import Plant  # noqa: E402
from sim.sensors import IdealSensor  # noqa: E402
from sim.tasks import get_task  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    task = get_task("A")
    plat = Platform()
    rows = []
    walls = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        res = simulate(task, "mbpid")
        walls.append(time.perf_counter() - t0)
    n = len(res.t)
    rows.append(("closed loop, Task A, MB-PID, 600 s", statistics.median(walls), n))

    plant = Plant(plat, 0.1, 0.05)
    x = plat.initial_state(task.eta_start)
    u = np.array([1e4, 1e4, 1e4, 0.3, 0.3, 0.3])
    W = np.zeros((15, plant.n_sub))
    t0 = time.perf_counter()
    for _ in range(n):
        x = plant.advance(x, u, W)
    rows.append(("plant.advance only (RK4, 2 sub-steps)", time.perf_counter() - t0, n))

    ctrl = make_controller("mbpid", plat, task.problem())
    sensor = IdealSensor(plat)
    x = plat.initial_state(task.eta_start)
    xd = plant.xdot(x, u, W[:, 0])
    m = sensor.measure(0.0, x, xd)
    ctrl.reset(0.0, m)
    t0 = time.perf_counter()
    for k in range(n):
        ctrl.step(0.1 * k, m)
    rows.append(("controller.step only (MB-PID + allocation)", time.perf_counter() - t0, n))
    t0 = time.perf_counter()
    for k in range(n):
        sensor.measure(0.1 * k, x, xd)
    rows.append(("sensor.measure only (ideal)", time.perf_counter() - t0, n))

    machine = machine_info()
    table = ["| what | wall [s] | steps | us/step | sim s / wall s |", "|---|---|---|---|---|"]
    out = []
    for what, wall, steps in rows:
        rate = 600.0 / wall if what.startswith("closed") else 0.1 * steps / wall
        table.append(f"| {what} | {wall:.3f} | {steps} | {1e6 * wall / steps:.1f} | {rate:.0f} |")
        out.append({"what": what, "wall_s": wall, "steps": steps, "sim_s_per_wall_s": rate})
    text = "\n".join(table)
    print(text)
    print(f"machine: {machine}")
    res_dir = Path(__file__).parent / "results"
    res_dir.mkdir(exist_ok=True)
    (res_dir / "plant_loop.json").write_text(json.dumps({"machine": machine, "rows": out}, indent=2))
    (res_dir / "plant_loop.md").write_text(text + f"\n\nmachine: {machine}\n")


if __name__ == "__main__":
    main()
