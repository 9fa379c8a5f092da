"""Constrained NMPC for Vereniki: thrust and jet angle-rate bounds inside the optimisation, the
energy-optimal allocation embedded, offset-free under unknown disturbances.

Per control step: the EKF (:mod:`ocp.nmpc.observer`) updates the state and the disturbance wrench from
the measurement; the OCP (:mod:`ocp.nmpc.problem`) is solved from the shifted previous solution for
the jets' thrusts and angles directly (no allocation, no parasitic-thrust heuristic); the first
command of the plan is applied and the EKF predicts with it.

Robustness
----------
* Warm start: the previous primal solution and the multipliers, shifted by the intervals elapsed
  since it was computed.
* Solvers: the main solver (default ``fatrop``: a structure-exploiting interior point that
  copes with a poor guess, every step; the first step with ``cold_start_max_iter``) and
  optionally a cold-start solver for the first step and whenever the main solver fails (e.g.
  ``solver="sqp", cold_start_solver="fatrop"``: sqpmethod + qrqp warm, fastest at the median
  step but with a long tail of slow QPs in a sea; the numbers are in ``docs/nmpc.md``).
* Generated C by default (``NMPCConfig.codegen``): the registry's factory
  :func:`ocp.nmpc.factory.make_nmpc` builds the OCP, has its solvers' Functions generated,
  compiled, cached by content and loaded by ``casadi.external`` (:mod:`ocp.nmpc.codegen`) and
  hands them to :class:`NMPC`, which only calls them (it never builds anything itself);
  without a C compiler one warning and the in-memory solvers; ``info["codegen"]`` says which.
* A returned plan is accepted when it is finite and (solver statistics where available, else
  the Function's own indicators) converged, or — in the real-time mode — when its constraint
  violation is below ``rti_accept_violation`` (after up to ``real_time_iterations`` SQP steps,
  :mod:`ocp.nmpc.rti`). Otherwise the step applies the previous accepted plan,
  shifted (``info["status"]`` names the failure), and the next step tries again from it: the
  controller recovers as soon as a solver does.
* Deterministic by default: every solve is bounded by its iteration limits, never by a
  clock, so a run's results do not depend on the machine's speed or load. With
  ``NMPCConfig.deadline`` a time budget per step (``time_budget_s``, default the control
  period), in CPU time of the calling thread: a plan that comes later is not applied where
  there is a plan to fall back on (``status="fallback"``, the reason says so) and no rescue
  solve starts; inside the solve, ipopt stops itself (``max_cpu_time``), fatrop and sqpmethod
  at their iteration limits. A state beyond :data:`STATE_RANGE` or a guess whose cost overflows never reaches
  the solver (fatrop iterated for minutes on eta[0] = 1e12 m). :meth:`safe_command` is what a
  command guard applies instead of a step.
* The command sent is always finite and inside the bounds: thrust in [J_min, J_max] (a jet out
  of service at J_min), angle within 0.84 tau_phi of the measured jet angle. An out-of-bound
  value (only possible from a fallback plan or a solver tolerance) is clipped, and
  ``info["clipped"]`` says so. A non-finite measurement gives the shifted plan (or the idle
  command: J_min, present angles) and ``status="nonfinite_measurement"``.

Control period: 1 s, the OCP's interval. The command is held over the period by the simulator,
exactly as the OCP's zero-order hold assumes, so the first interval of the plan is what the plant
does; the platform's time constants are tens of seconds (mass 659 t, 60 kN: 0.09 m/s^2) and the
jets' are 1-2 s, which 1 s intervals resolve (RK4 on the 1 s angle lag is accurate to 2 %). A
0.5 s period would halve the delay in rejecting a gust but double the solver load; the sea's
first-order wave motion (0.15-1 Hz) is filtered out by the sensor anyway.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from model import NX, Platform, PowerCurve
from model.numeric import NumericFunction

from ..interface import ControlProblem, Measurement, Status
from . import multiple_shooting as ms
from . import rti as nmpc_rti
from .config import NMPCConfig
from .layout import FUNCTION_OUTPUTS
from .observer import EKF_FUNCTIONS, DisturbanceEKF, unwrap_like
from .phases import RealTimePhases
from .problem import NMPCProblem

__all__ = ["NMPC", "NMPCConfig", "NMPCProblem", "STATE_RANGE"]

#: A solver candidate's start (``(solver, COLD_GUESS)``): the cold guess of the state
#: (:meth:`NMPCProblem.initial_guess`) with the cold solver's settings, instead of the shifted
#: solution (``(solver, False)`` with the warm settings, ``(solver, True)`` with the cold ones).
COLD_GUESS = "cold guess"

#: Largest |x0 / X_SCALE| the solver is started from: 10 km, 1 km/s, 1e7 N, 1e4 rad (unwrapped
#: angles: 1600 turns), far outside any operation, yet where double precision still resolves
#: a plan's O(1) steps against the state.
STATE_RANGE = 1e4


#: The real-time step's phase Functions (:meth:`ocp.nmpc.NMPCProblem.rti_split_functions`).
PHASES = ("rti_prepare", "rti_feedback", "rti_gain")


class NMPC(RealTimePhases):
    """The constrained NMPC controller (see the module docstring and :class:`NMPCConfig`).

    In ``mode="rti"`` a step is :meth:`prepare` (what does not depend on the measurement, done
    by the closed loop after the previous command was applied) then :meth:`feedback`; ``step``
    is both (:mod:`ocp.nmpc.phases`).

    Parameters
    ----------
    platform : model.Platform
        The controller's nominal model.
    problem : ControlProblem
        The task (its target pose is the reference).
    config : NMPCConfig, optional
    power_curve : model.PowerCurve, optional
        For the energy term (default the shipped curve).
    ocp : NMPCProblem, optional
        The OCP, when the caller built it already (the factory, for the Functions it generated);
        default one built from ``platform``, ``config`` and ``power_curve``.
    functions : dict, optional
        Solver name -> a loaded generated solver, and the EKF's updates by name
        (:meth:`use_function`). Without any, the NMPC
        solves in memory and its ``config.codegen`` is ``False``: this class never generates
        code; :func:`ocp.nmpc.factory.make_nmpc` does.
    codegen_status : str, optional
        One line on which solvers it has and why (``info["codegen"]`` of every step).
    codegen_builds : dict, optional
        Solver name -> :class:`codegen.BuildResult` of ``functions``.

    Attributes
    ----------
    ocp : NMPCProblem
        The OCP and its solvers.
    observer : DisturbanceEKF or None
    functions : dict
        Solver name -> a CasADi Function with the signature of :meth:`NMPCProblem.function`
        (e.g. the generated C loaded by ``casadi.external``) used instead of the in-memory
        solver, and ``"ekf_predict"``/``"ekf_update"`` -> the EKF's; see :meth:`use_function`.
    """

    name = "nmpc"

    def __init__(self, platform: Platform, problem: ControlProblem,
                 config: NMPCConfig | None = None, power_curve: PowerCurve | None = None, *,
                 ocp: NMPCProblem | None = None, functions: dict | None = None,
                 codegen_status: str | None = None, codegen_builds: dict | None = None):
        cfg = config if config is not None else (ocp.config if ocp is not None else NMPCConfig())
        if ocp is not None and dataclasses.replace(ocp.config, codegen=cfg.codegen) != cfg:
            raise ValueError("ocp.config differs from config (other than codegen); build the "
                             "NMPCProblem from the same NMPCConfig")
        if cfg.codegen and not functions:     # what ran, not what was asked for
            cfg = dataclasses.replace(cfg, codegen=False)
            codegen_status = codegen_status or ("in-memory: no generated solvers were given "
                                                "(ocp.nmpc.make_nmpc builds them)")
        self.platform = platform
        self.params = platform.params
        self.problem = problem
        self.config = cfg
        self.dt = cfg.control_dt
        self.ocp = ocp if ocp is not None else NMPCProblem(platform, cfg, power_curve)
        self.eta_ref = np.asarray(problem.eta_target, float)
        # the problem's EKF Functions where it models this platform: built once, generated with
        # the solvers
        shared = self.ocp.observer_functions() if self.ocp.platform is platform else None
        self.observer = (DisturbanceEKF(platform, self.dt, cfg, functions=shared)
                         if cfg.observer == "ekf" else None)
        self._jet_wrench = NumericFunction(platform.jet_wrench)    # no DM conversions per step
        self.functions: dict = {}
        self._numeric: dict = {}
        for name, fn in (functions or {}).items():
            self.use_function(name, fn)
        self.codegen_builds: dict = dict(codegen_builds or {})
        self.codegen_status = codegen_status or "in-memory: codegen=False"
        self._warm = ms.WarmStart()
        self.reset(0.0, None)

    # --- setup ----------------------------------------------------------------------------------
    def use_function(self, solver: str, function) -> None:
        """Solve with ``function`` (same signature as ``ocp.function(solver)``) for ``solver``;
        for ``"ekf_predict"`` and ``"ekf_update"`` run the EKF's update with it.

        The factory passes the generated, compiled and loaded solvers here; they have no
        statistics, so acceptance then rests on their ``max_violation`` and ``kkt_inf``.
        """
        if solver in EKF_FUNCTIONS:
            if self.observer is None:
                raise ValueError(f"solver={solver!r}: this NMPC has no EKF (observer="
                                 f"{self.config.observer!r})")
            self.observer.use_function(solver, function)
            self.functions[solver] = function
            return
        if solver not in ("sqp", "fatrop", "ipopt", *PHASES):
            raise ValueError(f"solver={solver!r} is not known; choose one of sqp, fatrop, "
                             f"ipopt, {', '.join(PHASES)}, {', '.join(EKF_FUNCTIONS)}")
        expected = (self.ocp.rti_split_functions()[solver].name_out() if solver in PHASES
                    else FUNCTION_OUTPUTS)
        if list(function.name_out()) != list(expected):
            raise ValueError(f"function outputs {function.name_out()} differ from the OCP's "
                             f"{list(expected)}")
        self.functions[solver] = function
        self._numeric[solver] = NumericFunction(function)   # no DM conversions per step

    def solver_overrides(self, solver: str, cold: bool = False) -> dict:
        """:meth:`NMPCConfig.solver_overrides` of this controller's config."""
        return self.config.solver_overrides(solver, cold)

    def solver_specs(self) -> dict:
        """Solver name -> ``(function, solver_options)`` for every solver this controller uses
        (:meth:`NMPCProblem.solver_specs`): what :func:`ocp.nmpc.factory.make_nmpc` generates to C."""
        return self.ocp.solver_specs()

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        self._warm.reset()        # last accepted solution and multipliers (scaled)
        self._plan = None         # its command plan (N, 6)
        self._age = 0             # intervals since the accepted plan's first command
        self._x_last = None       # last finite (unwrapped) measured state
        self._failures = 0        # consecutive failed steps
        self._inexact = False     # the last step applied its last real-time iterate
        self._prepared = None     # the next step's preparation (ocp.nmpc.phases)
        self._applied = None      # the last command, until the EKF's time update takes it
        self._last_target = None  # (estimate, its steady-state target) of the last solve
        if measurement is not None and measurement.finite:
            self._x_last = np.asarray(measurement.x, float)
        if self.observer is not None:
            self.observer.reset(self._x_last if self._x_last is not None else np.zeros(NX))

    # --- one step -------------------------------------------------------------------------------
    def step(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        """One control step: :meth:`prepare` (unless a valid preparation is at hand) and
        :meth:`feedback`."""
        return self.feedback(t, m)

    def feedback(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        """The step's feedback phase: the measurement update, the solve from the prepared
        QP (preparing first when no valid preparation is at hand), the command.
        ``info["prepare_time_s"]`` and ``info["feedback_time_s"]`` time the two phases,
        ``info["solve_time_s"]`` is their sum."""
        prep = self._take_prepared()
        t_start = time.perf_counter()
        cfg = self.config
        info = {"codegen": self.codegen_status,  # generated solver or why not
                "iterations": None, "cost": np.nan, "max_violation": np.nan, "kkt_inf": np.nan,
                "solver": None, "fallback": False, "converged": False, "attempts": []}
        self._age += cfg.shift
        if not m.finite:
            info["status"] = Status.NONFINITE_MEASUREMENT
            info["reason"] = "a measured entry is NaN or infinite"
            u = self._fallback_command()
            info["fallback"] = True
            self._failures += 1
        else:
            info["budget_exceeded"] = False
            y = m.x if self._x_last is None else unwrap_like(m.x, self._x_last)
            self._x_last = y
            if self.observer is not None:
                self.observer.update(y)
                d_hat = self.observer.d
                x0 = self.observer.x if cfg.use_estimated_state else y
            else:
                d_hat = np.zeros(3)
                x0 = y
            info["d_hat"] = d_hat
            if prep.predicted is not None:      # solved at the predicted state
                out, reason, d_solved = self._predicted_step(prep, x0, d_hat, info)
            else:
                out, reason = self._solve(x0, d_hat, info, prep)
                d_solved = d_hat
            info["reason"] = reason
            self._inexact = reason == "real_time_last"
            if out is not None:
                self._last_target = (d_solved, np.asarray(out["J_target"], float).reshape(-1))
                info["status"] = Status.OK
                self._accept(out)
                u = out["u_plan"][:, 0].copy()
                self._failures = 0
            else:
                info["status"] = Status.FALLBACK if self._has_plan() else Status.SOLVER_FAILED
                u = self._fallback_command()
                info["fallback"] = True
                self._failures += 1
        u, clipped = self._enforce_bounds(u)
        info["clipped"] = clipped
        self._applied = u         # the EKF predicts with it in the next preparation
        info["tau_des"] = self._jet_wrench(u[0:3], u[3:6]).reshape(3)
        info["prepare_time_s"] = prep.time_s
        info["feedback_time_s"] = time.perf_counter() - t_start
        info["solve_time_s"] = prep.time_s + info["feedback_time_s"]
        return u, info

    def safe_command(self, measurement: Measurement | None = None) -> np.ndarray:
        """The command of a step whose measurement must not reach the law (a command guard).

        The last accepted plan shifted to now (the plan advances by one control period, as in
        a step), else the jets idling at J_min at their present angles; inside the bounds of
        :meth:`step` (angles within one period's turn of the present ones). The present angles
        are the measured ones where they are finite and within :data:`STATE_RANGE` rad (only
        the angles are taken from a measurement that must not reach the law), else the last
        measured. The EKF predicts with the command, so a later step starts at the right time.
        """
        self._time_update()
        self._age += self.config.shift
        self._failures += 1
        phi = np.asarray(measurement.phi, float) if measurement is not None else None
        if phi is not None and np.all(np.isfinite(phi)) and np.all(np.abs(phi) <= STATE_RANGE):
            last = self._x_last if self._x_last is not None else np.zeros(NX)
            self._x_last = last.copy()
            self._x_last[9:12] = unwrap_like(np.r_[last[:9], phi], last)[9:12]
        u, _ = self._enforce_bounds(self._fallback_command())
        if self.observer is not None:
            self.observer.predict(u)
        return u

    # --- internals ------------------------------------------------------------------------------
    def _solve(self, x0, d_hat, info, prep=None) -> tuple[dict | None, str]:
        cfg, ocp, warm = self.config, self.ocp, self._warm
        cold = cfg.cold_solver
        split = prep is not None and prep.qp is not None
        if warm.empty:
            w0 = ocp.initial_guess(x0)
            lx = lg = None
            sequence = [(cold, True)]
        else:
            if prep is not None and prep.w0 is not None:    # the prepared shift
                w0 = prep.w0.copy()
                w0[:NX] = np.asarray(x0, float).reshape(NX) / ocp.x_scale
                lx, lg = prep.lam_x, prep.lam_g
            else:
                w0 = ocp.shift_primal(warm.w, x0, self._age)
                lx, lg = ocp.shift_dual(warm.lam_x, warm.lam_g, self._age)
            sequence = [(cfg.solver, False)]
            if cold != cfg.solver:
                sequence.append((cold, True))
            # a converged solver that fails from the shifted guess once more from the cold
            # one: the shifted guess of a jet turning round can leave fatrop at its
            # iteration limit where the cold guess takes a quarter of them
            sequence.append((cold, COLD_GUESS))

        # the real-time step needs no finite guess (its outputs are checked); a converged solver
        # does (fatrop iterates for minutes), so its check waits for it
        first_rti = nmpc_rti.is_rti(cfg, sequence[0][0], self.solver_overrides(*sequence[0]))
        refused = self._check_guess(x0, d_hat, w0, finite=not first_rti)
        if refused is not None:
            return None, f"{sequence[0][0]}:{refused}"
        # the thread's CPU clock is a system call (3 us, and a point where a loaded machine
        # preempts the step): read only when a deadline acts on it
        clock = time.thread_time if cfg.deadline else _no_clock
        budget, cpu0 = cfg.time_budget, clock()

        def attempt(candidate):
            solver, is_cold = candidate
            fresh = is_cold == COLD_GUESS
            start, lam_x, lam_g = (ocp.initial_guess(x0), None, None) if fresh else (w0, lx, lg)
            overrides = self.solver_overrides(solver, bool(is_cold))
            spent = clock() - cpu0
            if info["attempts"] and spent > budget:        # no rescue once the budget is gone
                if fresh:                       # the retry of a rescue: not even that
                    return None, False, None
                info["attempts"].append({"solver": solver, "status": "skipped",
                                         "iterations": None})
                return None, False, "time_budget_exceeded"
            rti = nmpc_rti.is_rti(cfg, solver, overrides)
            if first_rti and not rti:
                refused = self._check_guess(x0, d_hat, start)
                if refused is not None:
                    info["attempts"].append({"solver": solver, "status": refused,
                                             "iterations": None})
                    return None, False, refused
            if rti and split:       # the prepared QP with the measured initial state
                out = self._call_feedback(x0, d_hat, prep)
            else:
                out = self._call(solver, x0, d_hat, start, lam_x, lam_g, overrides)
            ok, why = self._judge(out, solver, overrides)
            if rti:
                n = 1
                if why == "exception":
                    # hpipm failed on the indefinite Hessian: the same step without the
                    # multipliers, whose Hessian is the cost's alone (convex)
                    out = self._call(solver, x0, d_hat, w0, None, None, overrides)
                    ok, why = self._judge(out, solver, overrides)
                    n = 2
                # further SQP steps from the last while its plan violates the constraints
                while (why == "violation" and n < cfg.real_time_iterations
                       and clock() - cpu0 <= budget):
                    out = self._call(solver, x0, d_hat, out["w"], out["lam_x"], out["lam_g"],
                                     overrides)
                    ok, why = self._judge(out, solver, overrides)
                    n += 1
                # the last iterate just above the threshold: applied, as a rescue by the
                # converged solver costs 20-50 iterations; not twice in a row, where the SQP
                # stalls on its own drifted guess and the rescue resets it
                if (why == "violation" and out["max_violation"] <= cfg.rti_last_violation
                        and not self._inexact):
                    ok, why = True, "real_time_last"
                out["iterations"] = n
            spent = clock() - cpu0
            if cfg.deadline:
                info["solve_cpu_s"] = spent
            if spent > budget:
                info["budget_exceeded"] = True
                if ok and self._has_plan():     # late: the shifted plan is what runs now
                    ok, why = False, "time_budget_exceeded"
            info["attempts"].append({"solver": solver, "status": why,
                                     "iterations": out.get("iterations"),
                                     **({"start": COLD_GUESS} if fresh else {})})
            info.update(solver=solver, iterations=out.get("iterations"), cost=out["cost"],
                        max_violation=out["max_violation"], kkt_inf=out["kkt_inf"],
                        return_status=out.get("return_status"))
            return out, ok, why

        tried = [t for t in ms.solve_in_order(sequence, attempt) if t[3] is not None]
        if tried and tried[-1][2]:
            info["converged"] = tried[-1][3] == "solved"
            return tried[-1][1], tried[-1][3]
        reason = f"{tried[-1][0][0]}:{tried[-1][3]}" if tried else "no solver ran"
        if info["budget_exceeded"]:
            reason += (f" (the solvers took {info['solve_cpu_s']:.3g} s of CPU, past the "
                       f"time budget of {budget:g} s)")
        return None, reason

    def _check_guess(self, x0, d_hat, w0, finite: bool = True) -> str | None:
        """Why the solver must not start from the guess ``w0`` at the state ``x0``, or ``None``.

        A state beyond :data:`STATE_RANGE` (scaled units), or (``finite``) a cost or constraint
        that is not finite at the guess: fatrop started there iterates for minutes (measured,
        in memory: eta[0] = 1e12 m did not return in 60 s, 1e300 m in 100 s) and has no time
        limit.
        """
        ocp = self.ocp
        z0 = np.asarray(x0, float).reshape(NX) / ocp.x_scale
        if np.max(np.abs(z0)) > STATE_RANGE:
            i = int(np.argmax(np.abs(z0)))
            return (f"state_out_of_range (x0[{i}]={x0[i]:.3g} is beyond the OCP's range "
                    f"{STATE_RANGE:g} x {ocp.x_scale[i]:g}; the solver was not started)")
        if not finite:
            return None
        par = ocp.parameters(x0, self.eta_ref, d_hat)[0]
        if not (np.all(np.isfinite(np.asarray(ocp.f_fn(w0, par))))
                and np.all(np.isfinite(np.asarray(ocp.g_fn(w0, par))))):
            return ("nonfinite_guess (cost or constraints overflow at the initial guess; the "
                    "solver was not started)")
        return None

    def _judge(self, out, solver, overrides) -> tuple[bool, str]:
        cfg = self.config
        if "error" in out:
            return False, "exception"
        finite = all(np.all(np.isfinite(out[k])) for k in ("w", "u_plan", "max_violation"))
        if not finite:
            return False, "nonfinite"
        viol, kkt = out["max_violation"], out["kkt_inf"]
        rti = nmpc_rti.is_rti(cfg, solver, overrides)
        # the real-time mode's own threshold (NMPCConfig.rti_accept_violation)
        rti_ok = viol <= cfg.rti_accept_violation
        st = out.get("stats")
        if st:
            if st.get("success"):
                return True, "solved"
            if rti and rti_ok:
                return True, "real_time"
            if viol <= cfg.accept_violation and np.isfinite(kkt) and kkt <= cfg.max_kkt:
                return True, "acceptable"
            return False, str(st.get("return_status", "not_converged"))
        # no statistics (a generated solver): the Function's own indicators
        if rti:
            return rti_ok, ("real_time" if rti_ok else "violation")
        if viol <= cfg.accept_violation and np.isfinite(kkt) and kkt <= cfg.max_kkt:
            return True, "solved"
        return False, "violation" if viol > cfg.accept_violation else "not_stationary"

    def _accept(self, out) -> None:
        self._warm.store(out["w"], out["lam_x"], out["lam_g"])
        self._plan = out["u_plan"].T.copy()
        self._age = 0

    def _safe_command(self) -> np.ndarray:
        """Jets idling (thrust at the lower bound) at their present angles."""
        phi = self._x_last[9:12] if self._x_last is not None else np.zeros(3)
        return np.concatenate([self.ocp.u_lower[0:3], phi])

    def _has_plan(self) -> bool:
        """``True`` while the last accepted plan still covers the present interval."""
        return self._plan is not None and self._age < self.ocp.N

    def _fallback_command(self) -> np.ndarray:
        """The previous accepted plan shifted to now, or the idle command past its end."""
        if self._has_plan():
            return self._plan[self._age].copy()
        return self._safe_command()

    def _enforce_bounds(self, u) -> tuple[np.ndarray, bool]:
        """Finite and inside the bounds (thrust, and angle within 0.84 tau_phi of the jet)."""
        u = np.asarray(u, float).reshape(6).copy()
        safe = self._safe_command()
        bad = ~np.isfinite(u)
        u[bad] = safe[bad]
        J = np.clip(u[0:3], self.ocp.u_lower[0:3], self.ocp.u_upper[0:3])
        phi_now = safe[3:6]
        dmax = self.ocp.dphi_max
        phi = np.clip(u[3:6], phi_now - dmax, phi_now + dmax)
        v = np.concatenate([J, phi])
        tol = 1e-9 * np.maximum(1.0, np.abs(u))
        clipped = bool(np.any(bad) or np.any(np.abs(v - u) > tol))
        return v, clipped


def _no_clock() -> float:
    """The solvers' CPU clock without a deadline: not read (no budget acts on it)."""
    return 0.0
