"""Settings of the constrained NMPC (:mod:`ocp.nmpc`): :class:`NMPCConfig`, six sections by concern
(:mod:`ocp.nmpc.sections`) behind one flat set of names, so that ``vereniki run --set KEY=VALUE``
and ``NMPCConfig(KEY=VALUE)`` reach every field.

The flattening: every field of a section is a keyword of :class:`NMPCConfig` and an attribute
of it (``NMPCConfig(q_eta=(2, 2, 800)).q_eta``, the same as ``.cost.q_eta``), no two sections
share a name, and :meth:`NMPCConfig.setting_fields` lists them in ``--set`` order with their
sections' one-line documentation and units. A section may also be given whole
(``NMPCConfig(cost=CostWeights(...))``); a flat keyword then overrides its field.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from model.validation import check_int, check_positive, group_settings

from .sections import (
    HESSIANS,
    HPIPM_MODES,
    MODES,
    QP_SOLVERS,
    SECTIONS,
    SOLVERS,
    CostWeights,
    Discretisation,
    Estimation,
    JetConstraints,
    RealTime,
    SolverSettings,
)

#: SQP steps per control step of ``mode="rti"`` by default, and at most: the second and later
#: only while the plan violates the constraints by more than ``rti_accept_violation``.
RTI_ITERATIONS = 3
RTI_MAX_ITERATIONS = 10
#: The real-time QP's Hessian of ``mode="rti"`` with ``hessian="exact"`` unless given
#: (``docs/nmpc.md``, ``rti_hessian``).
RTI_HESSIAN = "jets"

#: Flat name -> the section attribute that holds it.
_OWNER = {f.name: section for section, cls in SECTIONS.items() for f in dataclasses.fields(cls)}


@dataclass(frozen=True, init=False)
class NMPCConfig:
    """Settings of the constrained NMPC, by concern.

    Attributes
    ----------
    discretisation : Discretisation
        Horizon, interval, RK4 steps, control period.
    cost : CostWeights
        The OCP's stage and terminal weights.
    jets : JetConstraints
        Thrust-rate bound and the jets in service.
    solving : SolverSettings
        NLP and QP solvers, their limits, the generated code.
    real_time : RealTime
        The real-time iteration and the CPU-time deadline.
    estimation : Estimation
        The disturbance EKF.

    Every field of these is also a flat keyword and attribute (the module docstring). What
    spans two sections is checked here: ``mode="rti"`` sets ``solver="sqp"``,
    ``qp_solver="hpipm"``, ``real_time_iterations`` (3 unless given, at most 10),
    ``rti_hessian`` (``"jets"`` unless given; with ``hessian="exact"`` alone) and
    ``cold_start_solver`` (fatrop unless given; not ``"sqp"``), and ``real_time_iterations``
    and ``rti_hessian`` apply to it alone: the real-time iteration is one scheme, the converged
    mode solves to ``tol``. The tuning behind the defaults: ``docs/nmpc.md``.
    """

    discretisation: Discretisation
    cost: CostWeights
    jets: JetConstraints
    solving: SolverSettings
    real_time: RealTime
    estimation: Estimation

    def __init__(self, discretisation=None, cost=None, jets=None, solving=None, real_time=None,
                 estimation=None, **settings):
        by_section = group_settings("NMPCConfig", settings, _OWNER)
        given = dict(discretisation=discretisation, cost=cost, jets=jets, solving=solving,
                     real_time=real_time, estimation=estimation)
        # the real-time mode's solvers first, so that the sections check what it sets
        rt = {**_values(given["real_time"]), **by_section.get("real_time", {})}
        if rt.get("mode", RealTime.mode) == "rti":
            _refuse_converged_only(by_section.get("solving", {}), "mode" in rt)
            solving_in = {**_values(given["solving"]), **by_section.get("solving", {})}
            _expand_rti(solving_in, rt)
            by_section["solving"], by_section["real_time"] = solving_in, rt
        for section, cls in SECTIONS.items():
            base = given[section]
            if base is not None and not isinstance(base, cls):
                raise ValueError(f"{section}={base!r} is not allowed; a {cls.__name__} is")
            fields = {**_values(base), **by_section.get(section, {})}
            object.__setattr__(self, section, cls(**fields))
        if self.real_time_iterations and self.mode != "rti":
            raise ValueError(f"real_time_iterations={self.real_time_iterations} applies to "
                             "mode='rti' only (the converged mode solves to tol); set mode=rti")

    def __getattr__(self, name):
        # a section's field as a flat attribute (the module docstring's flattening)
        section = _OWNER.get(name)
        if section is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(object.__getattribute__(self, section), name)

    @classmethod
    def setting_fields(cls) -> tuple:
        """Every flat setting as a :class:`dataclasses.Field`, in ``--set`` order."""
        return tuple(f for section in SECTIONS.values() for f in dataclasses.fields(section))

    def to_dict(self) -> dict:
        """The flat settings and their values (what a run record stores)."""
        return {f.name: getattr(self, f.name) for f in self.setting_fields()}

    @property
    def control_dt(self) -> float:
        """The control period [s]."""
        return self.interval if self.dt is None else self.dt

    @property
    def time_budget(self) -> float:
        """The CPU time [s] a step may spend in its solvers: with ``deadline``,
        ``time_budget_s`` or the control period; without, unbounded (``inf``)."""
        if not self.deadline:
            return math.inf
        return self.control_dt if self.time_budget_s is None else self.time_budget_s

    @property
    def warm_max_iter(self) -> int:
        """The iteration limit of a warm-started solve (see ``max_iter``)."""
        if self.max_iter is not None:
            return self.max_iter
        return 10 if self.solver == "sqp" else 100

    @property
    def shift(self) -> int:
        """Intervals by which the previous solution is shifted for the warm start."""
        return int(round(self.control_dt / self.interval))

    @property
    def cold_solver(self) -> str:
        """The solver of the first step and the rescue (``cold_start_solver`` or ``solver``)."""
        return self.cold_start_solver or self.solver

    def solver_overrides(self, solver: str, cold: bool = False) -> dict:
        """Settings by which a solve differs from the config: a cold solve (the first step, or
        the rescue after the main solver failed) runs up to ``cold_start_max_iter``. With one
        solver for every solve (no separate cold-start solver, no real-time iterations) every
        solve has the larger limit, as its generated Function (:meth:`solver_plan`) has."""
        if self.cold_solver == self.solver and not self.real_time_iterations:
            return {"max_iter": max(self.warm_max_iter, self.cold_start_max_iter)}
        return {"max_iter": self.cold_start_max_iter} if cold else {}

    def solver_plan(self) -> dict:
        """Solver name -> overrides of the OCP Function of every solver the NMPC uses (what the
        factory generates to C): the main solver, and a separate cold-start solver if set."""
        cold = self.cold_solver
        if cold == self.solver:      # one solver for every solve, with its one iteration limit
            return {self.solver: self.solver_overrides(self.solver)}
        return {self.solver: {}, cold: self.solver_overrides(cold, True)}

    def scaled(self, scale: float) -> NMPCConfig:
        """Copy detuned (``scale < 1``) or sharpened (``scale > 1``) as a PID's bandwidth is:
        the pose weights (stage and terminal) times ``scale**4``, the velocity weights times
        ``scale**2`` and, for ``scale < 1``, the disturbance estimate's random-walk intensity
        ``ekf_disturbance_rate`` times ``scale**2`` and the travel weight ``w_travel`` times
        ``scale**4`` (as the pose weights: the detuned plan trades travel against its pose
        error as the shipped one does; unscaled, at Task B's d_max-matched 0.2 the travel term
        outweighed the pose by 600 times and the NMPC's PI rose by half).

        Why. For a mass ``m`` under a quadratic cost ``q x^2 + p v^2 + r u^2`` the optimal
        feedback is ``u = -k1 x - k2 v`` with ``k1 = sqrt(q/r)`` and
        ``k2 = sqrt(p/r + 2 m k1)``: ``q * s**4`` and ``p * s**2`` give ``k1 * s**2`` and
        ``k2 * s``, i.e. the closed loop's natural frequency times ``s`` at the same damping
        ratio -- exactly how a PID's proportional and derivative gains scale with its
        bandwidth (``Kp ~ s**2``, ``Kd ~ s``; MB-PID's ``aggressiveness``). The PID's integral
        action is the NMPC's disturbance estimate (offset-free MPC): for a random walk of
        intensity sigma seen through the measured velocity the estimator's bandwidth grows
        with ``sqrt(sigma)``, so ``sigma * s**2`` moves it by ``s`` too.

        Scaling the pose weights alone (``q_eta * s**2``) could not detune
        the NMPC: the velocity weights keep damping the platform and the estimate cancels a
        steady push within about a minute, so Task B's d_max levelled off near 3 m (3.01 m at
        0.023 in 300 s runs; 3.14 m at 0.03 with the estimate slowed as well, 600 s) instead of
        reaching the paper's 13 m.

        The estimate is never made faster than the shipped tuning (``scale > 1`` leaves it):
        with 100-300 N/sqrt(s) it followed the sensor's lag and the waves and the OCP had to be
        rescued every few steps (see the observer's tuning above). All scaled weights are
        runtime inputs of the OCP Function: one compiled solver serves every scale.
        """
        s = check_positive("aggressiveness", scale)
        slow = min(s, 1.0) ** 2
        times = lambda values, k: tuple(np.multiply(values, k))
        return dataclasses.replace(
            self, q_eta=times(self.q_eta, s**4), terminal_eta=times(self.terminal_eta, s**4),
            q_nu=times(self.q_nu, s**2), terminal_nu=times(self.terminal_nu, s**2),
            ekf_disturbance_rate=times(self.ekf_disturbance_rate, slow),
            w_travel=self.w_travel * slow**2)


def _values(section) -> dict:
    """The fields of a section object (``{}`` for ``None``)."""
    if section is None or not dataclasses.is_dataclass(section):
        return {}
    return {f.name: getattr(section, f.name) for f in dataclasses.fields(section)}


def _refuse_converged_only(flat: dict, mode_given: bool) -> None:
    """A solver given by keyword in the real-time mode, which sets its own (sqp on hpipm): an
    error, not a silent change of solver. Without ``mode`` given even the real-time values are
    refused: ``solver="sqp"`` alone most likely means the converged SQP."""
    for key, rti_value in (("solver", "sqp"), ("qp_solver", "hpipm")):
        value = flat.get(key)
        if value is not None and (value != rti_value or not mode_given):
            raise ValueError(f"{key}={value!r} is a setting of mode='converged'; the real-time "
                             f"mode (the default) runs {key}={rti_value!r} by itself: set "
                             "mode=converged as well (or mode=rti)")


def _expand_rti(solving: dict, real_time: dict) -> None:
    """``mode="rti"``'s solvers, in place (checked before the sections are built)."""
    if solving.get("cold_start_solver", "") == "sqp":
        raise ValueError("mode='rti' with cold_start_solver='sqp' is not allowed; its "
                         "rescue is a converged solver: 'fatrop' (default) or 'ipopt'")
    n = check_int("real_time_iterations", real_time.get("real_time_iterations", 0), 0,
                  RTI_MAX_ITERATIONS)
    solving.update(solver="sqp", qp_solver="hpipm",
                   cold_start_solver=solving.get("cold_start_solver") or "fatrop")
    real_time["real_time_iterations"] = n or RTI_ITERATIONS
    if solving.get("hessian", SolverSettings.hessian) == "exact":
        real_time["rti_hessian"] = real_time.get("rti_hessian") or RTI_HESSIAN
    elif real_time.get("rti_hessian"):
        raise ValueError(f"rti_hessian={real_time['rti_hessian']!r} applies with "
                         f"hessian='exact' only; hessian={solving['hessian']!r} is the "
                         "real-time QP's Hessian by itself")


__all__ = ["HESSIANS", "HPIPM_MODES", "MODES", "QP_SOLVERS", "RTI_HESSIAN", "RTI_ITERATIONS",
           "RTI_MAX_ITERATIONS", "SOLVERS", "CostWeights", "Discretisation", "Estimation",
           "JetConstraints", "NMPCConfig", "RealTime", "SolverSettings"]
