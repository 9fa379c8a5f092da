"""Laguerre MPC report: gain vs LQR, stability over alpha, Tasks A/B (calm, 0.5 m/s current).

Run ``python benchmarks/lmpc_report.py [--out DIR]``; prints the tables and writes them as JSON to
``benchmarks/results/lmpc_report.json`` (git-ignored). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from ocp.laguerre_mpc import TUNINGS, LaguerreMPCDesign, critical_alpha, stability_table
from sim import TASKS, simulate
from sim.environment import CalmWater, ConstantCurrent

ALPHAS = (-0.05, -0.01, -1e-5, 0.0, 0.01, 0.02, 0.03, 0.05, 0.1, 0.3)


class FilteredGPSStandIn:
    """Stand-in for a realistic sensor until one is on main (not part of the package).

    GPS/compass white noise (0.1 m, 0.0035 rad = 0.2 deg), a causal 4th-order Butterworth at 0.1 Hz per
    channel, velocity and acceleration by differencing the filtered pose.
    """

    def __init__(self, pos_std=0.1, head_std=0.0035, order=4, cutoff_hz=0.1, dt=0.1, seed=0):
        self.std = np.array([pos_std, pos_std, head_std])
        self.order, self.cutoff_hz, self.dt, self.seed = order, cutoff_hz, dt, seed

    def reset(self, t0, x0, xdot0):
        import scipy.signal as sig

        self._rng = np.random.default_rng(self.seed)
        self._sos = sig.butter(self.order, self.cutoff_hz, fs=1.0 / self.dt, output="sos")
        x0 = np.asarray(x0, float)[0:3]
        self._zi = [sig.sosfilt_zi(self._sos) * x0[k] for k in range(3)]
        self._sosfilt = sig.sosfilt
        self._t, self._prev, self._v, self._a = None, x0.copy(), np.zeros(3), np.zeros(3)

    def measure(self, t, x, xdot):
        from ocp.interface import Measurement

        x = np.asarray(x, float)
        if self._t is not None and t <= self._t:          # the same instant again
            return self._last
        raw = x[0:3] + self.std * self._rng.standard_normal(3)
        f = np.empty(3)
        for k in range(3):
            y, self._zi[k] = self._sosfilt(self._sos, [raw[k]], zi=self._zi[k])
            f[k] = y[0]
        if self._t is not None:
            h = t - self._t
            v = (f - self._prev) / h
            self._a, self._v = (v - self._v) / h, v
        self._t, self._prev = t, f
        self._last = Measurement(t=t, eta=f, nu=x[3:6], eta_dot=self._v, eta_ddot=self._a,
                                 J=x[6:9], phi=x[9:12])
        return self._last

    def describe(self):
        return {"kind": "filtered-gps-stand-in", "cutoff_hz": self.cutoff_hz, "order": self.order}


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


def run_rows(sensors) -> list[dict]:
    rows = []
    for sensor_name in sensors:
        for task in ("A", "B"):
            for speed in (0.0, 0.5):
                rows.append(_run(task, speed, sensor_name))
    return rows


def _run(task, speed, sensor_name) -> dict:
    env = ConstantCurrent(speed, TASKS[task].disturbance_direction) if speed else CalmWater()
    sensor = FilteredGPSStandIn() if sensor_name == "filtered-gps" else None
    res = simulate(task, "lmpc", environment=env, sensor=sensor)
    m = res.metrics
    busy = res.u[:, 0:3] > 1e3                                # jets commanded above 1 kN
    rate_on = np.abs(res.xdot[:, 9:12]) >= res.config["params"]["phi_rate_max"] * (1 - 1e-6)
    return {
        "sensor": sensor_name, "task": task, "current_m_s": speed, "E_MJ": m["E_J"] / 1e6,
        "G": m["G"], "PI": m["PI"], "d_max_m": m["d_max_m"],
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
    args = ap.parse_args()
    out = {"lqr": lqr_rows(), "stability": {}, "critical_alpha": {}, "lagged_loop": {},
           "runs": run_rows(("ideal", "filtered-gps"))}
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
        print(f"  {r['sensor']:<12} {r['task']} current {r['current_m_s']:.1f}: "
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
