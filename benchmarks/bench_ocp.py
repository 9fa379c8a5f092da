"""The fixed benchmark OCP, its solvers, and its closed loop.

Kept apart from the project's NMPC on purpose: the benchmark must stay the same problem over time
so that its figures stay comparable, whereas the NMPC's cost (power curve, wrap-safe heading,
command-change terms, a steady-state target solved inside its Function) is tuned as the project
evolves. :class:`ocp.nmpc.problem.NMPCProblem` cannot express this cost as a configuration: it has no
quadratic thrust term ``(J_des/1e4)^2`` (its thrust terms are the power curve and the change
``J_des - J``), its heading term is ``4 sin^2(e/2)`` instead of ``psi^2``, and its Function always
contains the target sub-solver. So the problem is written here, compactly, from the model's
:attr:`model.Platform.smooth_ode` (no physics of its own): only its dynamics and cost. The
multiple-shooting machinery (stage-wise layout, bounds, status indicators, solver options,
warm-start shift, the solve sequence) is the NMPC's own, :mod:`ocp.nmpc.multiple_shooting`.

Problem
-------
N = 40 intervals of h = 1 s, one RK4 step each, multiple shooting; thrusts (the jets' states
and commands) in kN inside the solver, everything else SI. Variables stage by stage (fatrop's
order) ``w = [z_0, v_0, ..., z_{N-1}, v_{N-1}, z_N]``, ``z_0`` fixed to the measured state by
equal bounds. Per interval a gap ``z_{k+1} - F(z_k, v_k) = 0`` then the angle-rate bound
``|phi_des,k - phi_k| <= 0.84 rad/s * tau_phi``; ``10 N <= J_des <= 20 kN`` as variable bounds.

Stage cost ``1e-1 (x^2 + y^2) + 1e2 psi^2 + 1e2 (u^2 + v^2) + 1e5 r^2 + sum_i (J_des,i/1e4)^2
+ 1e-2 sum_i (phi_des,i - phi_i)^2`` (J in N), terminal cost ``10 x`` the state terms. Start
``x = y = -20 m, psi = -20 deg, nu = 0, J = 1000 N, phi = 0``, calm water; the target is the
origin.

Hessian: every cost term is the square of a linear function of ``w``, so the objective's Hessian
is constant, yet a Gauss-Newton SQP (that constant Hessian, no constraint curvature) does not
converge here (checked: 20 iterations, violation 0.1, from a converged shifted guess where the
exact-Hessian SQP needs 3): the curvature of the bilinear jet forces ``J sin phi`` times the
dynamics' multipliers dominates the tiny command weights (1e-2 per kN^2 and per rad^2). Every
SQP variant therefore uses the exact Lagrangian Hessian.

A real-time variant keeps the dynamics' curvature in the jets' variables alone
(:data:`JET_CURVATURE`, ``hessian="jets"``; :func:`ocp.nmpc.stagewise.linearisation`): the
bilinear forces' curvature is there, and the platform's own (the rotation ``R(psi) nu``, the
drag) is small against the state weights. On the 150-step closed loop it gives the exact
variant's trajectory to 1e-3 m with zero fallbacks, for a cheaper linearisation.

Derivatives: every sqpmethod variant (converged and real-time) takes the Jacobian and the
Lagrangian Hessian stage by stage (:mod:`ocp.nmpc.stagewise`, given as its ``jac_fg`` and
``hess_lag``); IPOPT and fatrop differentiate the NLP graph as a whole, as CasADi does for a user
who passes the NLP alone (neither plugin takes both Functions as options in CasADi 3.8.2).
"""

from __future__ import annotations

import functools
import math
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE)]     # this checkout's code, not an installed one

from model import NU, NW, NX, Platform  # noqa: E402
from model.numeric import NumericFunction  # noqa: E402
from ocp.nmpc import multiple_shooting as ms  # noqa: E402
from ocp.nmpc import stagewise  # noqa: E402
from ocp.nmpc.layout import JET_VARIABLES  # noqa: E402
from sim.plant import Plant  # noqa: E402

N_DEFAULT = 40
H = 1.0
X_SCALE = np.array([1.0] * 6 + [1e3] * 3 + [1.0] * 3)      # thrust in kN inside the solver
U_SCALE = np.array([1e3] * 3 + [1.0] * 3)
Q_STATE = np.array([1e-1, 1e-1, 1e2, 1e2, 1e2, 1e5])        # x, y, psi, u, v, r
R_THRUST = 1.0 / 1e4**2                                        # (J_des / 1e4)^2, J in N
R_ANGLE = 1e-2
#: The stage variables whose dynamics' curvature ``hessian="jets"`` keeps: the jets' thrusts
#: and angles, as states (``z[6:12]``) and as commands (``v``), as the project NMPC's
#: ``rti_hessian="jets"`` does.
JET_CURVATURE = JET_VARIABLES
#: Hessians of the real-time variants (:meth:`BenchOCP.rti_function`).
RTI_HESSIANS = ("exact", "jets")
TERMINAL_FACTOR = 10.0
START_ETA = (-20.0, -20.0, math.radians(-20.0))
START_J = 1000.0
FN_INPUTS = ("x0", "w0", "lam_x0", "lam_g0")
FN_OUTPUTS = ("w", "lam_x", "lam_g", "cost", "max_violation", "kkt_inf")
QRQP_OPTIONS = ms.QRQP_OPTIONS


def start_state(platform: Platform) -> np.ndarray:
    """The benchmark's initial plant state (12)."""
    return np.asarray(platform.initial_state(START_ETA, (0.0, 0.0, 0.0), J=[START_J] * 3,
                                             phi=(0.0, 0.0, 0.0)), float).reshape(NX)


class BenchOCP(ms.StageLayout):
    """The benchmark OCP (module docstring) and its CasADi solvers.

    Parameters
    ----------
    platform : model.Platform
    N : int
        Number of 1 s intervals (40 for the benchmark; smaller only for quick checks).
    """

    def __init__(self, platform: Platform, N: int = N_DEFAULT):
        self.platform = platform
        p = platform.params
        ms.StageLayout.__init__(self, N, X_SCALE, U_SCALE, 3)
        self.dphi_max = p.phi_rate_max * p.tau_phi
        self.J_min, self.J_max = p.J_min, p.J_max
        self._build()

    # --- problem -----------------------------------------------------------------------------
    def _build(self) -> None:
        N = self.N
        ode = self.platform.smooth_ode
        z = ca.SX.sym("z", NX)
        v = ca.SX.sym("v", NU)
        x, u = ca.DM(X_SCALE) * z, ca.DM(U_SCALE) * v
        f = lambda xx: ode(xx, u, ca.DM.zeros(NW))
        k1 = f(x)
        k2 = f(x + H / 2 * k1)
        k3 = f(x + H / 2 * k2)
        k4 = f(x + H * k3)
        x_next = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.F = ca.Function("bench_rk4", [z, v], [x_next / ca.DM(X_SCALE)], ["z", "v"], ["z1"])
        state_terms = ca.dot(ca.DM(Q_STATE), x[0:6] ** 2)
        l_stage = (state_terms + R_THRUST * ca.sumsqr(u[0:3])
                   + R_ANGLE * ca.sumsqr(u[3:6] - x[9:12]))
        self.L = ca.Function("bench_l", [z, v], [l_stage], ["z", "v"], ["l"])
        self.LN = ca.Function("bench_lN", [z], [TERMINAL_FACTOR * state_terms], ["z"], ["l"])

        p = ca.SX.sym("p", 0)
        self.stage_functions = stagewise.StageFunctions(
            ca.Function("bench_dynamics", [z, v, p], [self.F(z, v)]),
            ca.Function("bench_path", [z, v, p], [v[3:6] - z[9:12]]),
            ca.Function("bench_cost", [z, v, p], [self.L(z, v)]),
            ca.Function("bench_terminal", [z, p], [self.LN(z)]))
        w = ca.MX.sym("w", self.nw)
        J, g = stagewise.nlp(self, self.stage_functions, w, ca.MX(0, 1))
        self.nlp = {"x": w, "f": J, "g": g}
        self.jac_fg, self.hess_l = stagewise.derivatives(self, self.stage_functions, "bench")
        self.linearisation = stagewise.linearisation(self, self.stage_functions, "bench")
        self.lbg = np.tile(np.r_[np.zeros(NX), -self.dphi_max * np.ones(3)], N)
        self.ubg = np.tile(np.r_[np.zeros(NX), self.dphi_max * np.ones(3)], N)
        self.lbw, self.ubw = self.command_bounds(
            np.r_[[self.J_min] * 3, [-np.inf] * 3], np.r_[[self.J_max] * 3, [np.inf] * 3])
        self._H = None
        self._solvers: dict = {}
        self._post = None
        self._w = w
        self.g_fn = ca.Function("bench_g", [w], [self.nlp["g"]])

    @functools.cached_property
    def jets_linearisation(self) -> ca.Function:
        """:attr:`linearisation` with the dynamics' curvature in :data:`JET_CURVATURE` alone
        (``hessian="jets"``), built on first use."""
        return stagewise.linearisation(self, self.stage_functions, "bench_jets",
                                       curvature=JET_CURVATURE)

    def hess_cost(self) -> ca.DM:
        """The constant Hessian of the objective (sparse DM)."""
        if self._H is None:
            Hf = ca.Function("bench_hess_f", [self._w], [ca.hessian(self.nlp["f"], self._w)[0]])
            self._H = ca.sparsify(Hf(np.zeros(self.nw)))
        return self._H

    def bounds(self, x0) -> tuple[np.ndarray, np.ndarray]:
        return self.fix_initial(self.lbw, self.ubw, x0)

    def violation(self, w, x0) -> float:
        """Largest violation of any bound or constraint of ``w`` (scaled units: kN, rad, m)."""
        w = np.asarray(w, float).reshape(-1)
        lbw, ubw = self.bounds(x0)
        g = np.asarray(self.g_fn(w)).reshape(-1)
        return float(max(0.0, np.max(lbw - w), np.max(w - ubw), np.max(self.lbg - g),
                         np.max(g - self.ubg)))

    # --- warm start --------------------------------------------------------------------------
    def initial_guess(self, x0) -> np.ndarray:
        """The state held over the horizon, the jets at their present thrust and angle."""
        x0 = np.asarray(x0, float).reshape(NX)
        X = np.tile(x0, (self.N + 1, 1))
        U = np.tile(np.r_[x0[6:9], x0[9:12]], (self.N, 1))
        return self.pack(X, U)

    def shift(self, w, x0) -> np.ndarray:
        """Shift by one interval; the tail repeats the last command through the model."""
        return self.shift_solution(w, x0, 1, self.F, scaled=True)

    # --- solvers -----------------------------------------------------------------------------
    def nlpsol(self, kind: str, **kw) -> ca.Function:
        """The nlpsol of this OCP for ``kind``.

        ``"ipopt"``: IPOPT with its defaults (exact Hessian, MUMPS, tol 1e-8), quiet — what a
        typical do-mpc user runs. ``"fatrop"``: structure-exploiting interior point, exact
        Hessian. ``"sqp"``: sqpmethod + qrqp, Gauss-Newton (= objective) Hessian; ``max_iter``
        (default 50) and ``rti=True`` (full steps, no line search) as keywords.
        """
        key = (kind, tuple(sorted(kw.items())))
        if key not in self._solvers:
            self._solvers[key] = self._nlpsol(kind, **kw)
        return self._solvers[key]

    def _nlpsol(self, kind: str, **kw) -> ca.Function:
        if kind == "ipopt":
            return ca.nlpsol("bench_ipopt", "ipopt", self.nlp, ms.ipopt_options(None))
        if kind == "fatrop":
            opts = ms.fatrop_options(self.equality, kw.get("max_iter", 200), kw.get("tol", 1e-8),
                                     kw.get("mu_init", 1e-1))
            return ca.nlpsol(kw.get("name", "bench_fatrop"), "fatrop", self.nlp, opts)
        if kind == "sqp":
            rti, hp = kw.get("rti", False), kw.get("qp", "qrqp") == "hpipm"
            opts = ms.sqpmethod_options(1 if rti else kw.get("max_iter", 50), kw.get("tol", 1e-8),
                                        rti=rti, hpipm=self.qp_options(kw) if hp else None)
            opts.update(jac_fg=self.jac_fg, hess_lag=self.hess_l)     # stage by stage
            if kw.get("gauss_newton", False):     # the objective's constant Hessian alone
                opts["hess_lag"] = stagewise.hess_lag_approximation(
                    "sqpmethod", self.nlp, ca.DM(self.hess_cost()))
            name = ("bench_sqp_rti" if rti else "bench_sqp") + ("_hpipm" if hp else "")
            return ca.nlpsol(kw.get("name", name), "sqpmethod", self.nlp, opts)
        raise ValueError(f"kind={kind!r} is not known; ipopt, fatrop or sqp")

    def qp_options(self, kw: dict) -> dict:
        """The hpipm conic's options (:meth:`StageLayout.hpipm_options`) for the keywords of
        :meth:`nlpsol` (``mode``, default ``speed_abs``)."""
        return self.hpipm_options(kw.get("mode", "speed_abs"))

    # --- Functions that are generated to C -------------------------------------------------
    def _bounds_mx(self, x0):
        return self.fix_initial_mx(self.lbw, self.ubw, x0)

    def _violation_mx(self, w, lbw, ubw):
        return ms.max_violation_mx(w, lbw, ubw, self.g_fn(w), self.lbg, self.ubg)

    def post(self) -> ca.Function:
        """``(x0, w, lam_x, lam_g) -> (cost, max_violation, kkt_inf)`` of a returned point.

        ``max_violation``: largest violation of any bound or constraint (scaled units: kN, rad,
        m, m/s); ``kkt_inf``: inf-norm of the gradient of the Lagrangian. They are what a
        generated solver without ``stats()`` is judged by.
        """
        if self._post is None:
            x0 = ca.MX.sym("x0", NX)
            w = ca.MX.sym("w", self.nw)
            lx = ca.MX.sym("lam_x", self.nw)
            lg = ca.MX.sym("lam_g", self.ng)
            lbw, ubw = self._bounds_mx(x0)
            f = ca.Function("bench_f", [self._w], [self.nlp["f"]])(w)
            gl = ms.lagrangian_gradient("bench_grad_lag", self._w, None, self.nlp["f"],
                                        self.nlp["g"], names=False)
            kkt = ca.norm_inf(gl(w, lg) + lx)
            self._post = ca.Function("bench_post", [x0, w, lx, lg],
                                     [f, self._violation_mx(w, lbw, ubw), kkt],
                                     ["x0", "w", "lam_x", "lam_g"],
                                     ["cost", "max_violation", "kkt_inf"])
        return self._post

    def function(self, kind: str, **kw) -> ca.Function:
        """The solver of :meth:`nlpsol` wrapped as one Function, what is generated to C.

        ``(x0 (12, SI), w0, lam_x0, lam_g0) -> (w, lam_x, lam_g, cost, max_violation,
        kkt_inf)``: the bounds with ``z_0 = x0`` are built inside; the last three outputs are
        those of :meth:`post` at the returned point.
        """
        S = self.nlpsol(kind, **kw)
        x0 = ca.MX.sym("x0", NX)
        w0 = ca.MX.sym("w0", self.nw)
        lx0 = ca.MX.sym("lam_x0", self.nw)
        lg0 = ca.MX.sym("lam_g0", self.ng)
        lbw, ubw = self._bounds_mx(x0)
        sol = S(x0=w0, lbx=lbw, ubx=ubw, lbg=ca.DM(self.lbg), ubg=ca.DM(self.ubg),
                lam_x0=lx0, lam_g0=lg0)
        cost, viol, kkt = self.post()(x0, sol["x"], sol["lam_x"], sol["lam_g"])
        return ca.Function(S.name() + "_fn", [x0, w0, lx0, lg0],
                           [sol["x"], sol["lam_x"], sol["lam_g"], cost, viol, kkt],
                           list(FN_INPUTS), list(FN_OUTPUTS))

    def _rti_qp(self, qp: str = "qrqp", hessian: str = "exact", **kw) -> tuple:
        """The QP of one real-time iteration at ``w0``, built from the stage-wise
        linearisation (:func:`ocp.nmpc.stagewise.linearisation`, the values of the
        sqpmethod's derivative Functions ``jac_fg`` and ``hess_l`` in one call; with
        ``hessian="jets"`` its Hessian keeps the dynamics' curvature in :data:`JET_CURVATURE`):
        ``(jac_fg, hess_l, x0, w0, lam_g0, the QP's data
        (:func:`ocp.nmpc.multiple_shooting.rti_qp_data`), lbw, ubw, conic)`` (shared by
        :meth:`rti_function` and :meth:`qp_parts`); ``qp`` the conic, ``"qrqp"`` or
        ``"hpipm"`` (structured, its ``mode`` in ``kw``)."""
        if hessian not in RTI_HESSIANS:
            raise ValueError(f"hessian={hessian!r} is not known; choose one of {RTI_HESSIANS}")
        S = self.nlpsol("sqp", rti=True)
        jac_fg, hess_l = S.get_function("nlp_jac_fg"), S.get_function("nlp_hess_l")
        x0 = ca.MX.sym("x0", NX)
        w0 = ca.MX.sym("w0", self.nw)
        lg0 = ca.MX.sym("lam_g0", self.ng)
        lin = self.linearisation if hessian == "exact" else self.jets_linearisation
        data = ms.rti_qp_data(lin, w0, ca.MX(0, 1), lg0)
        lbw, ubw = self._bounds_mx(x0)
        qopts = self.qp_options(kw) if qp == "hpipm" else dict(QRQP_OPTIONS)
        conic = ms.rti_conic(f"bench_rti_{qp}", qp, data, qopts)
        return jac_fg, hess_l, x0, w0, lg0, data, lbw, ubw, conic

    def rti_function(self, qp: str = "qrqp", hessian: str = "exact", **kw) -> ca.Function:
        """One real-time SQP iteration as one Function (same signature as :meth:`function`).

        ``qp``: ``"qrqp"`` (dense sparse-QR active set) or ``"hpipm"`` (the structured
        interior point; ``mode`` in ``kw``). ``hessian``: ``"exact"`` (the Lagrangian's) or
        ``"jets"`` (the dynamics' curvature in the jets' variables only, :data:`JET_CURVATURE`).

        The step ``sqpmethod`` takes with ``max_iter=1, max_iter_ls=0`` (exact Lagrangian
        Hessian, qrqp, full step, multipliers from the QP) — identical results — without the
        Jacobian evaluation at the new point that ``sqpmethod`` adds to test convergence: its
        derivative Functions (``nlp_jac_fg``, ``nlp_hess_l``) are taken from the sqpmethod
        itself. ``cost`` and ``max_violation`` are evaluated at the returned point (constraint
        values only, no Jacobian); ``kkt_inf`` is NaN (not computed: a real-time iteration is
        not converged by design).
        """
        x0, w0, lg0, data, lbw, ubw, conic = self._rti_qp(qp, hessian, **kw)[2:]
        lx0 = ca.MX.sym("lam_x0", self.nw)
        w, lam_x, lam_g = ms.rti_step(conic, data, w0, lbw, ubw, self.lbg, self.ubg, lx0, lg0)
        cost = ca.Function("bench_f", [self._w], [self.nlp["f"]])(w)
        name = "bench_rti_fn" if qp == "qrqp" else f"bench_rti_{qp}_{kw.get('mode', 'speed_abs')}_fn"
        if hessian != "exact":
            name = name.replace("_fn", f"_{hessian}_fn")
        return ca.Function(name, [x0, w0, lx0, lg0],
                           [w, lam_x, lam_g, cost, self._violation_mx(w, lbw, ubw),
                            ca.DM.nan(1, 1)],
                           list(FN_INPUTS), list(FN_OUTPUTS))

    def qp_parts(self, qp: str = "qrqp", **kw) -> dict:
        """The pieces of one real-time iteration as separate Functions, for profiling.

        ``jac_fg`` (objective, its gradient, constraints and their Jacobian), ``hess_l``
        (Lagrangian Hessian), ``qp`` (the qrqp QP with the SQP's sparsity) and ``qp_data``
        (``(x0, w0, lam_g0) -> the QP's inputs``, to time ``qp`` on real data).
        """
        jac_fg, hess_l, x0, w0, lg0, d, lbw, ubw, conic = self._rti_qp(qp, **kw)
        data = ca.Function("bench_qp_data", [x0, w0, lg0],
                           [d["h"], d["g"], d["a"], ca.DM(self.lbg) - d["g0"],
                            ca.DM(self.ubg) - d["g0"], lbw - w0, ubw - w0],
                           ["x0", "w0", "lam_g0"], ["h", "g", "a", "lba", "uba", "lbx", "ubx"])
        return {"jac_fg": jac_fg, "hess_l": hess_l, "qp": conic, "qp_data": data}


def plant(platform: Platform) -> Plant:
    """The benchmark's plant: the model's :attr:`Platform.ode` with RK4 at 0.1 s over 1 s."""
    return Plant(platform, control_dt=H, plant_dt=0.1)


def closed_loop_steps(ocp: BenchOCP, step_fn, steps: int, result: dict, x0=None):
    """Generator of the closed loop: one controller step and one plant period per ``next()``.

    ``step_fn(x) -> (u, info)`` is one controller step. When exhausted, ``result`` holds
    ``times_s``, the per-step solve times (``info["solve_s"]`` when the controller reports it,
    else the step's wall time), ``cpu_s``, the same in process CPU time
    (``info["solve_cpu_s"]``), the states (steps+1, 12), the commands (steps, 6) and the infos.
    Generators let several closed loops run interleaved, step by step
    (``solver_bench.lockstep``).
    """
    pl = plant(ocp.platform)
    x = start_state(ocp.platform) if x0 is None else np.asarray(x0, float)
    W = np.zeros((NW, pl.n_sub))
    xs, us, infos, times, cpu = [x], [], [], [], []
    for _ in range(steps):
        t0, c0 = time.perf_counter(), time.process_time()
        u, info = step_fn(x)
        times.append(info.get("solve_s", time.perf_counter() - t0))
        cpu.append(info.get("solve_cpu_s", time.process_time() - c0))
        x = pl.advance(x, u, W)
        xs.append(x)
        us.append(u)
        infos.append(info)
        yield
    result.update(times_s=np.array(times), cpu_s=np.array(cpu), x=np.array(xs), u=np.array(us),
                  infos=infos)


def closed_loop(ocp: BenchOCP, step_fn, steps: int, x0=None) -> dict:
    """Run ``steps`` closed-loop steps of 1 s at once (see :func:`closed_loop_steps`)."""
    result: dict = {}
    for _ in closed_loop_steps(ocp, step_fn, steps, result, x0):
        pass
    return result


class InMemory:
    """An in-memory nlpsol of :class:`BenchOCP` called like :meth:`BenchOCP.function`.

    Calls the nlpsol itself (so that ``stats()`` gives the iterations), then
    :meth:`BenchOCP.post`; ``last_solve_s`` (wall) and ``last_solve_cpu_s`` (process CPU) are
    the times of the nlpsol call alone.
    """

    def __init__(self, ocp: BenchOCP, kind: str, **kw):
        self.ocp, self.S = ocp, ocp.nlpsol(kind, **kw)
        self.post = ocp.post()
        self.last_solve_s = self.last_solve_cpu_s = 0.0
        self.last_iterations = None

    def __call__(self, x0, w0, lam_x0, lam_g0):
        lbw, ubw = self.ocp.bounds(x0)
        t0, c0 = time.perf_counter(), time.process_time()
        sol = self.S(x0=w0, lbx=lbw, ubx=ubw, lbg=self.ocp.lbg, ubg=self.ocp.ubg,
                     lam_x0=lam_x0, lam_g0=lam_g0)
        self.last_solve_s = time.perf_counter() - t0
        self.last_solve_cpu_s = time.process_time() - c0
        self.last_iterations = int(self.S.stats()["iter_count"])
        cost, viol, kkt = self.post(x0, sol["x"], sol["lam_x"], sol["lam_g"])
        return sol["x"], sol["lam_x"], sol["lam_g"], cost, viol, kkt


class BenchController:
    """Closed-loop controller of the benchmark OCP around Functions of :data:`FN_OUTPUTS`.

    Parameters
    ----------
    ocp : BenchOCP
    main : casadi.Function
        The per-step solver (``(x0, w0, lam_x0, lam_g0) -> FN_OUTPUTS``), in memory or loaded
        from generated C, warm-started from the shifted previous solution and multipliers.
    cold : casadi.Function or None
        Solver for the first step and as fallback (converged, robust: fatrop); ``None`` uses
        ``main`` for the first step too (IPOPT cold-starts).
    rescue : sequence of casadi.Function
        Tried in order after ``main`` when its result is not acceptable (then ``cold``).
    accept : str
        ``"converged"``: a result is accepted when ``max_violation <= viol_tol`` and
        ``kkt_inf <= kkt_tol``; ``"rti"``: when ``max_violation <= rti_tol`` (a real-time
        iteration is not converged by design).

    A solver is any callable with that signature; an :class:`InMemory` solver also reports its
    solve time (without the evaluation of :meth:`BenchOCP.post`) and iterations.
    """

    def __init__(self, ocp, main, cold=None, rescue=(), accept="converged",
                 viol_tol=1e-6, kkt_tol=1e-3, rti_tol=1e-2):
        self.ocp, self.main, self.cold, self.rescue = ocp, main, cold, tuple(rescue)
        self.accept = accept
        self.viol_tol, self.kkt_tol, self.rti_tol = viol_tol, kkt_tol, rti_tol
        self.warm = ms.WarmStart()
        self._numeric: dict = {}

    def reset(self) -> None:
        self.warm.reset()

    def _ok(self, out, rti: bool) -> bool:
        if not all(np.all(np.isfinite(out[k])) for k in ("w", "lam_x", "lam_g")):
            return False
        if rti:
            return out["max_violation"] <= self.rti_tol
        return out["max_violation"] <= self.viol_tol and out["kkt_inf"] <= self.kkt_tol

    def _call(self, fn, x, w0, lx, lg) -> tuple[dict, float, float, int | None]:
        # a CasADi Function (the generated C) through its buffers, as the NMPC calls its own:
        # no DM conversions of the ~1000-long vectors per call
        call = fn
        if isinstance(fn, ca.Function):
            call = self._numeric.get(id(fn))
            if call is None:        # once per Function, not per step
                call = self._numeric[id(fn)] = NumericFunction(fn)
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            res = call(x, w0, lx, lg)
        except RuntimeError:        # a generated hpipm that did not solve its QP raises
            res = [np.full(n, np.nan) for n in (self.ocp.nw, self.ocp.nw, self.ocp.ng, 1, 1, 1)]
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        out = ms.outputs_dict(res, FN_OUTPUTS, flatten=True)
        return (out, getattr(fn, "last_solve_s", dt), getattr(fn, "last_solve_cpu_s", dc),
                getattr(fn, "last_iterations", None))

    def step(self, x) -> tuple[np.ndarray, dict]:
        ocp, warm = self.ocp, self.warm
        first = warm.empty
        if first:
            w0, lx, lg = ocp.initial_guess(x), np.zeros(ocp.nw), np.zeros(ocp.ng)
            seq = [(self.cold or self.main, self.cold is not None or self.accept != "rti")]
        else:
            w0 = ocp.shift(warm.w, x)
            lx, lg = ocp.shift_dual(warm.lam_x, warm.lam_g)
            seq = [(self.main, self.accept != "rti")] + [(f, True) for f in self.rescue]
            if self.cold is not None:
                seq.append((self.cold, True))

        def attempt(candidate):
            fn, converged = candidate
            res = self._call(fn, x, w0, lx, lg)
            return res, self._ok(res[0], rti=not converged), None

        tried = ms.solve_in_order(seq, attempt)
        out, _, _, it = tried[-1][1]
        solve_s = sum(t[1][1] for t in tried)
        solve_cpu_s = sum(t[1][2] for t in tried)
        ok = self._ok(out, rti=False) or self._ok(out, rti=True)
        warm.store(out["w"], out["lam_x"], out["lam_g"])
        u = ocp.unpack(out["w"])[1][0]
        return u, {"solve_s": solve_s, "solve_cpu_s": solve_cpu_s, "attempts": len(tried),
                   "first": first, "iterations": it,
                   "max_violation": out["max_violation"], "kkt_inf": out["kkt_inf"], "ok": ok,
                   "w0": w0, "lam_x0": lx, "lam_g0": lg, "w_out": out["w"].copy()}


def command_violation(ocp: BenchOCP, x, u) -> float:
    """How far a command leaves ``10 N <= J_des <= 20 kN`` [kN] and the angle-rate bound [rad]."""
    J, dphi = np.asarray(u[:3]), np.asarray(u[3:6]) - np.asarray(x[9:12])
    return float(max(0.0, np.max(ocp.J_min - J) / 1e3, np.max(J - ocp.J_max) / 1e3,
                     np.max(np.abs(dphi)) - ocp.dphi_max))
