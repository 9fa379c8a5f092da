"""The backstepping (BS) controller of Sec. IV-A behind the common interface (Fig. 7).

The law (22)-(68), its derivation, settings and error dynamics (74) are in
:mod:`ocp.classical.backstepping_law` (its public names are importable from here too). Here: the
controller's own wrench model (12), integrated exactly over a held input, and the per-step
sequence reference -> law -> allocation -> model advance; and the registry factory.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg

from model import Platform

from ..allocation import make_allocator
from ..interface import ControlProblem, Measurement, Status, config_from_settings
from .backstepping_law import (
    ERROR_NAMES,
    GAIN_NAMES,
    REF_COLUMNS,
    BacksteppingConfig,
    BacksteppingLaw,
    closed_loop_matrix,
)
from .reference import make_reference

__all__ = ["ERROR_NAMES", "GAIN_NAMES", "REF_COLUMNS", "TASK_DEFAULTS", "Backstepping",
           "BacksteppingConfig", "BacksteppingLaw", "WrenchModel", "closed_loop_matrix",
           "default_config", "make_backstepping"]


class WrenchModel:
    """Eq. (12) per axis, integrated exactly over a held input (zero-order hold).

    State ``(tau_c, p)`` (3 each); :meth:`advance` moves it by ``h`` seconds under input ``u``.
    """

    def __init__(self, tau1: float, tau2: float, tau3: float):
        self.A = np.array([[0.0, 1.0], [-1.0 / tau2, -1.0 / tau1]])
        self.b = np.array([0.0, 1.0 / tau3])
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def _discrete(self, h: float):
        key = round(h, 12)
        if key not in self._cache:
            Mx = np.zeros((3, 3))
            Mx[0:2, 0:2] = self.A
            Mx[0:2, 2] = self.b
            E = scipy.linalg.expm(Mx * h)
            self._cache[key] = (E[0:2, 0:2], E[0:2, 2])
        return self._cache[key]

    def advance(self, tau_c, p, u, h: float):
        Ad, bd = self._discrete(h)
        s = np.vstack([tau_c, p])                           # (2, 3): rows tau_c, p
        s = Ad @ s + np.outer(bd, u)
        return s[0].copy(), s[1].copy()


class Backstepping:
    """The BS controller of Sec. IV-A behind the common interface (Fig. 7).

    Per step: the reference jet at ``t``, the law ``u_F(X, ref)`` (one CasADi call), the
    allocation of u_F (pseudo-inverse, parasitic-thrust reduction), and the advance of the
    controller's model (12) over the control period with the held input.
    """

    name = "bs"

    def __init__(self, platform: Platform, problem: ControlProblem, config: BacksteppingConfig):
        self.platform = platform
        self.problem = problem
        self.config = config
        self.dt = config.dt
        self.law = BacksteppingLaw(platform, config)
        self._law = self.law.law
        self.allocator = make_allocator(config.allocation, platform, parasitic=config.parasitic,
                                        dt=config.dt)
        self.wrench_model = WrenchModel(config.tau1, config.tau2, config.tau3)
        self._B = platform.B
        self._B_pinv = np.linalg.pinv(platform.B)
        self._J_max = platform.params.J_max
        self._weights = config.weights()
        self.reset(0.0, None)

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        # the reference starts with the task; the jets idle at J_min when a task starts, so
        # the model's wrench starts at rest
        self.reference = make_reference(self.problem, self.config.reference,
                                        self.config.reference_duration, t0=t0)
        self.tau_c = np.zeros(3)
        self.p = np.zeros(3)
        self._u_model = np.zeros(3)
        self._t_last = None
        self.allocator.reset()

    def saturated_wrench(self, u_F) -> np.ndarray:
        """The wrench of the pseudo-inverse allocation of ``u_F`` with every jet capped at J_max."""
        f = (self._B_pinv @ np.asarray(u_F, float)).reshape(3, 2)
        J = np.hypot(f[:, 0], f[:, 1])
        f *= np.minimum(1.0, self._J_max / np.maximum(J, 1e-12))[:, None]
        return self._B @ f.reshape(6)

    def step(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        t_start = time.perf_counter()
        if self._t_last is not None and t > self._t_last:
            self.tau_c, self.p = self.wrench_model.advance(self.tau_c, self.p, self._u_model,
                                                           t - self._t_last)
        self._t_last = t
        ref = self.reference.jet(t)[:, :REF_COLUMNS]
        X = np.concatenate([m.eta, m.nu, self.tau_c, self.p])
        u_F, w = self._law(X, ref)
        u_F = np.asarray(u_F).reshape(3)
        w = np.asarray(w).reshape(12)
        if not (np.all(np.isfinite(u_F)) and m.finite):
            status, reason = ((Status.NONFINITE_MEASUREMENT, "non-finite measurement")
                              if not m.finite else
                              (Status.SOLVER_FAILED, "non-finite wrench from the control law"))
            return np.concatenate([np.full(3, self.platform.params.J_min), np.mod(m.phi, 2 * np.pi)]), {
                "status": status, "reason": reason,
                "solve_time_s": time.perf_counter() - t_start, "tau_des": np.full(3, np.nan)}
        self._u_model = self.saturated_wrench(u_F) if self.config.model_input == "saturated" else u_F
        command, info = self.allocator.allocate(u_F, m)
        info.update(status=info.get("status", Status.OK),      # the QP allocation's fallback shows
                    solve_time_s=time.perf_counter() - t_start, tau_des=u_F,
                    w=w, V_f=0.5 * float(w @ (self._weights * w)), tau_model=self.tau_c.copy(),
                    eta_ref=ref[:, 0].copy())
        return command, info


# --- tuning and factory -----------------------------------------------------------------------

#: Per-task defaults (overrides of the dataclass defaults), keyed by ControlProblem.name.
TASK_DEFAULTS: dict[str, dict] = {
    "A": {},
    "B": {},
}


def default_config(problem_name: str | None = None) -> BacksteppingConfig:
    """The shipped tuning for a task (the dataclass defaults for an unknown task)."""
    return BacksteppingConfig(**TASK_DEFAULTS.get(problem_name or "", {}))


def make_backstepping(platform: Platform, problem: ControlProblem, **settings) -> Backstepping:
    """Registry factory: the task's shipped tuning with ``settings`` overriding its fields.

    ``aggressiveness`` (float > 0) scales the closed-loop error dynamics (74)
    (:meth:`BacksteppingConfig.scaled`).
    """
    cfg = config_from_settings(BacksteppingConfig, settings, base=default_config(problem.name))
    return Backstepping(platform, problem, cfg)
