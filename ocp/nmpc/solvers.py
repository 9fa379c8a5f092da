"""The NMPC problem's solvers, apart from its description (as acados keeps ``AcadosOcpSolver``
apart from ``AcadosOcp``): the nlpsol plugins and their options, the one CasADi Function per
solver that the controller calls and the factory generates to C (guess, bounds, solve, status
indicators and the steady-state target in one call), and a convenience solve.

:class:`ProblemSolvers` is a mixin of :class:`ocp.nmpc.problem.NMPCProblem`: it reads the
description's attributes (``config``, ``nlp``, bounds, ``stage_functions``, the target) and
adds no state of its own but cached Functions.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from model import ND, NX

from . import multiple_shooting as ms
from . import rti as nmpc_rti
from . import sensitivity as nmpc_sensitivity
from . import stagewise
from .layout import FUNCTION_INPUTS, FUNCTION_OUTPUTS, JET_VARIABLES, NJ, NPW
from .observer import DisturbanceEKF
from .target import NREF


class ProblemSolvers:
    """The solvers of an :class:`ocp.nmpc.problem.NMPCProblem` (see the module docstring)."""

    @functools.cached_property
    def stage_derivatives(self) -> tuple[ca.Function, ca.Function]:
        """sqpmethod's ``(nlp_jac_fg, nlp_hess_l)`` taken stage by stage
        (:func:`ocp.nmpc.stagewise.derivatives`), built on first use."""
        return stagewise.derivatives(self, self.stage_functions, "nmpc")

    @functools.cached_property
    def fatrop_derivatives(self) -> dict:
        """fatrop's ``nlp_jac_g`` and ``nlp_hess_l`` taken stage by stage
        (:func:`ocp.nmpc.stagewise.fatrop_functions` of :attr:`stage_derivatives` and
        :attr:`exact_linearisation`; always the exact Hessian, as fatrop's own), built on first
        use."""
        return stagewise.fatrop_functions(self.stage_derivatives[0], self.exact_linearisation)

    @functools.cached_property
    def exact_linearisation(self) -> ca.Function:
        """The NLP's linearisation with the exact Hessian, from one stage call per interval
        (:func:`ocp.nmpc.stagewise.linearisation`), built on first use."""
        return stagewise.linearisation(self, self.stage_functions, "nmpc")

    @functools.cached_property
    def rti_linearisation(self) -> ca.Function:
        """The real-time step's linearisation ``(x, p, lam_f, lam_g) -> (f, grad_f_x, g,
        jac_g_x, hess_gamma_x_x)``, built on first use: with the exact Hessian
        :attr:`exact_linearisation`, or with ``rti_hessian="jets"`` the same with the
        dynamics' curvature in :data:`ocp.nmpc.layout.JET_VARIABLES` alone (the gradient and
        the constraints are exact, so the SQP's fixed points stay); with
        ``hessian="gauss-newton"`` the sqpmethod's own ``nlp_jac_fg`` and its Hessian
        approximation."""
        if self.config.hessian == "exact" and self.config.rti_hessian == "jets":
            return stagewise.linearisation(self, self.stage_functions, "nmpc_jets",
                                           curvature=JET_VARIABLES)
        if self.config.hessian == "exact":
            return self.exact_linearisation
        S = self.nlpsol("sqp")
        x, p = ca.MX.sym("x", self.nw), ca.MX.sym("p", self.np)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        jo = S.get_function("nlp_jac_fg")(x=x, p=p)
        H = S.get_function("nlp_hess_l")(x=x, p=p, lam_f=lam_f, lam_g=lam_g)["hess_gamma_x_x"]
        return ca.Function("nmpc_nlp_lin_gn", [x, p, lam_f, lam_g],
                           [jo["f"], jo["grad_f_x"], jo["g"], jo["jac_g_x"], H],
                           ["x", "p", "lam_f", "lam_g"],
                           ["f", "grad_f_x", "g", "jac_g_x", "hess_gamma_x_x"])

    def solver_options(self, solver: str | None = None, **overrides) -> tuple[str, dict]:
        """The nlpsol plugin and options for ``solver`` (``"sqp"``, ``"fatrop"``, ``"ipopt"``).

        ``overrides`` replace config fields for this solver only (``max_iter``, ``tol``,
        ``real_time_iterations``, ``hessian``, ``verbose``); ``cpu_time`` [s] sets ipopt's
        ``max_cpu_time`` (fatrop and sqpmethod have no time option in CasADi 3.8.2).
        """
        cfg = self.config
        solver = solver or cfg.solver
        max_iter = overrides.get("max_iter", cfg.warm_max_iter)
        tol = overrides.get("tol", cfg.tol)
        rti = overrides.get("real_time_iterations", cfg.real_time_iterations)
        verbose = overrides.get("verbose", cfg.verbose)
        cpu_time = overrides.get("cpu_time")      # in-memory ipopt only: its own time limit
        if solver == "sqp":
            hpipm = (self.hpipm_options(cfg.hpipm_mode, nmpc_rti.HPIPM_MAX_ITER)
                     if nmpc_rti.qp_plugin(cfg) == "hpipm" else None)
            return "sqpmethod", ms.sqpmethod_options(
                int(rti) if rti else int(max_iter), tol, rti=bool(rti), verbose=verbose,
                qp_max_iter=100, min_step_size=1e-14, hpipm=hpipm)
        if solver == "fatrop":
            return "fatrop", ms.fatrop_options(self.equality, max_iter, tol, 1.0,
                                               verbose=verbose, debug=False)
        if solver == "ipopt":
            return "ipopt", ms.ipopt_options(verbose=verbose, max_iter=int(max_iter), tol=tol,
                                             acceptable_tol=1e-6, acceptable_iter=5,
                                             **({} if cpu_time is None else
                                                {"max_cpu_time": float(cpu_time)}))
        raise ValueError(f"solver={solver!r} is not known; choose one of sqp, fatrop, ipopt")

    def nlpsol(self, solver: str | None = None, **overrides) -> ca.Function:
        """The CasADi nlpsol of this OCP (cached per solver and overrides)."""
        solver = solver or self.config.solver
        key = (solver, tuple(sorted(overrides.items())))
        if key not in self._solvers:
            plugin, opts = self.solver_options(solver, **overrides)
            hessian = overrides.get("hessian", self.config.hessian)
            if solver == "sqp":         # its derivatives stage by stage (ocp.nmpc.stagewise)
                jac_fg, hess_l = self.stage_derivatives
                opts = dict(opts, jac_fg=jac_fg, hess_lag=hess_l)
            if solver == "fatrop":      # the same, through the Function cache it reads
                opts = dict(opts, cache=self.fatrop_derivatives)
            if hessian == "gauss-newton" and solver != "fatrop":     # fatrop: always exact
                opts = dict(opts, hess_lag=stagewise.hess_lag_approximation(
                    plugin, self.nlp, self._gn_hessian))
            self._solvers[key] = ca.nlpsol(f"nmpc_{solver}", plugin, self.nlp, opts)
        return self._solvers[key]

    def _build_post(self, kkt: bool = True) -> ca.Function:
        """``(x0, eta_ref, d_hat, J_s, pose_weights, w, lam_x, lam_g) -> (u_plan, x_plan,
        max_violation, kkt_inf)``; ``kkt=False``: NaN for ``kkt_inf`` (a real-time step is
        judged by its violation alone; the gradient is an adjoint sweep of the dynamics)."""
        x0 = ca.MX.sym("x0", NX)
        eta_ref = ca.MX.sym("eta_ref", NREF)
        d_hat = ca.MX.sym("d_hat", ND)
        J_s = ca.MX.sym("J_s", NJ)
        pw = ca.MX.sym("pose_weights", NPW)
        w = ca.MX.sym("w", self.nw)
        lam_x = ca.MX.sym("lam_x", self.nw)
        lam_g = ca.MX.sym("lam_g", self.ng)
        par = ca.vertcat(x0, eta_ref, d_hat, J_s, pw)
        lbw, ubw = self._bounds_mx(x0)
        viol = ms.max_violation_mx(w, lbw, ubw, self.g_fn(w, par), self.lbg, self.ubg)
        kkt = ca.norm_inf(self.grad_lag_fn(w, par, lam_g) + lam_x) if kkt else ca.DM(np.nan)
        Z, V = self.split(w)
        Zs, Vs = ca.horzcat(*Z), ca.horzcat(*V)
        u_plan = ca.repmat(self._su, 1, self.N) * Vs
        x_plan = ca.repmat(self._sx, 1, self.N + 1) * Zs
        return ca.Function("nmpc_post", [x0, eta_ref, d_hat, J_s, pw, w, lam_x, lam_g],
                           [u_plan, x_plan, viol, kkt],
                           ["x0", "eta_ref", "d_hat", "J_s", "pose_weights", "w", "lam_x",
                            "lam_g"],
                           ["u_plan", "x_plan", "max_violation", "kkt_inf"])

    def _bounds_mx(self, x0):
        return self.fix_initial_mx(self.lbw, self.ubw, x0)

    def bounds(self, x0) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds (scaled) with ``z_0`` fixed to the state ``x0``."""
        return self.fix_initial(self.lbw, self.ubw, x0)

    def function(self, solver: str | None = None, **overrides) -> ca.Function:
        """The OCP as one CasADi Function — exactly what the codegen issue generates to C.

        Inputs ``(x0 (12), eta_ref (3), d_hat (3), w0 (nw), lam_x0 (nw), lam_g0 (ng),
        pose_weights (14))``: the measured or estimated state [SI], the reference pose [m, m,
        rad], the disturbance wrench estimate in {I} [N, N, N m], the warm start (primal, and
        the bound and constraint multipliers; fatrop ignores the latter) in scaled units, and
        the weights ``q_eta``, ``terminal_eta``, ``q_nu``, ``terminal_nu``, ``w_travel`` then
        ``travel_smoothing`` (:attr:`pose_weights` holds the config's). These weights are inputs so that the
        generated C does not depend on them: every ``aggressiveness`` (which scales them and
        the EKF, :meth:`ocp.nmpc.config.NMPCConfig.scaled`) reuses one compiled solver.

        Outputs ``(w, lam_x, lam_g, u_plan (6 x N), x_plan (12 x N+1), cost, max_violation,
        kkt_inf)``: the solution and its multipliers (scaled, for the next warm start), the plan
        in physical units, the cost, and two status indicators computed inside the Function so
        that a generated solver without ``stats()`` still reports: the largest violation of any
        bound or constraint, and the inf-norm of the gradient of the Lagrangian (scaled units).

        It is the nlpsol composed with :attr:`post`; :meth:`solve` evaluates the same two pieces
        in memory (to also read the solver's statistics).
        """
        solver = solver or self.config.solver
        key = (solver, tuple(sorted(overrides.items())))
        if key in self._functions:
            return self._functions[key]
        x0 = ca.MX.sym("x0", NX)
        eta_ref = ca.MX.sym("eta_ref", NREF)
        d_hat = ca.MX.sym("d_hat", ND)
        w0 = ca.MX.sym("w0", self.nw)
        lam_x0 = ca.MX.sym("lam_x0", self.nw)
        lam_g0 = ca.MX.sym("lam_g0", self.ng)
        pw = ca.MX.sym("pose_weights", NPW)
        J_s = self.target(eta_ref, d_hat)
        par = ca.vertcat(x0, eta_ref, d_hat, J_s, pw)
        lbw, ubw = self._bounds_mx(x0)
        rti = nmpc_rti.is_rti(self.config, solver, overrides)
        if rti:
            sol = nmpc_rti.rti_solution(self, w0, par, lbw, ubw, lam_x0, lam_g0)
        else:   # the real-time step is its own QP: no nlpsol to build for it
            S = self.nlpsol(solver, **overrides)
            sol = S(x0=w0, p=par, lbx=lbw, ubx=ubw, lbg=ca.DM(self.lbg), ubg=ca.DM(self.ubg),
                    lam_x0=lam_x0, lam_g0=lam_g0)
        post = self.post_rti if rti else self.post
        u_plan, x_plan, viol, kkt = post(x0, eta_ref, d_hat, J_s, pw, sol["x"], sol["lam_x"],
                                         sol["lam_g"])
        fn = ca.Function(f"nmpc_ocp_{solver}", [x0, eta_ref, d_hat, w0, lam_x0, lam_g0, pw],
                         [sol["x"], sol["lam_x"], sol["lam_g"], u_plan, x_plan, sol["f"], viol,
                          kkt, J_s],
                         list(FUNCTION_INPUTS), list(FUNCTION_OUTPUTS))
        self._functions[key] = fn
        return fn

    def solve(self, solver: str | None, x0, eta_ref, d_hat, w0, lam_x0=None, lam_g0=None,
              pose_weights=None, **overrides) -> dict:
        """Solve in memory: the outputs of :meth:`function` (NumPy) plus the solver's ``stats``
        (``pose_weights`` default :attr:`pose_weights`; the one-Jacobian real-time iteration,
        which has no statistics, is :meth:`function` evaluated in memory, ``stats=None``)."""
        if nmpc_rti.is_rti(self.config, solver or self.config.solver, overrides):
            return nmpc_rti.evaluate(self, self.function(solver, **overrides), x0, eta_ref, d_hat,
                                     w0, lam_x0, lam_g0, pose_weights)
        S = self.nlpsol(solver, **overrides)
        x0 = np.asarray(x0, float).reshape(NX)
        lam_x0 = np.zeros(self.nw) if lam_x0 is None else lam_x0
        lam_g0 = np.zeros(self.ng) if lam_g0 is None else lam_g0
        par, J_s, pw = self.parameters(x0, eta_ref, d_hat, pose_weights)
        lbw, ubw = self.bounds(x0)
        sol = S(x0=w0, p=par, lbx=lbw, ubx=ubw, lbg=self.lbg, ubg=self.ubg, lam_x0=lam_x0,
                lam_g0=lam_g0)
        post = self.post(x0, eta_ref, d_hat, J_s, pw, sol["x"], sol["lam_x"], sol["lam_g"])
        out = {"w": sol["x"], "lam_x": sol["lam_x"], "lam_g": sol["lam_g"], "u_plan": post[0],
               "x_plan": post[1], "cost": sol["f"], "max_violation": post[2], "kkt_inf": post[3],
               "J_target": J_s}
        out = {k: np.asarray(v, float) for k, v in out.items()}
        for k in ("cost", "max_violation", "kkt_inf"):
            out[k] = float(out[k].reshape(-1)[0])
        out["stats"] = S.stats()
        return out

    def parameters(self, x0, eta_ref, d_hat, pose_weights=None) -> tuple:
        """The NLP's parameter vector, the steady-state target ``J_s`` and the pose weights."""
        J_s = np.asarray(self._target_num(eta_ref, d_hat), float).reshape(NJ)
        pw = self.pose_weights if pose_weights is None else np.asarray(pose_weights, float)
        par = np.concatenate([np.asarray(x0, float).reshape(NX), np.asarray(eta_ref, float),
                              np.asarray(d_hat, float), J_s, pw.reshape(NPW)])
        return par, J_s, pw

    def solver_function(self, solver: str | None = None, **overrides) -> tuple[ca.Function, dict]:
        """What the codegen integration builds: ``(function, solver_options)``.

        ``function`` is :meth:`function` (the nlpsol wrapped with the status outputs);
        ``solver_options`` names the nlpsol plugin and its options (without the Hessian
        Function, which is part of the Function itself), for the cache key and the link step
        (fatrop links against ``libfatrop``/``libblasfeo``; sqpmethod+qrqp is self-contained).
        """
        solver = solver or self.config.solver
        plugin, opts = self.solver_options(solver, **overrides)
        meta = {"plugin": plugin, "options": opts,
                "hessian": overrides.get("hessian", self.config.hessian),
                "horizon": self.N, "interval_s": self.h}
        return self.function(solver, **overrides), meta

    def rti_split_functions(self) -> dict:
        """The real-time step's two phases (``mode="rti"``), built on first use:
        ``{"rti_prepare": prepare_function, "rti_feedback": feedback_function}``
        (:func:`ocp.nmpc.rti.prepare_function`, :func:`ocp.nmpc.rti.feedback_function`), and
        with ``rti_feedback="predictor"`` the QP's sensitivity gain ``"rti_gain"``
        (:func:`ocp.nmpc.sensitivity.gain_function`)."""
        if "rti_split" not in self._functions:
            fns = {"rti_prepare": nmpc_rti.prepare_function(self),
                   "rti_feedback": nmpc_rti.feedback_function(self)}
            if self.config.rti_feedback == "predictor":
                fns["rti_gain"] = nmpc_sensitivity.gain_function(self)
            self._functions["rti_split"] = fns
        return self._functions["rti_split"]

    def observer_functions(self) -> dict:
        """The EKF's two updates of this config (``observer="ekf"``), built on first use:
        ``{"ekf_predict", "ekf_update"}`` -> Function (:class:`ocp.nmpc.observer.DisturbanceEKF`
        on the OCP's platform over one control period); empty without the EKF. The NMPC's EKF
        runs these Functions, or their generated C."""
        if "observer" not in self._functions:
            self._functions["observer"] = (
                DisturbanceEKF(self.platform, self.config.control_dt, self.config).functions()
                if self.config.observer == "ekf" else {})
        return self._functions["observer"]

    def solver_specs(self) -> dict:
        """Solver name -> :meth:`solver_function` of every solver the NMPC of this config uses
        (:meth:`NMPCConfig.solver_plan`), in ``mode="rti"`` the real-time step's two phases
        (:meth:`rti_split_functions`), and with the EKF its two updates
        (:meth:`observer_functions`; why generated: in CasADi's virtual machine they take
        0.07 and 0.08 ms per call, generated C about a sixth): what its factory generates to C."""
        specs = {s: self.solver_function(s, **ov)
                 for s, ov in self.config.solver_plan().items()}
        if self.config.mode == "rti":
            meta = {"plugin": nmpc_rti.qp_plugin(self.config), "horizon": self.N,
                    "interval_s": self.h}
            for name, fn in self.rti_split_functions().items():
                specs[name] = (fn, dict(meta, phase=name))
        for name, fn in self.observer_functions().items():
            specs[name] = (fn, {"observer": self.config.observer})
        return specs
