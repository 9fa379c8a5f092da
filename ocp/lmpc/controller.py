"""The paper's Laguerre MPC (Sec. IV-B, eqs. (75)-(100)): the reference controller.

Pipeline per control period (Fig. 8):

1. augmented state (80) ``x_aug = [x_dot, y_dot, psi_dot, x_ddot, y_ddot, psi_ddot, x_e, y_e,
   psi_e]`` with the pose errors relative to the target (heading error wrapped to (-pi, pi]);
   velocity and acceleration from the measurement (``derivatives="measurement"``) or by
   differencing the measured pose inside the controller (``"difference"``, the paper's way);
2. ``f_fb_dot = -K_mpc x_aug`` (eqs. (81), (100)), integrated to ``f_fb`` (Wang's velocity
   form: the controller's own integrator gives integral action against constant disturbances);
3. ``tau_des`` from the model-based wrench (77) (:class:`ocp.model_based.ModelBasedWrench`);
4. pseudo-inverse allocation with or without the parasitic-thrust reduction (eq. 11).

``K_mpc`` is computed once, at construction (:class:`LaguerreMPCDesign`), from the augmented
model (80), the Laguerre parameterisation (82)-(83), (94) of ``f_fb_dot``, the exponential data
weighting (84)-(90) and the closed-form prediction integrals (92)-(96) of :mod:`ocp.lmpc.laguerre`.
The controller knows nothing of the thrust and angle-rate limits: the plant enforces them, and
``info["saturated"]`` says per step which jets were commanded above ``J_max``.

The settings, the shipped tunings and the sign of ``alpha`` are in
:mod:`ocp.lmpc.config`, the offline design of ``K_mpc`` in :mod:`ocp.lmpc.design`;
their public names are importable from here too.
"""

from __future__ import annotations

import time

import numpy as np

from model import Platform, wrap_to_pi

from ..allocation import make_allocator
from ..interface import ControlProblem, Measurement, Status, config_from_settings
from ..model_based import ModelBasedWrench
from .config import (
    N_AUG,
    N_IN,
    STATE_LABELS,
    TUNINGS,
    LaguerreMPCConfig,
    augmented_model,
    pop_tuning,
)
from .design import LaguerreMPCDesign, critical_alpha, stability_table

__all__ = ["N_AUG", "N_IN", "STATE_LABELS", "TUNINGS", "LaguerreMPC", "LaguerreMPCConfig",
           "LaguerreMPCDesign", "augmented_model", "critical_alpha", "make_lmpc", "stability_table"]


class LaguerreMPC:
    """The Laguerre MPC controller (see the module docstring and :class:`LaguerreMPCConfig`).

    Attributes
    ----------
    design : LaguerreMPCDesign
        ``K_mpc`` and the prediction matrices, computed once at construction.
    K : (3, 9) array
        ``K_mpc``.
    """

    name = "lmpc"

    def __init__(self, platform: Platform, problem: ControlProblem, config: LaguerreMPCConfig):
        self.platform = platform
        self.problem = problem
        self.config = config
        self.dt = config.dt
        self.design = LaguerreMPCDesign(config)
        self.K = self.design.K
        self.wrench = ModelBasedWrench(platform)
        self.allocator = make_allocator(config.allocation, platform, parasitic=config.parasitic,
                                        dt=config.dt)
        self.reset(0.0, None)

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        self.f_fb = np.zeros(3)
        self._t_last = None
        self._eta_last = None
        self._vel = np.zeros(3)
        self._acc = np.zeros(3)
        self._vel_raw = None
        self._u_last = None
        self.allocator.reset()

    def error(self, eta) -> np.ndarray:
        """Pose error relative to the target, heading wrapped to (-pi, pi]."""
        e = np.asarray(eta, float) - self.problem.eta_target
        e[2] = wrap_to_pi(e[2])
        return e

    def _differenced(self, m: Measurement, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Backward differences of the measured pose, optionally low-passed (first call: at rest)."""
        eta = np.asarray(m.eta, float)
        if self._eta_last is None or h <= 0.0:
            self._eta_last = eta.copy()
            return self._vel, self._acc
        d = eta - self._eta_last
        d[2] = wrap_to_pi(d[2])
        vel_raw = d / h
        acc_raw = np.zeros(3) if self._vel_raw is None else (vel_raw - self._vel_raw) / h
        self._vel_raw = vel_raw
        tf = self.config.derivative_filter_s
        g = 1.0 if tf == 0.0 else h / (tf + h)
        self._vel = self._vel + g * (vel_raw - self._vel)
        self._acc = self._acc + g * (acc_raw - self._acc)
        self._eta_last = eta.copy()
        return self._vel, self._acc

    def augmented_state(self, m: Measurement, h: float) -> np.ndarray:
        """``x_aug`` of eq. (80) from a measurement (``h``: time since the previous call)."""
        if self.config.derivatives == "difference":
            vel, acc = self._differenced(m, h)
        else:
            vel, acc = np.asarray(m.eta_dot, float), np.asarray(m.eta_ddot, float)
        return np.concatenate([vel, acc, self.error(m.eta)])

    def step(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        t0 = time.perf_counter()
        if not m.finite:
            u = self._u_last if self._u_last is not None else np.concatenate([m.J, m.phi])
            return np.asarray(u, float), {"status": Status.NONFINITE_MEASUREMENT,
                                          "reason": "non-finite measurement",
                                          "solve_time_s": time.perf_counter() - t0}
        first = self._t_last is None
        h = self.dt if first else max(t - self._t_last, 0.0)
        self._t_last = t
        x_aug = self.augmented_state(m, 0.0 if first else h)
        f_fb_dot, extra = self.feedback(x_aug, m)
        self.f_fb = self.f_fb + h * f_fb_dot            # Wang's velocity form: integrate
        u, info = self.wrench.command(m.eta, x_aug[0:3], self.f_fb, self.allocator, m)  # (77)
        self._u_last = u
        info.update(f_fb=self.f_fb.copy(), f_fb_dot=f_fb_dot, x_aug=x_aug,
                    thrust_command_over_limit=bool(info["saturated"].any()),
                    status=info.get("status", Status.OK))    # the QP allocation's fallback shows
        self.annotate(info, extra, x_aug)
        info["solve_time_s"] = time.perf_counter() - t0
        return u, info

    def feedback(self, x_aug: np.ndarray, m: Measurement) -> tuple[np.ndarray, dict | None]:
        """``f_fb_dot`` of eqs. (81), (100) and what :meth:`annotate` adds to ``info``."""
        return -self.K @ x_aug, None

    def annotate(self, info: dict, extra: dict | None, x_aug: np.ndarray) -> None:
        """Add what :meth:`feedback` computed besides ``f_fb_dot`` to a step's ``info``."""


def make_lmpc(platform: Platform, problem: ControlProblem, **settings) -> LaguerreMPC:
    """Registry factory: the task's shipped tuning (:data:`TUNINGS`) with ``settings`` on top.

    Extra settings: ``aggressiveness`` (float, closed-loop bandwidth scale, see
    :meth:`LaguerreMPCConfig.scaled`) and ``tuning`` (``"A"`` or ``"B"``: use that task's tuning
    whatever the problem; default the problem's own, Task A's for an unknown task).
    """
    cfg = config_from_settings(LaguerreMPCConfig, settings, base=pop_tuning(settings, problem.name))
    return LaguerreMPC(platform, problem, cfg)
