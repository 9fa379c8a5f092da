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
``sum_k h (|r_k|^2 + w_power sum_i D_P(J_des,k,i; J_s,i)/kW + w_travel sum_i L_i A(phi_des,k,i -
phi_k,i)) + |r_N|^2``, ``A(e) = sqrt(e^2 + eps^2) - eps`` (``eps = travel_smoothing``), ``L_i =
J_s,i / (J_s,i + travel_load)``, with the weighted residuals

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

The travel term charges the jets' azimuth travel per radian, small slews as much as large
ones: the quadratic angle term alone lets the plan follow the waves with many small slews
(about three times the Laguerre MPC's travel in the sea). Each jet's share is weighted by its
steady-state load ``L_i``: in calm water (``J_s = J_min``) the jets turn almost freely. It is
stage-wise like the angle term;
a penalty on ``phi_des,k - phi_des,k-1`` would couple neighbouring stages. ``w_travel`` and
``eps`` are runtime inputs, as the pose weights are (one compiled solver for every value).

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

import casadi as ca
import numpy as np

from model import ND, NU, NX, Platform, PowerCurve, disturbance_w
from model.integrators import rk4
from model.numeric import NumericFunction

from . import multiple_shooting as ms
from . import stagewise
from .config import NMPCConfig
from .layout import NJ, NPW, U_SCALE, X_SCALE
from .solvers import ProblemSolvers
from .target import NREF, build_target


def travel_term(dphi, smoothing: float, load=1.0):
    """``sum_i load_i (sqrt(dphi_i^2 + eps^2) - eps)`` [rad]: the angle changes' absolute
    values, smoothed within ``eps = smoothing`` of zero (convex in ``dphi``, twice
    differentiable, 0 at 0), each weighted by its jet's ``load`` (1: unweighted)."""
    return ca.sum1(load * (ca.sqrt(dphi ** 2 + smoothing ** 2) - smoothing))


class NMPCProblem(ProblemSolvers, ms.StageLayout):
    """The OCP of the NMPC (see the module docstring); its solvers come from
    :class:`ocp.nmpc.solvers.ProblemSolvers`.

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
                                            cfg.terminal_nu, [cfg.w_travel, cfg.travel_smoothing]]
                                           ).astype(float)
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
        # Azimuth travel: a smoothed |phi_des - phi| (tau_phi times the angle rate), an L1
        # penalty that, unlike the quadratic r_angle, charges small slews as much per radian as
        # large ones, so the plan holds an angle rather than follow the waves. Each jet's share
        # is weighted by its steady-state load J_s / (J_s + travel_load): a loaded gear is what
        # wears, and in calm water (J_s = J_min) the jets turn freely, as without the term
        # (else it holds idle jets where they point, off the calm optimum). J_s is a parameter
        # of the OCP, so the term stays convex and its curvature exact.
        w_travel, eps = ca.SX.sym("w_travel"), ca.SX.sym("travel_smoothing")
        dphi = uv[3:6] - xz[9:12]
        load = Js / (Js + cfg.travel_load)
        self.travel = travel_term(dphi, eps, load)
        l_stage = self.h * (ca.sumsqr(r_stage) + cfg.w_power * power_kw + w_travel * self.travel)
        self.stage_cost = ca.Function(
            "nmpc_stage_cost", [z, v, ref, Js, q_eta, q_nu, w_travel, eps], [l_stage],
            ["z", "v", "eta_ref", "J_s", "q_eta", "q_nu", "w_travel", "travel_smoothing"], ["l"])
        self.terminal_cost = ca.Function("nmpc_terminal_cost", [z, ref, q_term, q_term_nu],
                                         [ca.sumsqr(r_term)],
                                         ["z", "eta_ref", "terminal_eta", "terminal_nu"], ["l"])
        # Gauss-Newton blocks: 2 h J_r^T J_r + h w_power P''(J_des) (clipped at 0: convex part).
        zv = ca.vertcat(z, v)
        Jr = ca.jacobian(r_stage, zv)
        d2P = ca.vertcat(*[ca.fmax(ca.hessian(P(uv[i]), v[i])[0], 0) for i in range(3)]) / 1e3
        H_power = ca.diag(ca.vertcat(ca.DM.zeros(NX), d2P, ca.DM.zeros(3)))
        H_travel = ca.hessian(self.travel, zv)[0]          # convex: its exact curvature
        H_stage = (2 * self.h * ca.mtimes(Jr.T, Jr) + self.h * cfg.w_power * H_power
                   + self.h * w_travel * H_travel)
        self.gn_stage = ca.Function("nmpc_gn_stage", [z, v, ref, Js, q_eta, q_nu, w_travel, eps],
                                    [H_stage])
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
        ref, _, Js, (q_eta, q_term, q_nu, q_term_nu, w_travel, eps) = self.parameter_parts(par)
        Z, V = self.split(w)
        self.nlp = {"x": w, "p": par, "f": f, "g": g}
        self.g_fn = ca.Function("nmpc_g", [w, par], [g], ["w", "p"], ["g"])
        self.f_fn = ca.Function("nmpc_f", [w, par], [f], ["w", "p"], ["f"])
        # Gauss-Newton Hessian, block diagonal stage by stage.
        blocks = [self.gn_stage(Z[k], V[k], ref, Js, q_eta, q_nu, w_travel, eps) for k in range(N)]
        blocks.append(self.gn_terminal(Z[N], ref, q_term, q_term_nu))
        self._gn_hessian = ca.diagcat(*blocks)
        self._w, self._p = w, par
        self.grad_lag_fn = ms.lagrangian_gradient("nmpc_grad_lag", w, par, f, g)
        self.post = self._build_post()
        self.post_rti = self._build_post(kkt=False)

    def parameter_parts(self, p) -> tuple:
        """``(eta_ref, d, J_s, [q_eta, terminal_eta, q_nu, terminal_nu, w_travel,
        travel_smoothing])`` of the NLP's parameter vector ``p`` (SX or MX; the layout of
        :meth:`parameters`)."""
        o = NX + NREF + ND
        pw = self.np - NPW
        return (p[NX:NX + NREF], p[NX + NREF:o], p[o:o + NJ],
                [p[pw + 3 * i:pw + 3 * i + 3] for i in range(4)] + [p[pw + 12], p[pw + 13]])

    def _stage_view(self) -> stagewise.StageFunctions:
        """The OCP interval by interval (:class:`ocp.nmpc.stagewise.StageFunctions`)."""
        z, v, p = ca.SX.sym("z", NX), ca.SX.sym("v", NU), ca.SX.sym("p", self.np)
        ref, d, Js, q = self.parameter_parts(p)
        return stagewise.StageFunctions(
            ca.Function("nmpc_dynamics", [z, v, p], [self.stage(z, v, d)]),
            ca.Function("nmpc_path", [z, v, p], [ca.vertcat(v[3:6] - z[9:12], *(
                [v[0:3] - z[6:9]] if self.with_thrust_rate else []))]),
            ca.Function("nmpc_cost", [z, v, p],
                        [self.stage_cost(z, v, ref, Js, q[0], q[2], q[4], q[5])]),
            ca.Function("nmpc_terminal", [z, p], [self.terminal_cost(z, ref, q[1], q[3])]))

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
        command and propagates the model; ``z_0`` is set to the new state ``x0`` (``None``:
        the solution's own prediction of it, the real-time step's linearisation point)."""
        return self.shift_solution(w, x0, m, lambda x, u: self._F_num(x, u, np.zeros(ND)))
