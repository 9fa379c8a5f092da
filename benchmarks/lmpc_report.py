"""Laguerre MPC report: gain vs LQR, stability over alpha, Tasks A/B (calm, 0.5 m/s current).

Run ``python benchmarks/lmpc_report.py [--out DIR]``; prints the tables and writes them as JSON to
``benchmarks/results/lmpc_report.json`` (git-ignored). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import Platform  # noqa: E402
from ocp.lmpc.controller import TUNINGS, LaguerreMPCDesign, critical_alpha, stability_table  # noqa: E402
from sim import TASKS, simulate  # noqa: E402
from sim.environment import CalmWater, ConstantCurrent, SeaConfig, SeaEnvironment  # noqa: E402
from sim.sensors import GPSCompassSensor  # noqa: E402

ALPHAS = (-0.05, -0.01, -1e-5, 0.0, 0.01, 0.02, 0.03, 0.05, 0.1, 0.3)


def lqr_rows() -> list[dict]:
    rows = []
    base = dataclasses.replace(TUNINGS["A"], alpha=0.0)
    for T_p, N, p in [(250.0, 3, 0.045), (250.0, 6, 0.045), (250.0, 10, 0.045),
                      (1000.0, 12, 0.05), (2000.0, 14, 0.05)]:
        t0 = time.perf_counter()
        d = LaguerreMPCDesign(dataclasses.replace(base, T_p=T_p, N=(N,) * 3, p=(p,) * 3))
        dt = time.perf_counter() - t0
        K_lqr = d.lqr_gain()
        rows.append({"T_p": T_p, "N": N, "p": p,
                     "rel_diff": float(np.linalg.norm(d.K - K_lqr) / np.linalg.norm(K_lqr)),
                     "cond_Omega": float(np.linalg.cond(d.Omega)), "design_time_s": dt})
    return rows


CASES = (("calm", "ideal"), ("current 0.5", "ideal"), ("calm", "gps"), ("current 0.5", "gps"),
         ("sea", "gps"), ("sea, current 0.5", "gps"))


def run_rows(seeds=(0,)) -> list[dict]:
    rows = []
    for env_name, sensor_name in CASES:
        for task in ("A", "B"):
            for seed in (seeds if env_name.startswith("sea") else (0,)):
                rows.append(_run(task, env_name, sensor_name, seed))
    return rows


def _run(task, env_name, sensor_name, seed) -> dict:
    d = TASKS[task].disturbance_direction
    env = {"calm": CalmWater(), "current 0.5": ConstantCurrent(0.5, d), "sea": SeaEnvironment(
        SeaConfig(), task=task), "sea, current 0.5": SeaEnvironment(SeaConfig(current_speed=0.5),
                                                                   task=task)}[env_name]
    sensor = GPSCompassSensor(Platform(), seed=seed) if sensor_name == "gps" else None
    res = simulate(task, "lmpc", environment=env, sensor=sensor, seed=seed)
    m = res.metrics
    busy = res.u[:, 0:3] > 1e3                                # jets commanded above 1 kN
    rate_on = np.abs(res.xdot[:, 9:12]) >= res.config["params"]["phi_rate_max"] * (1 - 1e-6)
    return {
        "env": env_name, "sensor": sensor_name, "seed": seed, "task": task,
        "E_MJ": m["E_J"] / 1e6, "G": m["G"], "PI": m["PI"], "d_max_m": m["d_max_m"],
        "time_to_target_s": m["time_to_target_s"], "in_target_at_end": m["in_target_at_end"],
        "final_heading_deg": m["final_heading_deg"], "max_thrust_kN": m["max_thrust_N"] / 1e3,
        "max_cmd_thrust_kN": m["max_commanded_thrust_N"] / 1e3,
        "thrust_cmd_on_bound_pct": [100 * v for v in m["thrust_command_on_bound_fraction"]],
        "rate_on_bound_pct": [100 * v for v in m["angle_rate_on_bound_fraction"]],
        "rate_on_bound_while_above_1kN_pct": float(100 * (rate_on & busy).mean()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--seeds", type=int, default=3, help="seeds of the realistic-sea runs")
    args = ap.parse_args()
    out = {"lqr": lqr_rows(), "stability": {}, "critical_alpha": {}, "lagged_loop": {},
           "runs": run_rows(tuple(range(args.seeds)))}
    print("K_mpc vs continuous LQR (Task A weights, alpha = 0):")
    for r in out["lqr"]:
        print(f"  T_p={r['T_p']:6.0f} s  N={r['N']:2d}  p={r['p']:.3f}  |K-K_lqr|/|K_lqr| = "
              f"{r['rel_diff']:.2e}  cond(Omega) = {r['cond_Omega']:.1e}  "
              f"({1e3 * r['design_time_s']:.0f} ms)")
    for task in ("A", "B"):
        rows = stability_table(TUNINGS[task], ALPHAS)
        out["stability"][task] = [{k: (str(v) if k == "slowest" else v) for k, v in r.items()}
                                  for r in rows]
        out["critical_alpha"][task] = critical_alpha(TUNINGS[task])
        print(f"Task {task} tuning: max Re eig(A - B K_mpc) over alpha "
              f"(critical alpha = {out['critical_alpha'][task]:.4f} 1/s):")
        for r in rows:
            print(f"  alpha = {r['alpha']:+9.5f}  max Re = {r['max_real']:+.5f}  "
                  f"{'stable' if r['stable'] else 'UNSTABLE'}")
        lam = LaguerreMPCDesign(TUNINGS[task]).lagged_loop_eigenvalues()
        out["lagged_loop"][task] = {"max_real": float(lam.real.max()),
                                    "min_damping": float(np.min(-lam.real / np.abs(lam)))}
        print(f"  with 2 s jet lag and 4th-order 0.1 Hz filtered GPS: max Re = "
              f"{lam.real.max():+.4f}, min damping = {out['lagged_loop'][task]['min_damping']:.2f}")
    print("closed loop (600 s; G with psi in rad; % of samples per jet A/B/C):")
    for r in out["runs"]:
        print(f"  {r['env']:<16} {r['sensor']:<5} seed {r['seed']} task {r['task']}: "
              f"E={r['E_MJ']:.2f} MJ G={r['G']:.1f} "
              f"PI={r['PI']:.4g} d_max={r['d_max_m']:.2f} m t_target={r['time_to_target_s']} "
              f"in={r['in_target_at_end']} psi_end={r['final_heading_deg']:.2f} deg "
              f"Jmax={r['max_thrust_kN']:.1f} kN Jcmd_max={r['max_cmd_thrust_kN']:.1f} kN "
              f"cmd>=Jmax={'/'.join(f'{v:.1f}' for v in r['thrust_cmd_on_bound_pct'])} % "
              f"rate bound={'/'.join(f'{v:.1f}' for v in r['rate_on_bound_pct'])} % "
              f"(while J_cmd>1kN: {r['rate_on_bound_while_above_1kN_pct']:.2f} %)")
    path = Path(args.out)
    path.mkdir(parents=True, exist_ok=True)
    (path / "lmpc_report.json").write_text(json.dumps(out, indent=2, default=str))
    print(f"written to {path / 'lmpc_report.json'}")


if __name__ == "__main__":
    main()
