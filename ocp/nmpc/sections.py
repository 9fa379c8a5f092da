"""The NMPC's settings by concern: six small frozen dataclasses, each field with its unit, that
:class:`ocp.nmpc.config.NMPCConfig` puts together behind the flat ``--set`` names. Each checks
its own fields; what spans two of them (the real-time mode's solvers, a budget that needs the
deadline's solver) is checked by :class:`~ocp.nmpc.config.NMPCConfig`. The tuning behind the
defaults, and the measurements behind each choice, are in ``docs/nmpc.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from model.validation import (
    check_choice,
    check_finite,
    check_int,
    check_nonnegative,
    check_positive,
    check_vector,
)

from ..interface import check_dt
from .fields import (
    check_compile_flags,
    check_flag_vector,
    check_host_blas,
    check_weights,
    codegen_default,
)

SOLVERS = ("sqp", "fatrop", "ipopt")
HESSIANS = ("exact", "gauss-newton")
MODES = ("converged", "rti")
#: How a real-time step's feedback computes the command (:class:`RealTime`).
RTI_FEEDBACKS = ("qp", "predictor")
#: The real-time QP's Hessian with ``hessian="exact"`` (:class:`RealTime`): the Lagrangian's
#: whole, or with the dynamics' curvature in the jets' variables alone.
RTI_HESSIANS = ("exact", "jets")
QP_SOLVERS = ("qrqp", "hpipm")
HPIPM_MODES = ("speed_abs", "speed", "balance", "robust")
OBSERVERS = ("ekf", "none")


def _set(obj, name, value) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Discretisation:
    """Horizon and discretisation of the OCP (:mod:`ocp.nmpc.problem`).

    Attributes
    ----------
    horizon : int
        Number of shooting intervals N [-], in [1, 1000].
    interval : float
        Length of one shooting interval h [s], in (0, 10].
    rk4_steps : int
        Explicit RK4 steps per interval [-], in [1, 100].
    dt : float or None
        Control period [s], a whole multiple of ``interval`` shorter than the horizon; ``None``:
        one interval.
    """

    horizon: int = 30
    interval: float = 1.0
    rk4_steps: int = 1
    dt: float | None = None

    def __post_init__(self) -> None:
        _set(self, "horizon", check_int("horizon", self.horizon, 1, 1000))
        check_positive("interval", self.interval, " s")
        if self.interval > 10.0:
            raise ValueError(f"interval={self.interval:g} s is not allowed; it must be in (0, 10] s")
        _set(self, "interval", float(self.interval))
        _set(self, "rk4_steps", check_int("rk4_steps", self.rk4_steps, 1, 100))
        if self.dt is not None:
            _set(self, "dt", check_dt(self.dt))
            m = self.dt / self.interval
            if abs(m - round(m)) > 1e-9 * max(1.0, m) or round(m) < 1:
                raise ValueError(f"dt={self.dt:g} s is not allowed; it must be a whole multiple "
                                 f"of interval={self.interval:g} s")
            if round(m) >= self.horizon:
                raise ValueError(f"dt={self.dt:g} s is not allowed; it must be shorter than the "
                                 f"horizon ({self.horizon} x {self.interval:g} s)")


@dataclass(frozen=True)
class CostWeights:
    """The OCP's cost weights (:mod:`ocp.nmpc.problem`); every vector is x, y, psi or per jet.

    Attributes
    ----------
    q_eta : tuple of 3 float
        Stage weights on the pose error ``[x, y, 2 sin(dpsi/2)]`` [1/(m^2 s), 1/(m^2 s), 1/(rad^2 s)].
    q_nu : tuple of 3 float
        Stage weights on the body velocities ``[u, v, r]`` [s/m^2, s/m^2, s/rad^2].
    w_power : float
        Weight on the jets' shaft power above its tangent at the steady-state target [1/(kW s)].
    r_thrust : tuple of 3 float
        Weights on each jet's thrust change ``(J_des - J) / 1 kN`` [1/s].
    r_angle : tuple of 3 float
        Weights on each jet's angle change ``phi_des - phi`` [1/(rad^2 s)].
    w_travel : float
        Weight on the jets' azimuth travel, the smoothed ``|phi_des - phi|`` summed over them, each
        weighted by its steady-state load [1/(rad s)].
    travel_smoothing : float
        Half-width of the rounding of that absolute value at zero [rad], > 0.
    travel_load : float
        Steady-state thrust at which a jet's travel weighs half [N], > 0: its share is
        ``J_s / (J_s + travel_load)``.
    terminal_eta : tuple of 3 float
        Terminal weights on the pose error [1/m^2, 1/m^2, 1/rad^2].
    terminal_nu : tuple of 3 float
        Terminal weights on the velocities [s^2/m^2, s^2/m^2, s^2/rad^2].
    """

    q_eta: tuple = (1.0, 1.0, 400.0)
    q_nu: tuple = (100.0, 100.0, 4.0e4)
    w_power: float = 0.3
    r_thrust: tuple = (0.05, 0.05, 0.05)
    r_angle: tuple = (3.0, 3.0, 3.0)
    w_travel: float = 6.0
    travel_smoothing: float = 0.03
    travel_load: float = 2000.0
    terminal_eta: tuple = (20.0, 20.0, 8000.0)
    terminal_nu: tuple = (2000.0, 2000.0, 8.0e5)

    def __post_init__(self) -> None:
        for name in ("q_eta", "q_nu", "r_thrust", "r_angle", "terminal_eta", "terminal_nu"):
            _set(self, name, check_weights(name, getattr(self, name), 3))
        _set(self, "w_power", check_nonnegative("w_power", self.w_power, " 1/(kW s)"))
        _set(self, "w_travel", check_nonnegative("w_travel", self.w_travel, " 1/(rad s)"))
        _set(self, "travel_smoothing",
             check_positive("travel_smoothing", self.travel_smoothing, " rad"))
        _set(self, "travel_load", check_positive("travel_load", self.travel_load, " N"))


@dataclass(frozen=True)
class JetConstraints:
    """What the OCP holds the jets to beyond the model's bounds.

    Attributes
    ----------
    thrust_rate_max : float
        Bound on each jet's thrust rate ``|J_des - J| / tau_J`` [N/s]; ``inf`` leaves it out.
    jets_available : tuple of 3 bool
        Jets A, B, C in service; one out of service is held at ``J_min`` [-] (CLI ``1,1,0``).
    """

    thrust_rate_max: float = math.inf
    jets_available: tuple = (True, True, True)

    def __post_init__(self) -> None:
        if not (isinstance(self.thrust_rate_max, (int, float)) and self.thrust_rate_max > 0):
            raise ValueError(f"thrust_rate_max={self.thrust_rate_max!r} is not allowed; "
                             "it must be > 0 N/s (inf to leave it out)")
        _set(self, "thrust_rate_max", float(self.thrust_rate_max))
        _set(self, "jets_available", check_flag_vector("jets_available", self.jets_available, 3))
        if not any(self.jets_available):
            raise ValueError("jets_available=(False, False, False) leaves no jet; at least one "
                             "jet must be available")


@dataclass(frozen=True)
class SolverSettings:
    """The NLP and QP solvers, their limits and the generated code (:mod:`ocp.nmpc.solvers`).

    Attributes
    ----------
    solver : str
        Main NLP solver: ``"fatrop"``, ``"sqp"`` (sqpmethod) or ``"ipopt"`` (in-memory reference).
    hessian : str
        ``"exact"`` (AD) or ``"gauss-newton"`` (sqp and ipopt only) [-].
    max_iter : int or None
        Iteration limit of a warm-started solve [-]; ``None``: 10 for sqp, 100 otherwise.
    tol : float
        Convergence tolerance, primal and dual [scaled units].
    cold_start_solver : str
        Solver of the first step and of the rescue after a failed solve; ``""``: the main one.
    cold_start_max_iter : int
        Iteration limit of those cold solves [-].
    accept_violation : float
        Largest constraint violation of a plan applied without reported convergence [scaled units].
    max_kkt : float
        Largest inf-norm of the Lagrangian gradient of such a plan [scaled units].
    verbose : bool
        The solvers' printout [-].
    codegen : bool
        Solve with the OCP Function generated to C (``VERENIKI_NMPC_CODEGEN=0``: in memory) [-].
    compile_flags : tuple of str
        C compiler flags; empty: codegen's ``-O2`` [-].
    qp_solver : str
        QP solver of ``solver="sqp"``: ``"qrqp"`` or ``"hpipm"`` (structured) [-].
    hpipm_mode : str
        hpipm's mode: ``"speed_abs"``, ``"speed"``, ``"balance"``, ``"robust"`` [-].
    hpipm_square_root_alg : int
        hpipm's Riccati recursion: 0 classical, 1 square root [-].
    host_blas : str
        BLASFEO/HPIPM of the generated hpipm solvers: ``""`` the CasADi wheel's, ``"auto"`` this
        CPU's host build in the codegen cache when there is one, or a host build's directory [-].
    """

    solver: str = "fatrop"
    hessian: str = "exact"
    max_iter: int | None = None
    tol: float = 1e-6
    cold_start_solver: str = ""
    cold_start_max_iter: int = 300
    accept_violation: float = 1e-3
    max_kkt: float = 1e-3
    verbose: bool = False
    codegen: bool = dataclasses.field(default_factory=codegen_default)
    compile_flags: tuple = ()
    qp_solver: str = "qrqp"
    hpipm_mode: str = "speed_abs"
    hpipm_square_root_alg: int = 0
    host_blas: str = ""

    def __post_init__(self) -> None:
        check_choice("qp_solver", self.qp_solver, QP_SOLVERS)
        check_choice("hpipm_mode", self.hpipm_mode, HPIPM_MODES)
        _set(self, "hpipm_square_root_alg",
             check_int("hpipm_square_root_alg", self.hpipm_square_root_alg, 0, 1))
        check_choice("solver", self.solver, SOLVERS)
        check_choice("hessian", self.hessian, HESSIANS)
        if self.hessian == "gauss-newton" and self.solver == "fatrop":
            raise ValueError("hessian='gauss-newton' is not available with solver='fatrop' "
                             "(fatrop is given the exact Hessian, stage by stage); use 'exact' "
                             "or solver='sqp' or 'ipopt'")
        if self.max_iter is not None:
            _set(self, "max_iter", check_int("max_iter", self.max_iter, 0, 100000))
        check_positive("tol", self.tol)
        check_finite("tol", self.tol)
        check_choice("cold_start_solver", self.cold_start_solver, ("",) + SOLVERS)
        _set(self, "cold_start_max_iter",
             check_int("cold_start_max_iter", self.cold_start_max_iter, 0, 100000))
        check_positive("accept_violation", self.accept_violation)
        check_positive("max_kkt", self.max_kkt)
        _set(self, "verbose", bool(self.verbose))
        if not isinstance(self.codegen, (bool, np.bool_)):
            raise ValueError(f"codegen={self.codegen!r} is not allowed; True or False")
        _set(self, "codegen", bool(self.codegen))
        _set(self, "compile_flags", check_compile_flags(self.compile_flags))
        _set(self, "host_blas", check_host_blas(self.host_blas))


@dataclass(frozen=True)
class RealTime:
    """The real-time iteration and the CPU-time deadline (:mod:`ocp.nmpc.rti`).

    Attributes
    ----------
    mode : str
        ``"rti"`` (default: the real-time iteration on hpipm) or ``"converged"`` (each solve
        to ``tol``) [-].
    real_time_iterations : int
        In ``mode="rti"``: at most this many SQP steps per control step (0: 3; at most 10) [-].
    rti_accept_violation : float
        Largest constraint violation of a real-time plan before a further step [scaled units].
    rti_last_violation : float
        Largest constraint violation of the last real-time iterate (after
        ``real_time_iterations`` steps) that is applied instead of the rescue, not in two steps
        in a row; at or below ``rti_accept_violation`` every such iterate is rescued
        [scaled units].
    rti_angle_regularisation : float
        Added to the real-time QP's Hessian at the jets' commanded angles, times ``sum(q_nu)``
        over the shipped one: shorter angle steps, the SQP's fixed point unchanged [1/rad^2].
    rti_feedback : str
        ``"qp"`` (default: the feedback solves the prepared QP at the measured state) or
        ``"predictor"`` (the preparation solves it at the predicted state, the feedback adds
        its first-order sensitivity, :mod:`ocp.nmpc.sensitivity`) [-].
    rti_hessian : str
        In ``mode="rti"`` with ``hessian="exact"``: ``"jets"`` (the dynamics' curvature in the
        jets' thrusts and angles only, the cost's whole) or ``"exact"``; ``""``: ``"jets"``
        there, and not applicable elsewhere [-].
    deadline : bool
        Act on the CPU-time budget (results then depend on the machine) [-].
    time_budget_s : float or None
        With ``deadline``: the CPU time a step may spend in its solvers [s]; ``None``: the
        control period.
    """

    mode: str = "rti"
    real_time_iterations: int = 0
    rti_accept_violation: float = 0.01
    rti_last_violation: float = 0.02
    rti_angle_regularisation: float = 0.3
    rti_feedback: str = "qp"
    rti_hessian: str = ""
    deadline: bool = False
    time_budget_s: float | None = None

    def __post_init__(self) -> None:
        check_choice("mode", self.mode, MODES)
        check_choice("rti_feedback", self.rti_feedback, RTI_FEEDBACKS)
        if self.rti_feedback != "qp" and self.mode != "rti":
            raise ValueError(f"rti_feedback={self.rti_feedback!r} applies to mode='rti' only "
                             "(the converged mode has no preparation); set mode=rti")
        if self.rti_hessian not in ("",) + RTI_HESSIANS:
            raise ValueError(f"rti_hessian={self.rti_hessian!r} is not known; choose one of "
                             f"{', '.join(RTI_HESSIANS)}, or '' for the mode's own")
        if self.rti_hessian and self.mode != "rti":
            raise ValueError(f"rti_hessian={self.rti_hessian!r} applies to mode='rti' only "
                             "(the converged mode's Hessian is hessian's); set mode=rti")
        check_positive("rti_accept_violation", self.rti_accept_violation)
        check_positive("rti_last_violation", self.rti_last_violation)
        check_nonnegative("rti_angle_regularisation", self.rti_angle_regularisation)
        _set(self, "real_time_iterations",
             check_int("real_time_iterations", self.real_time_iterations, 0, 100))
        if not isinstance(self.deadline, (bool, np.bool_)):
            raise ValueError(f"deadline={self.deadline!r} is not allowed; True or False")
        _set(self, "deadline", bool(self.deadline))
        if self.time_budget_s is not None:
            _set(self, "time_budget_s", check_positive("time_budget_s", self.time_budget_s, " s"))
            if not self.deadline:
                raise ValueError(f"time_budget_s={self.time_budget_s:g} s applies only with "
                                 "deadline=True (without it the solvers are bounded by their "
                                 "iteration limits alone)")


@dataclass(frozen=True)
class Estimation:
    """The disturbance EKF (:class:`ocp.nmpc.observer.DisturbanceEKF`).

    Attributes
    ----------
    observer : str
        ``"ekf"`` or ``"none"`` (no disturbance estimate) [-].
    use_estimated_state : bool
        Predict from the EKF's state (``True``) or from the measurement [-].
    ekf_disturbance_rate : tuple of 3 float
        Random-walk intensity of the wrench in {I} [N/sqrt(s), N/sqrt(s), N m/sqrt(s)].
    ekf_process_std : tuple of 4 float
        Process noise of position, heading, linear and angular velocity [m, rad, m/s, rad/s per sqrt(s)].
    ekf_measurement_std : tuple of 4 float
        Measurement noise of position, heading, linear and angular velocity [m, rad, m/s, rad/s].
    ekf_disturbance_max : tuple of 3 float
        Clamp of the disturbance estimate [N, N, N m].
    """

    observer: str = "ekf"
    use_estimated_state: bool = False
    ekf_disturbance_rate: tuple = (30.0, 30.0, 1.0e3)
    ekf_process_std: tuple = (1e-3, 1e-5, 1e-4, 1e-6)
    ekf_measurement_std: tuple = (0.1, 3.5e-3, 0.02, 5e-4)
    ekf_disturbance_max: tuple = (6e4, 6e4, 2e6)

    def __post_init__(self) -> None:
        check_choice("observer", self.observer, OBSERVERS)
        _set(self, "use_estimated_state", bool(self.use_estimated_state))
        _set(self, "ekf_disturbance_rate",
             check_weights("ekf_disturbance_rate", self.ekf_disturbance_rate, 3))
        _set(self, "ekf_process_std", check_weights("ekf_process_std", self.ekf_process_std, 4))
        std = check_vector("ekf_measurement_std", self.ekf_measurement_std, 4)
        if np.any(std <= 0):
            raise ValueError(f"ekf_measurement_std={std.tolist()} is not allowed; every std must "
                             "be > 0")
        _set(self, "ekf_measurement_std", tuple(float(v) for v in std))
        dmax = check_vector("ekf_disturbance_max", self.ekf_disturbance_max, 3)
        if np.any(dmax <= 0):
            raise ValueError(f"ekf_disturbance_max={dmax.tolist()} is not allowed; it must be > 0")
        _set(self, "ekf_disturbance_max", tuple(float(v) for v in dmax))


#: The sections of :class:`~ocp.nmpc.config.NMPCConfig`, by attribute, in ``--set`` order.
SECTIONS = {"discretisation": Discretisation, "cost": CostWeights, "jets": JetConstraints,
            "solving": SolverSettings, "real_time": RealTime, "estimation": Estimation}

__all__ = ["HESSIANS", "HPIPM_MODES", "MODES", "OBSERVERS", "QP_SOLVERS", "SECTIONS", "SOLVERS",
           "CostWeights", "Discretisation", "Estimation", "JetConstraints", "RealTime",
           "SolverSettings"]
