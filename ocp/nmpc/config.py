"""Settings of the constrained NMPC (:mod:`ocp.nmpc`), its OCP (:mod:`ocp.nmpc.problem`) and its EKF
(:mod:`ocp.nmpc.observer`), as one flat frozen dataclass so that ``vereniki run --set KEY=VALUE`` reaches
every field.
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
from .fields import check_compile_flags, check_flag_vector, check_weights, codegen_default

SOLVERS = ("sqp", "fatrop", "ipopt")
HESSIANS = ("exact", "gauss-newton")
# the structured QP and the real-time mode
MODES = ("converged", "rti")
QP_SOLVERS = ("qrqp", "hpipm")
HPIPM_MODES = ("speed_abs", "speed", "balance", "robust")
#: SQP steps per control step of ``mode="rti"`` by default, and at most: the second and later
#: only while the plan violates the constraints by more than ``rti_accept_violation``.
RTI_ITERATIONS = 3
RTI_MAX_ITERATIONS = 10


@dataclass(frozen=True)
class NMPCConfig:
    """Settings of the constrained NMPC.

    OCP (formulation in :mod:`ocp.nmpc.problem`)

    Attributes
    ----------
    horizon : int
        Number of shooting intervals N (>= 1). Default 40.
    interval : float
        Length of one shooting interval [s], in (0, 10]. Default 1 s.
    rk4_steps : int
        Explicit RK4 steps per interval (>= 1). Default 1 (RK4 with h = tau_phi: the angle lag's
        one-step factor is 0.375 against exp(-1) = 0.368).
    dt : float or None
        Control period [s], a whole multiple of ``interval``; ``None`` (default): one interval.
        The warm start is shifted by ``dt / interval`` intervals.
    q_eta : tuple of 3 float
        Stage weights on the pose error ``[x - x_r, y - y_r, 2 sin((psi - psi_r)/2)]``
        [1/(m^2 s), 1/(m^2 s), 1/(rad^2 s)].
    q_nu : tuple of 3 float
        Stage weights on the body velocities ``[u, v, r]`` [s/m^2, s/m^2, s/rad^2].
    w_power : float
        Weight on the jets' shaft power above its tangent at the steady-state target
        [1/(kW s)] (P the smooth view of the power curve).
    r_thrust : tuple of 3 float
        Weights on the thrust change ``(J_des,i - J_i) / 1 kN`` per jet [1/s].
    r_angle : tuple of 3 float
        Weights on the angle change ``phi_des,i - phi_i`` per jet [1/(rad^2 s)].
    terminal_eta, terminal_nu : tuple of 3 float
        Terminal weights on the pose error and the velocities at the end of the horizon
        [1/m^2, 1/m^2, 1/rad^2] and [s^2/m^2, s^2/m^2, s^2/rad^2].
    thrust_rate_max : float
        Optional bound on the jets' thrust rate ``|J_des,i - J_i| / tau_J`` [N/s]; ``inf``
        (default) leaves it out of the OCP.
    jets_available : tuple of 3 bool
        A jet out of service (``False``) has its thrust command held at ``J_min`` (the plant's
        idle thrust, the least it can be told; 10 N against 20 kN) over the whole horizon, and
        the steady-state target leaves it out. CLI: ``--set jets_available=1,1,0``.

    Tuning (Task A and B; reasoning and the runs behind it)
    -------------------------------------------------------
    * ``q_nu / q_eta = 100 s^2`` on x, y and psi: a 10 s time scale between position and speed,
      i.e. a well damped approach that still uses the full 60 kN during Task A's first 15 s;
      heading weighted 400 times the position (1 m ~ 2.9 deg), so that the 20 deg of Task A
      are turned out alongside the 28 m.
    * ``w_power = 0.3``: on Task A (calm, true state, 600 s) the paper's PI = (E/T)(G/T) was
      7.2e4 W m at 0.01, 6.3e4 at 0.1, 6.1e4 at 0.2-0.4 and 6.1e4 at 1.0 (the approach slows
      and G grows as fast as E falls); 0.3 sits in this flat optimum (MB-PID: 7.1e4).
    * ``r_angle = 3``: in the realistic sea (GPS sensor, 600 s) a small angle weight lets the
      NMPC slew its jets continually after the waves (at 0.01: angles swinging by +-100 deg, on
      the rate bound in 10 % of the steps), which costs energy and accuracy. Seed 0, Task A /
      Task B PI [W m]: 2.85e5 / 3.33e4 at 0.01, 2.73e5 / 2.44e4 at 0.1, 2.54e5 / 1.58e4 at 1,
      2.49e5 / 1.59e4 at 3, 2.48e5 / 1.73e4 at 10; seed 1 at 0.01 against 3: A 2.07e5 against
      1.84e5, B 2.07e4 against 1.04e4, E and G lower in all four. The price is in calm water with
      the true state, where idle jets (10 N) are not worth turning: Task B G 3.7 m s at 0.01,
      29.8 at 3 (the platform sits 5-7 cm off), Task A PI 6.08e4 against 6.16e4.
    * ``r_thrust = 0.05`` per kN^2: ten times more changed that PI by 0.4 %.
    * ``terminal_* = 20 x`` the stage weights (see :mod:`ocp.nmpc.problem`).

    Solver

    Attributes
    ----------
    solver : str
        ``"fatrop"`` (default: structure-exploiting interior point; generates C linked to the
        wheel's libfatrop; cold-starts), ``"sqp"`` (CasADi sqpmethod + qrqp, exact Hessian;
        self-contained C; fastest at the median warm step, but its dense active-set QPs have a
        long tail) or ``"ipopt"`` (in-memory reference). Measured in closed loop, 600 s in
        the realistic sea with the GPS sensor, generated C: fatrop alone 14.5 s of CPU per
        Task A run, per step median 18.7 ms, p99 58 ms, max 82 ms (Task B); sqp warm with the
        fatrop rescue 39 s, median 16.8 ms, p99 787 ms, max 1.27 s, and 8 % of the steps
        rescued; E, G and PI within 1.2 % of each other (both solve the OCP to ``tol``).
    hessian : str
        ``"exact"`` (default; Lagrangian Hessian by AD) or ``"gauss-newton"`` (J_r^T J_r of the
        least-squares terms plus the exact curvature of the power term: convex QPs, but slow
        convergence on this OCP; see :mod:`ocp.nmpc.problem`). For sqp and ipopt; fatrop always uses
        the exact Hessian (its CasADi interface takes no custom one).
    max_iter : int or None
        Iteration limit of a warm-started solve (>= 0; 0 only to inject a failure). ``None``
        (default): 10 for sqp (1 iteration median; a solve that needs more goes to the
        cold-start solver), 100 for fatrop and ipopt (12 and 9 iterations median warm). With
        one solver for every solve (``cold_start_solver`` empty or equal to ``solver``, no
        real-time iterations) every solve may take ``max(max_iter, cold_start_max_iter)``.
    tol : float
        Convergence tolerance (primal and dual, in the solver's scaled units).
    real_time_iterations : int
        0 (default): iterate to ``tol``. k > 0: a real-time scheme with exactly k SQP
        iterations per control step (full steps, no line search), only with ``solver="sqp"``;
        a plan is applied when its constraint violation is below ``accept_violation``. In
        ``mode="rti"``: at most k (1-10; 0 means 3) steps, the second and later only while
        the plan violates the constraints by more than ``rti_accept_violation``.
    cold_start_solver : str
        Solver for the first step and the rescue after the main solver failed: ``""``
        (default: the main solver alone for every solve),
        ``"fatrop"`` (e.g. with ``solver="sqp"``), ``"ipopt"`` or ``"sqp"``.
    cold_start_max_iter : int
        Iteration limit of those cold solves (first step: 80 fatrop iterations at Task A).
    accept_violation : float
        Largest constraint violation [scaled units] of a plan that is applied although the
        solver did not report convergence (real-time iterations, generated solvers).
    max_kkt : float
        Largest inf-norm of the Lagrangian gradient of such a plan (scaled units).
    verbose : bool
        Solver printout.
    deadline : bool
        Act on the CPU-time budget as a controller on the platform must (``True``), or leave
        every step's solve to its iteration limits (``False``, default). Off, a run's results
        are a function of its inputs alone, whatever the machine's speed or load; each run
        still reports its step times and how many steps took longer than the control period
        (``solve_time_p99_ms``, ``steps_over_period``). On, the results depend on the
        machine, and the run record says so (``controller_config.deadline``).
    time_budget_s : float or None
        With ``deadline``: the CPU time [s] one control step may spend in its solvers
        (``None``, default: the control period). Past it the step's plan is not applied: the
        step falls back to the shifted previous plan (``status="fallback"``,
        ``info["reason"]`` says the budget was exceeded) and no rescue solve starts. A late
        plan is still applied when there is no plan to fall back on (the first step: the
        alternative is idle jets); ``info["budget_exceeded"]`` says so. Measured with the
        calling thread's CPU clock, so that other processes do not count (cache and memory
        contention, a slower or throttled CPU still do). Bounded inside the solve by ipopt's
        ``max_cpu_time`` (in memory, when there is a plan to fall back on) and, for fatrop
        and sqpmethod, which have no time option in CasADi 3.8.2, by the iteration limits (a
        generated solver's limits are compiled in; the budget is checked after its call and
        leaves its Function and cache key alone). A
        state beyond the OCP's range (:data:`ocp.nmpc.STATE_RANGE`) or a guess whose cost
        overflows never reaches the solver: fatrop iterates on such input for minutes.

    Observer (see :class:`ocp.nmpc.observer.DisturbanceEKF`)

    Attributes
    ----------
    observer : str
        ``"ekf"`` (default) or ``"none"`` (no disturbance estimate).
    use_estimated_state : bool
        Start the prediction from the EKF's state estimate (``True``) or from the measurement
        (``False``, default: what the sensor chain reports; the EKF then only supplies the
        disturbance).
    ekf_disturbance_rate : tuple of 3 float
        Random-walk intensity of the disturbance wrench in {I}: standard deviation of its change
        per sqrt(second) [N/sqrt(s), N/sqrt(s), N m/sqrt(s)].
    ekf_process_std : tuple of 4 float
        Process noise (std per sqrt(s)) of the position, the heading, the linear and the angular
        velocity [m, rad, m/s, rad/s per sqrt(s)] (model error of the prediction).
    ekf_measurement_std : tuple of 4 float
        Measurement noise std of position, heading, linear and angular velocity
        [m, rad, m/s, rad/s]; the jets' thrusts and angles are reported by the jets (1 N, 1e-3 rad).
    ekf_disturbance_max : tuple of 3 float
        Clamp of the disturbance estimate [N, N, N m] (a sensor fault must not make the plan
        absurd).

    EKF tuning: the measurement noise of the GPS/compass chain (0.1 m, 0.2 deg; differenced
    rates 0.02 m/s, 5e-4 rad/s after its Butterworth filter) and a random walk of 30 N/sqrt(s)
    (1 kN m/sqrt(s)): the estimate follows a steady push on a time scale of about a minute. With
    100-300 N/sqrt(s) it followed the sensor's 4 s lag and the waves (+-40 kN, +-400 kN m in the
    sea) and the OCP had to be rescued every few steps. Against a constant 0.5 m/s current in
    Task A (ideal sensor) the estimate follows the larger drag while the platform moves into the
    current (up to 29 kN at 60 s) and settles on the current's 8.9 kN at rest by 180 s.

    Generated solver (see :mod:`ocp.nmpc.codegen`)

    Attributes
    ----------
    codegen : bool
        Solve with the OCP Function generated to C, compiled and loaded by ``casadi.external``
        (``True``, default) or in memory (``False``). The build is cached by content (codegen's
        cache, ``$VERENIKI_CACHE_DIR``): the first use of a configuration compiles (about 1-2
        min per solver at -O2 for the default horizon), later uses load. Without a working C
        compiler the controller warns once and runs in memory. The default is read from the
        environment variable ``VERENIKI_NMPC_CODEGEN`` (``0`` makes it ``False``; the test
        suite sets it so that only the tests of the generated solver compile).
    compile_flags : tuple of str
        C compiler flags; empty (default) means codegen's default (``-O2``). A string is split
        like a shell command line (``"-O3 -march=native"``).

    Structured QP and the real-time mode

    Attributes
    ----------
    mode : str
        ``"converged"`` (default): the solvers above, each solve to ``tol``. ``"rti"``: the
        real-time iteration — a full SQP step (exact Hessian) whose QP hpipm solves on the
        OCP's structure, repeated (up to ``real_time_iterations``) while its plan violates the
        constraints by more than ``rti_accept_violation``; the converged ``cold_start_solver``
        (default fatrop) for the first step and as the rescue when a QP fails or the plan still
        violates them. It sets ``solver="sqp"``, ``qp_solver="hpipm"``,
        ``real_time_iterations`` (3 unless given) and ``cold_start_solver`` (fatrop).
    qp_solver : str
        The QP solver of ``solver="sqp"``: ``"qrqp"`` (default in the converged mode; CasADi's
        sparse-QR active set on the whole KKT system, self-contained C) or ``"hpipm"`` (the
        structured interior point of the CasADi wheel, given the stages ``N``, ``nx``, ``nu``,
        ``ng``; ``inf = 1e4``: hpipm's default 1e8 boxes every free variable and a quarter of
        the QPs then hit the iteration limit).
    hpipm_mode : str
        hpipm's mode: ``"speed_abs"`` (default, the fastest), ``"speed"``, ``"balance"``,
        ``"robust"``. With the exact, indefinite Hessian of this OCP the speed modes need the
        classical Riccati recursion (``hpipm_square_root_alg=0``); measured in
        :mod:`ocp.nmpc.rti`.
    rti_accept_violation : float
        Largest constraint violation [scaled units] of a real-time plan in ``mode="rti"``
        (default 0.01); above it a further SQP step, then the rescue. The bounds and the linear
        angle-rate constraint hold exactly after any full step, so what it limits is the
        shooting gaps' nonlinearity. Measured (sea, GPS, seed 0, 600 s; E, G, PI against the
        converged NMPC): with 3 iterations 0.01 gave Task A -0.2/-0.2/-0.4 %, Task B (0.19)
        -0.0/+0.2/+0.2 %; 1e9 (never a further step) Task A +1.3/+0.8/+2.2 %.
    hpipm_square_root_alg : int
        hpipm's ``square_root_alg`` (0 classical Riccati, the default, 1 square-root). CasADi
        does not expose it: it is set in the generated C (:mod:`codegen.fixups`); in memory
        (``codegen=False``), where CasADi always runs 1, 0 makes the QP solver qrqp instead
        (the square-root Riccati fails on most of this OCP's indefinite QPs; measurements in
        :mod:`ocp.nmpc.rti`). Only used with ``qp_solver="hpipm"``.
    """

    horizon: int = 40
    interval: float = 1.0
    rk4_steps: int = 1
    dt: float | None = None
    q_eta: tuple = (1.0, 1.0, 400.0)
    q_nu: tuple = (100.0, 100.0, 4.0e4)
    w_power: float = 0.3
    r_thrust: tuple = (0.05, 0.05, 0.05)
    r_angle: tuple = (3.0, 3.0, 3.0)
    terminal_eta: tuple = (20.0, 20.0, 8000.0)
    terminal_nu: tuple = (2000.0, 2000.0, 8.0e5)
    thrust_rate_max: float = math.inf
    jets_available: tuple = (True, True, True)
    solver: str = "fatrop"
    hessian: str = "exact"
    max_iter: int | None = None
    tol: float = 1e-6
    real_time_iterations: int = 0
    cold_start_solver: str = ""
    cold_start_max_iter: int = 300
    accept_violation: float = 1e-3
    max_kkt: float = 1e-3
    verbose: bool = False
    deadline: bool = False
    time_budget_s: float | None = None
    observer: str = "ekf"
    use_estimated_state: bool = False
    ekf_disturbance_rate: tuple = (30.0, 30.0, 1.0e3)
    ekf_process_std: tuple = (1e-3, 1e-5, 1e-4, 1e-6)
    ekf_measurement_std: tuple = (0.1, 3.5e-3, 0.02, 5e-4)
    ekf_disturbance_max: tuple = (6e4, 6e4, 2e6)
    # generated solver
    codegen: bool = dataclasses.field(default_factory=codegen_default)
    compile_flags: tuple = ()
    # structured QP and the real-time mode
    mode: str = "converged"
    qp_solver: str = "qrqp"
    hpipm_mode: str = "speed_abs"
    rti_accept_violation: float = 0.01
    hpipm_square_root_alg: int = 0

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)
        self._structured_qp(set_)
        set_("horizon", check_int("horizon", self.horizon, 1, 1000))
        check_positive("interval", self.interval, " s")
        if self.interval > 10.0:
            raise ValueError(f"interval={self.interval:g} s is not allowed; it must be in (0, 10] s")
        set_("interval", float(self.interval))
        set_("rk4_steps", check_int("rk4_steps", self.rk4_steps, 1, 100))
        if self.dt is not None:
            set_("dt", check_dt(self.dt))
            m = self.dt / self.interval
            if abs(m - round(m)) > 1e-9 * max(1.0, m) or round(m) < 1:
                raise ValueError(f"dt={self.dt:g} s is not allowed; it must be a whole multiple "
                                 f"of interval={self.interval:g} s")
            if round(m) >= self.horizon:
                raise ValueError(f"dt={self.dt:g} s is not allowed; it must be shorter than the "
                                 f"horizon ({self.horizon} x {self.interval:g} s)")
        for name in ("q_eta", "q_nu", "r_thrust", "r_angle", "terminal_eta", "terminal_nu"):
            set_(name, check_weights(name, getattr(self, name), 3))
        set_("w_power", check_nonnegative("w_power", self.w_power, " 1/(kW s)"))
        if not (isinstance(self.thrust_rate_max, (int, float)) and self.thrust_rate_max > 0):
            raise ValueError(f"thrust_rate_max={self.thrust_rate_max!r} is not allowed; "
                             "it must be > 0 N/s (inf to leave it out)")
        set_("thrust_rate_max", float(self.thrust_rate_max))
        set_("jets_available", check_flag_vector("jets_available", self.jets_available, 3))
        if not any(self.jets_available):
            raise ValueError("jets_available=(False, False, False) leaves no jet; at least one "
                             "jet must be available")
        check_choice("solver", self.solver, SOLVERS)
        check_choice("hessian", self.hessian, HESSIANS)
        if self.hessian == "gauss-newton" and self.solver == "fatrop":
            raise ValueError("hessian='gauss-newton' is not available with solver='fatrop' "
                             "(its CasADi interface takes no custom Hessian); use 'exact'")
        if self.max_iter is not None:
            set_("max_iter", check_int("max_iter", self.max_iter, 0, 100000))
        check_positive("tol", self.tol)
        set_("real_time_iterations",
             check_int("real_time_iterations", self.real_time_iterations, 0, 100))
        if self.real_time_iterations and self.solver != "sqp":
            raise ValueError(f"real_time_iterations={self.real_time_iterations} needs solver='sqp' "
                             f"(got solver={self.solver!r})")
        check_choice("cold_start_solver", self.cold_start_solver, ("",) + SOLVERS)
        set_("cold_start_max_iter", check_int("cold_start_max_iter", self.cold_start_max_iter, 0,
                                              100000))
        check_positive("accept_violation", self.accept_violation)
        check_positive("max_kkt", self.max_kkt)
        set_("verbose", bool(self.verbose))
        if not isinstance(self.deadline, (bool, np.bool_)):
            raise ValueError(f"deadline={self.deadline!r} is not allowed; True or False")
        set_("deadline", bool(self.deadline))
        if self.time_budget_s is not None:
            set_("time_budget_s", check_positive("time_budget_s", self.time_budget_s, " s"))
            if not self.deadline:
                raise ValueError(f"time_budget_s={self.time_budget_s:g} s applies only with "
                                 "deadline=True (without it the solvers are bounded by their "
                                 "iteration limits alone)")
        check_choice("observer", self.observer, ("ekf", "none"))
        set_("use_estimated_state", bool(self.use_estimated_state))
        set_("ekf_disturbance_rate", check_weights("ekf_disturbance_rate", self.ekf_disturbance_rate, 3))
        set_("ekf_process_std", check_weights("ekf_process_std", self.ekf_process_std, 4))
        std = check_vector("ekf_measurement_std", self.ekf_measurement_std, 4)
        if np.any(std <= 0):
            raise ValueError(f"ekf_measurement_std={std.tolist()} is not allowed; every std must "
                             "be > 0")
        set_("ekf_measurement_std", tuple(float(v) for v in std))
        dmax = check_vector("ekf_disturbance_max", self.ekf_disturbance_max, 3)
        if np.any(dmax <= 0):
            raise ValueError(f"ekf_disturbance_max={dmax.tolist()} is not allowed; it must be > 0")
        set_("ekf_disturbance_max", tuple(float(v) for v in dmax))
        check_finite("tol", self.tol)
        # generated solver
        if not isinstance(self.codegen, (bool, np.bool_)):
            raise ValueError(f"codegen={self.codegen!r} is not allowed; True or False")
        set_("codegen", bool(self.codegen))
        set_("compile_flags", check_compile_flags(self.compile_flags))

    def _structured_qp(self, set_) -> None:
        """Check the fields of the structured QP and expand ``mode="rti"`` (before the rest is
        checked, so that the fields it sets are checked too)."""
        check_choice("mode", self.mode, MODES)
        check_choice("qp_solver", self.qp_solver, QP_SOLVERS)
        check_choice("hpipm_mode", self.hpipm_mode, HPIPM_MODES)
        check_positive("rti_accept_violation", self.rti_accept_violation)
        set_("hpipm_square_root_alg",
             check_int("hpipm_square_root_alg", self.hpipm_square_root_alg, 0, 1))
        if self.mode == "rti":
            if self.cold_start_solver == "sqp":
                raise ValueError("mode='rti' with cold_start_solver='sqp' is not allowed; its "
                                 "rescue is a converged solver: 'fatrop' (default) or 'ipopt'")
            n = check_int("real_time_iterations", self.real_time_iterations, 0,
                          RTI_MAX_ITERATIONS)
            set_("solver", "sqp")
            set_("qp_solver", "hpipm")
            set_("real_time_iterations", n or RTI_ITERATIONS)
            set_("cold_start_solver", self.cold_start_solver or "fatrop")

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
        ``ekf_disturbance_rate`` times ``scale**2``.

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
            ekf_disturbance_rate=times(self.ekf_disturbance_rate, slow))
