"""The NMPC's optimal control problem, formulated once and exposed as one CasADi Function.

Formulation
-----------
Multiple shooting over N intervals of length h on the model's :attr:`model.Platform.smooth_ode`
(platform eqs. (2)-(8), jets as the plain linear lags of eq. (1), unwrapped angles): the limits
that the plant's jets impose by clipping are constraints here. One SX Function does one interval
(``rk4_steps`` explicit RK4 steps of its own, not the simulator's integrator) and the MX NLP calls
it once per interval: inlining every step in SX makes the generated C huge.

Variables, stage by stage (fatrop needs this order), in scaled units ``z = x / X_SCALE``,
``v = u / U_SCALE``::

    w = [z_0, v_0, z_1, v_1, ..., z_{N-1}, v_{N-1}, z_N]

``z_0`` is fixed to the measured/estimated state through equal bounds. Constraints, per interval
``k`` (a gap first, then the path constraints of that stage — fatrop's structure detection)::

    z_{k+1} - F(z_k, v_k; d) = 0                                  (12, shooting gap)
    -0.84 tau_phi <= phi_des,k - phi_k <= 0.84 tau_phi           (3, angle-rate bound)
    -tau_J Jdot_max <= J_des,k - J_k <= tau_J Jdot_max           (3, optional thrust rate)
    J_min <= J_des,k <= J_max (J_min <= J_des,k <= J_min for a jet out of service)   (bounds)

With the 1 s angle lag the rate of eq. (1) is ``(phi_des - phi)/tau_phi``, largest at the start of
the interval and decaying along it, so the first constraint keeps the predicted (and the plant's)
angle rate inside 0.84 rad/s on every interval; the jet then never reaches the plant's clip.

Cost
----
``sum_k h (|r_k|^2 + w_power sum_i D_P(J_des,k,i; J_s,i)/kW) + |r_N|^2`` with the weighted
residuals

* pose ``[x - x_r, y - y_r, 2 sin((psi - psi_r)/2)]``: the heading term ``4 sin^2(e/2)
  = 2 (1 - cos e)`` is wrap-safe (same value for psi and psi + 2 pi) and is e^2 for small e;
* velocities ``[u, v, r]``;
* thrust and angle changes ``(J_des,i - J_i)/1 kN`` and ``phi_des,i - phi_i``: the command
  against the jet's present state, i.e. the jet's rate (eq. 1). Unlike ``u_k - u_{k-1}`` these
  keep the cost stage-wise (one stage's variables per term), which fatrop's structure
  detection and a block-diagonal Hessian need;
* the jets' shaft power from the smooth view of the power curve that the metric E uses
  (:meth:`model.PowerCurve.smooth`, a cubic B-spline of the CSV: it evaluates inside SX,
  differentiates twice and generates C, so no closed-form fit is needed), taken above its
  tangent at the steady-state target ``J_s``: ``D_P(J; J_s) = P(J) - P(J_s) - P'(J_s)(J - J_s)``.
  In calm water ``J_s = J_min`` and this is the jets' power (less a constant and a 0.4 W/N
  slope); against a steady push it keeps the curvature of P but removes the first-order saving
  of letting a jet run below what holding station needs. With the plain power term the plan
  "holds now, saves later" (drifts towards the end of every horizon) and the closed loop
  settles 0.7 m up-stream against a 0.5 m/s current in Task B, whatever the terminal weights.

The energy term allocates thrust at least power. ``J_s`` (:func:`ocp.nmpc.target.build_target`,
in the same Function): the power-optimal jet forces holding the reference against the estimate.

Terminal cost: the stage pose and velocity weights times 20 (``NMPCConfig.terminal_*``): 20 s of
stage cost at the final state (half the horizon's weight again on the final pose and speed). The
horizon (40 x 1 s) is longer than a minimum-time approach of Task A (28 m with 60 kN on 659 t: 2
sqrt(28/0.09) = 35 s, plus the jets' 4 s to turn round), so the plan always contains the stop and
the terminal cost only has to keep the plan's end near rest. The closed loop is insensitive to it:
on Task A (calm, 600 s) terminal weights of 1, 20 and 100 times the stage weights gave PI = 6.08e4,
6.08e4 and 6.11e4 W m. No LQR cost-to-go: with idle jets the angles' authority (10 N against 20 kN)
makes that Riccati problem ill-posed.

Hessian
-------
Where a jet idles at ``J_min`` its angle has (almost) no effect; the exact Lagrangian Hessian
then has the block ``[[h_JJ, lam cos phi], [lam cos phi, ~0]]`` (the bilinear ``J sin phi`` of
eq. (8)) and is indefinite, and sqpmethod cannot cold-start (the QP solver stalls). Measured on
this OCP (``benchmarks/nmpc_inmemory.py``):

* exact Hessian, warm-started from the shifted solution (default): 1 iteration median, quadratic
  convergence; about 1 % of the steps (jets turning round during the approach) stall and are
  rescued by fatrop;
* ``hessian="gauss-newton"`` (``2 h J_r^T J_r`` of the least-squares terms plus the exact,
  non-negative curvature of the power term; stage-wise block diagonal and positive semidefinite):
  the QPs are convex, but the constraint curvature it drops is where the jets' angles get their
  curvature (``lam J sin phi``), and the residuals are large during the approach (20 m), so it
  converges slowly: 22 % of the steps needed the rescue. Kept as an option, not the default;
* a diagonal regularisation of the angles (tried: 0.01-1) or CasADi's ``convexify`` either only
  slowed the SQP down or failed inside CasADi 3.8.2.

So the structure-suited pair is sqpmethod with the exact Hessian for the warm steps and fatrop
(interior point with inertia correction; it cold-starts) for the first step and as the rescue.
With qrqp, 8 % of the sqp steps in the realistic sea need the rescue and its dense active-set QPs
have a long tail (p99 0.8 s), so the converged default is fatrop alone (p99 58 ms; numbers in
:class:`ocp.nmpc.config.NMPCConfig`); the real-time mode pairs sqpmethod on hpipm with it.

Scaling
-------
Thrusts in kN, body velocities in 0.1 m/s and 0.01 rad/s, positions in m, angles in rad: every
variable of a typical plan is O(0.1..30).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from model import ND, NU, NX, Platform, PowerCurve, disturbance_w
from model.integrators import rk4
from model.numeric import NumericFunction

from . import multiple_shooting as ms
from . import rti as nmpc_rti
from . import stagewise
from .config import NMPCConfig
from .target import NREF, build_target

X_SCALE = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.01, 1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
U_SCALE = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
NJ = 3          # steady-state thrust target of the jets [N]
NPW = 12        # weights: q_eta, terminal_eta, q_nu, terminal_nu (3 each)

# Names of the OCP Function's inputs and outputs (the contract with ocp.nmpc and codegen).
FUNCTION_INPUTS = ("x0", "eta_ref", "d_hat", "w0", "lam_x0", "lam_g0", "pose_weights")
FUNCTION_OUTPUTS = ("w", "lam_x", "lam_g", "u_plan", "x_plan", "cost", "max_violation",
                    "kkt_inf", "J_target")


class NMPCProblem(ms.StageLayout):
    """The OCP of the NMPC (see the module docstring) and its solvers.

    Parameters
    ----------
    platform : model.Platform
        The controller's (nominal) model.
    config : NMPCConfig
        Horizon, weights, bounds and solver settings.
    power_curve : model.PowerCurve, optional
        Thrust -> power table (default the shipped one).

    Attributes
    ----------
    F : casadi.Function
        ``(x, u, d) -> x_next``: one interval of the prediction model in physical units.
    stage : casadi.Function
        The same in scaled units ``(z, v, d) -> z_next`` (what the NLP calls).
    nlp : dict
        ``{"x", "p", "f", "g"}`` MX expressions of the NLP.
    nw, ng : int
        Numbers of variables and constraints.
    lbw, ubw, lbg, ubg : numpy.ndarray
        Bounds (``lbw``/``ubw`` of ``z_0`` are replaced by the state at each call).
    """

    def __init__(self, platform: Platform, config: NMPCConfig | None = None,
                 power_curve: PowerCurve | None = None):
        self.platform = platform
        self.params = platform.params
        self.config = cfg = config if config is not None else NMPCConfig()
        self.power_curve = power_curve if power_curve is not None else PowerCurve()
        self.N = N = cfg.horizon
        self.h = cfg.interval
        self.with_thrust_rate = bool(np.isfinite(cfg.thrust_rate_max))
        self.n_path = 3 + (3 if self.with_thrust_rate else 0)
        ms.StageLayout.__init__(self, N, X_SCALE, U_SCALE, self.n_path)
        self.np = NX + NREF + ND + NJ + NPW
        # Runtime inputs, not constants of the generated C: one compiled solver serves every
        # aggressiveness (which scales the pose and velocity weights, NMPCConfig.scaled).
        self.pose_weights = np.concatenate([cfg.q_eta, cfg.terminal_eta, cfg.q_nu,
                                            cfg.terminal_nu]).astype(float)
        self._sx, self._su = ca.DM(X_SCALE), ca.DM(U_SCALE)
        self._build_stage_functions()
        self._build_target()
        self._build_bounds()
        self._build_nlp()
        self._solvers: dict = {}
        self._functions: dict = {}

    # --- stage functions -------------------------------------------------------------------------
    def _build_stage_functions(self) -> None:
        cfg = self.config
        ode = self.platform.smooth_ode
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        d = ca.SX.sym("d", ND)
        xk = rk4(lambda xx: ode(xx, u, disturbance_w(xx, d)), x, self.h, cfg.rk4_steps)
        self.F = ca.Function("nmpc_rk4", [x, u, d], [xk], ["x", "u", "d"], ["x_next"])
        self._F_num = NumericFunction(self.F)

        z = ca.SX.sym("z", NX)
        v = ca.SX.sym("v", NU)
        xz = self._sx * z
        uv = self._su * v
        self.stage = ca.Function("nmpc_stage", [z, v, d], [self.F(xz, uv, d) / self._sx],
                                 ["z", "v", "d"], ["z_next"])

        ref = ca.SX.sym("eta_ref", NREF)
        pose = ca.vertcat(xz[0] - ref[0], xz[1] - ref[1], 2 * ca.sin((xz[2] - ref[2]) / 2))
        nu = xz[3:6]
        sq = lambda wts: ca.DM(np.sqrt(np.asarray(wts, float)))
        q_eta = ca.SX.sym("q_eta", 3)
        q_term = ca.SX.sym("terminal_eta", 3)
        q_nu = ca.SX.sym("q_nu", 3)
        q_term_nu = ca.SX.sym("terminal_nu", 3)
        r_stage = ca.vertcat(ca.sqrt(q_eta) * pose, ca.sqrt(q_nu) * nu,
                             sq(cfg.r_thrust) * (uv[0:3] - xz[6:9]) / 1e3,
                             sq(cfg.r_angle) * (uv[3:6] - xz[9:12]))
        r_term = ca.vertcat(ca.sqrt(q_term) * pose, ca.sqrt(q_term_nu) * nu)
        # Power above its tangent at the steady-state target J_s (a Bregman divergence of the
        # convex power curve): the same curvature as P, but no first-order saving for running
        # a jet below what holding station needs, so the optimum sits on the reference.
        P = self.power_curve.smooth()
        self.P = P
        Js = ca.SX.sym("J_s", NJ)
        excess = [P(uv[i]) - P(Js[i]) - ca.jacobian(P(Js[i]), Js[i]) * (uv[i] - Js[i])
                  for i in range(3)]
        power_kw = sum(excess) / 1e3
        l_stage = self.h * (ca.sumsqr(r_stage) + cfg.w_power * power_kw)
        self.stage_cost = ca.Function("nmpc_stage_cost", [z, v, ref, Js, q_eta, q_nu], [l_stage],
                                      ["z", "v", "eta_ref", "J_s", "q_eta", "q_nu"], ["l"])
        self.terminal_cost = ca.Function("nmpc_terminal_cost", [z, ref, q_term, q_term_nu],
                                         [ca.sumsqr(r_term)],
                                         ["z", "eta_ref", "terminal_eta", "terminal_nu"], ["l"])
        # Gauss-Newton blocks: 2 h J_r^T J_r + h w_power P''(J_des) (clipped at 0: convex part).
        zv = ca.vertcat(z, v)
        Jr = ca.jacobian(r_stage, zv)
        d2P = ca.vertcat(*[ca.fmax(ca.hessian(P(uv[i]), v[i])[0], 0) for i in range(3)]) / 1e3
        H_power = ca.diag(ca.vertcat(ca.DM.zeros(NX), d2P, ca.DM.zeros(3)))
        H_stage = 2 * self.h * ca.mtimes(Jr.T, Jr) + self.h * cfg.w_power * H_power
        self.gn_stage = ca.Function("nmpc_gn_stage", [z, v, ref, q_eta, q_nu], [H_stage])
        Jt = ca.jacobian(r_term, z)
        self.gn_terminal = ca.Function("nmpc_gn_terminal", [z, ref, q_term, q_term_nu],
                                       [2 * ca.mtimes(Jt.T, Jt)])

    def _build_target(self) -> None:
        """The steady-state target (:func:`ocp.nmpc.target.build_target`) with this OCP's power
        curve and jets."""
        self._target_solver, self.target, self.target_forces = build_target(
            self.platform, self.config.jets_available, self.P)
        self._target_num = NumericFunction(self.target)     # per step, without DM conversions

    def _build_bounds(self) -> None:
        cfg, p = self.config, self.params
        J_lo = np.full(3, p.J_min)
        J_hi = np.where(cfg.jets_available, p.J_max, p.J_min)
        self.u_lower = np.concatenate([J_lo, np.full(3, -np.inf)])
        self.u_upper = np.concatenate([J_hi, np.full(3, np.inf)])
        self.lbw, self.ubw = self.command_bounds(self.u_lower, self.u_upper)
        self.dphi_max = p.phi_rate_max * p.tau_phi
        path_hi = [self.dphi_max] * 3
        if self.with_thrust_rate:
            path_hi += [p.tau_J * cfg.thrust_rate_max / 1e3] * 3
        path_hi = np.array(path_hi)
        hi = np.concatenate([np.zeros(NX), path_hi])
        lo = np.concatenate([np.zeros(NX), -path_hi])
        self.lbg = np.tile(lo, self.N)
        self.ubg = np.tile(hi, self.N)

    def _build_nlp(self) -> None:
        N, w, par = self.N, ca.MX.sym("w", self.nw), ca.MX.sym("p", self.np)
        self.stage_functions = self._stage_view()
        f, g = stagewise.nlp(self, self.stage_functions, w, par)
        ref, _, _, (q_eta, q_term, q_nu, q_term_nu) = self._parameter_parts(par)
        Z, V = self.split(w)
        self.nlp = {"x": w, "p": par, "f": f, "g": g}
        self.g_fn = ca.Function("nmpc_g", [w, par], [g], ["w", "p"], ["g"])
        self.f_fn = ca.Function("nmpc_f", [w, par], [f], ["w", "p"], ["f"])
        # Gauss-Newton Hessian, block diagonal stage by stage.
        blocks = [self.gn_stage(Z[k], V[k], ref, q_eta, q_nu) for k in range(N)]
        blocks.append(self.gn_terminal(Z[N], ref, q_term, q_term_nu))
        self._gn_hessian = ca.diagcat(*blocks)
        self._w, self._p = w, par
        self.grad_lag_fn = ms.lagrangian_gradient("nmpc_grad_lag", w, par, f, g)
        self.post = self._build_post()
        self.post_rti = self._build_post(kkt=False)

    def _parameter_parts(self, p) -> tuple:
        """``(eta_ref, d, J_s, [q_eta, terminal_eta, q_nu, terminal_nu])`` of the NLP's
        parameter vector ``p`` (SX or MX; the layout of :meth:`parameters`)."""
        o = NX + NREF + ND
        return (p[NX:NX + NREF], p[NX + NREF:o], p[o:o + NJ],
                [p[self.np - NPW + 3 * i:self.np - NPW + 3 * i + 3] for i in range(4)])

    def _stage_view(self) -> stagewise.StageFunctions:
        """The OCP interval by interval (:class:`ocp.nmpc.stagewise.StageFunctions`)."""
        z, v, p = ca.SX.sym("z", NX), ca.SX.sym("v", NU), ca.SX.sym("p", self.np)
        ref, d, Js, q = self._parameter_parts(p)
        return stagewise.StageFunctions(
            ca.Function("nmpc_dynamics", [z, v, p], [self.stage(z, v, d)]),
            ca.Function("nmpc_path", [z, v, p], [ca.vertcat(v[3:6] - z[9:12], *(
                [v[0:3] - z[6:9]] if self.with_thrust_rate else []))]),
            ca.Function("nmpc_cost", [z, v, p], [self.stage_cost(z, v, ref, Js, q[0], q[2])]),
            ca.Function("nmpc_terminal", [z, p], [self.terminal_cost(z, ref, q[1], q[3])]))

    # --- solvers ---------------------------------------------------------------------------------
    @functools.cached_property
    def stage_derivatives(self) -> tuple[ca.Function, ca.Function]:
        """sqpmethod's ``(nlp_jac_fg, nlp_hess_l)`` taken stage by stage
        (:func:`ocp.nmpc.stagewise.derivatives`), built on first use: only sqpmethod takes them."""
        return stagewise.derivatives(self, self.stage_functions, "nmpc")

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
        pose_weights (12))``: the measured or estimated state [SI], the reference pose [m, m,
        rad], the disturbance wrench estimate in {I} [N, N, N m], the warm start (primal, and
        the bound and constraint multipliers; fatrop ignores the latter) in scaled units, and
        the weights ``q_eta``, ``terminal_eta``, ``q_nu`` then ``terminal_nu``
        (:attr:`pose_weights` holds the config's). These weights are inputs so that the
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
        S = self.nlpsol(solver, **overrides)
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
            sol = nmpc_rti.rti_solution(self, S, w0, par, lbw, ubw, lam_x0, lam_g0)
        else:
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

    def solver_specs(self) -> dict:
        """Solver name -> :meth:`solver_function` of every solver the NMPC of this config uses
        (:meth:`NMPCConfig.solver_plan`): what its factory generates to C."""
        return {s: self.solver_function(s, **ov) for s, ov in self.config.solver_plan().items()}

    # --- helpers ---------------------------------------------------------------------------------
    def rollout(self, x0, U, d=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Forward simulation of the prediction model under commands ``U`` (N, 6): (N+1, 12)."""
        X = [np.asarray(x0, float).reshape(NX)]
        for u in np.asarray(U, float):
            X.append(np.asarray(self.F(X[-1], u, d)).reshape(NX))
        return np.array(X)

    def initial_guess(self, x0) -> np.ndarray:
        """A cold start: the present state held over the horizon, jets idling at their angles."""
        x0 = np.asarray(x0, float).reshape(NX)
        xs = x0.copy()
        xs[3:6] = 0.0
        xs[6:9] = self.params.J_min
        X = np.tile(xs, (self.N + 1, 1))
        X[0] = x0
        U = np.tile(np.concatenate([np.full(3, self.params.J_min), x0[9:12]]), (self.N, 1))
        return self.pack(X, U)

    def shift_primal(self, w, x0, m: int = 1) -> np.ndarray:
        """Shift a solution by ``m`` intervals for the warm start; the tail repeats the last
        command and propagates the model; ``z_0`` is set to the new state ``x0``."""
        return self.shift_solution(w, x0, m, lambda x, u: self._F_num(x, u, np.zeros(ND)))
