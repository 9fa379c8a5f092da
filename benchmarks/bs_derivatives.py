"""Backstepping: derivatives by CasADi AD against the paper's approximation (24).

For Tasks A and B, calm and with a constant 0.5 m/s current against the task, and for a turning
manoeuvre (Task A's start turned to -90 deg, quintic of 90 s) where the platform's angular rate
is not small, prints E, G, PI, time to target and the controller's median step time with
``derivatives="ad"`` and ``"paper"``, and the largest difference of the two laws' u_F at the
same states along the AD run (relative to the largest |u_F|). Saves the table to
``benchmarks/results/bs_derivatives.md``. Not a test: it asserts nothing.

    python benchmarks/bs_derivatives.py
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import Platform  # noqa: E402
from ocp.classical.backstepping import REF_COLUMNS, Backstepping, BacksteppingLaw, default_config  # noqa: E402
from sim.environment import ConstantCurrent  # noqa: E402
from sim.simulate import simulate  # noqa: E402
from sim.tasks import TASKS, Task  # noqa: E402


class _Shadow(Backstepping):
    """The AD controller that also evaluates the paper's law at the same states."""

    def __init__(self, platform, problem, config):
        super().__init__(platform, problem, config)
        self._paper = BacksteppingLaw(platform, dataclasses.replace(config, derivatives="paper")).law
        self.diffs, self.norms = [], []

    def step(self, t, m):
        X = np.concatenate([m.eta, m.nu, self.tau_c, self.p])
        if self._t_last is not None and t > self._t_last:    # state after the parent's advance
            tau_c, p = self.wrench_model.advance(self.tau_c, self.p, self._u_model, t - self._t_last)
            X = np.concatenate([m.eta, m.nu, tau_c, p])
        ref = self.reference.jet(t)[:, :REF_COLUMNS]
        u_paper = np.asarray(self._paper(X, ref)[0]).ravel()
        command, info = super().step(t, m)
        self.diffs.append(np.abs(info["tau_des"] - u_paper))
        self.norms.append(np.abs(info["tau_des"]))
        return command, info


def main() -> None:
    platform = Platform()
    turn = Task("turn", (-20.0, -20.0, math.radians(-90.0)),
                disturbance_direction=TASKS["A"].disturbance_direction)
    cases = [(TASKS["A"], 0.0, {}), (TASKS["A"], 0.5, {}), (TASKS["B"], 0.0, {}),
             (TASKS["B"], 0.5, {}), (turn, 0.0, {"reference_duration": 90.0})]
    rows = []
    for task, current, extra in cases:
        env = ConstantCurrent(current, task.disturbance_direction) if current else None
        base = dataclasses.replace(default_config(task.name), **extra)
        shadow = _Shadow(platform, task.problem(), base)
        for mode in ("ad", "paper"):
            ctrl = shadow if mode == "ad" else Backstepping(
                platform, task.problem(), dataclasses.replace(base, derivatives=mode))
            m = simulate(task, ctrl, environment=env).metrics
            rel = ""
            if mode == "ad":
                d, n = np.array(shadow.diffs), np.array(shadow.norms)
                rel = " / ".join(f"{v:.2e}" for v in d.max(axis=0) / np.maximum(n.max(axis=0), 1e-9))
            ttt = "never" if m["time_to_target_s"] is None else f"{m['time_to_target_s']:.1f}"
            rows.append((task.name, f"{current:g}", mode, f"{m['E_J'] / 1e6:.2f}", f"{m['G']:.1f}",
                         f"{m['PI']:.4g}", ttt, f"{m['d_max_m']:.2f}",
                         f"{max(m['thrust_command_on_bound_fraction']):.3f}",
                         f"{m['solve_time_median_ms']:.3f}", rel))
            print(" | ".join(rows[-1]), flush=True)
    head = ("task", "current m/s", "derivatives", "E MJ", "G (m s, rad)", "PI W m", "t_target s",
            "d_max m", "on J_max", "step ms (median)", "max|du_F|/max|u_F| (Fx/Fy/Mz)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    out = Path(__file__).parent / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bs_derivatives.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"saved {out / 'bs_derivatives.md'}")


if __name__ == "__main__":
    main()
