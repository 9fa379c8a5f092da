"""Constrained Laguerre MPC (Wang's constrained continuous-time MPC) and the ``lmpc+qp`` variant.

The paper keeps its Laguerre MPC unconstrained: a constrained QP "is computationally intensive
... may lead to loss of control" (Sec. IV-B-6). This module tests that choice. The
parameterisation, prediction matrices and tuning are the unconstrained controller's
(:mod:`ocp.lmpc.controller`, :class:`~ocp.lmpc.controller.LaguerreMPCDesign`); only the coefficients
``eta`` are found differently: each step OSQP solves ::

    min_eta  eta^T Omega eta + 2 eta^T Psi x_aug                                     (eq. 88)
    s.t.     tau_pred(tau_k)      in  P             at the wrench instants tau_k     (capacity)
             tau_dot_pred(tau_k)  in  P / T_rate    at the rate instants   tau_k     (rate)

instead of ``eta = -Omega^-1 Psi x_aug`` (97). Without active constraints the two coincide and
the first move is the unconstrained ``f_fb_dot = -K_mpc x_aug`` (100).

The capacity polytope P
-----------------------
What three jets of at most ``J_max`` each can produce is ``{B f : |f_i| <= J_max}``, eq. (8)
with ``f_i = (J_i sin phi_i, J_i cos phi_i)``: the Minkowski sum of three discs, each mapped into
the wrench space by its 3x2 block ``B_i`` (a flat ellipse). Each disc is replaced by its inscribed
regular ``2m``-gon (``polygon_sides``), which is the Minkowski sum of ``m`` segments, so ``P`` is a
zonotope with ``3m`` generators ``g`` and its facets are known in closed form: for every pair of
non-parallel generators the normal ``n = g_a x g_b`` with support ``h(n) = sum_c |n^T g_c|``
(duplicate normals, e.g. of two generators of the same jet, merged). ``P`` is inscribed: it lies
inside the true set and contains it shrunk by ``cos(pi / 2m)`` (0.924 for the default octagon).
``J_min`` is ignored (10 N). ``P`` is a *static* capacity: it does not know that the jets need
time to turn, which the rate constraint and the allocator handle.

The predicted wrench (linearised)
---------------------------------
The wrench the allocator is asked for is eq. (77), ``tau = M R^-1 f_fb - M R^-1 R_dot R^-1
eta_dot - q``: linear in ``f_fb``, nonlinear in the heading and the velocity. Over the constraint
instants (the first seconds of the horizon) it is linearised about the present state with the
heading frozen, by AD of :func:`ocp.model_based.model_based_wrench_function`::

    tau_pred(tau) = tau(eta0, eta_dot0, f_fb0) + M R(psi0)^T (f_fb(tau) - f_fb0)
                    + d tau / d eta_dot (eta_dot(tau) - eta_dot0)

with ``f_fb(tau) = f_fb0 + int_0^tau f_fb_dot = f_fb0 + I(tau) eta`` (the integral of the
Laguerre-parameterised input) and ``eta_dot(tau)`` the velocity the augmented model (80)
predicts, both linear in ``eta`` (``LaguerreMPCDesign.prediction_matrices``). Its rate is
``tau_dot = M R^T f_fb_dot(tau) + d tau / d eta_dot eta_ddot(tau)``.

The rate polytope ``P / T_rate``: the jets can move the wrench by at most their full capacity in
``T_rate`` (default the thrust time constant ``tau_J`` = 2 s: a step of the thrust command
reaches 63 % in ``tau_J``), i.e. 30 kN/s in surge. The shipped tunings ask for well under 1 kN/s,
so it only bites when ``T_rate`` is raised (which the tests do to check the mechanism).

Both constraints are soft with one slack per instant, weighted by an exact (linear) and a
quadratic penalty, so the QP is always feasible and a feasible constraint is met exactly. On an
OSQP failure the step uses the unconstrained law and says so (``info["fallback"]``).

Variants in the registry: ``lmpc-constrained`` (this controller, the LMPC's allocation setting)
and ``lmpc+qp`` (the *unconstrained* LMPC with the QP thrust allocation of
:class:`ocp.allocation.QPAllocator`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from model import Platform
from model.validation import check_int, check_positive, check_range

from ..interface import ControlProblem, Measurement, Status, config_from_settings
from ..model_based import model_based_wrench_function
from ..qp import FixedPatternQP, OsqpSettings, qp_reason
from .config import pop_tuning
from .controller import LaguerreMPC, LaguerreMPCConfig, make_lmpc


# --- the jets' capacity as a polytope ---------------------------------------------------------
def wrench_generators(platform: Platform, sides: int = 8, J_max: float | None = None) -> np.ndarray:
    """Half-generators (3, 3 m) of the zonotope inscribed in ``{B f : |f_i| <= J_max}``.

    Each jet's disc ``|f_i| <= J_max`` is replaced by the inscribed regular ``sides``-gon
    (``sides = 2m``, a vertex on each axis), the sum of ``m`` segments ``[-a_j, a_j]`` with
    ``|a_j| = J_max sin(pi / sides)`` along the polygon's edge directions.
    """
    sides = check_int("polygon_sides", sides, 4)
    if sides % 2:
        raise ValueError(f"polygon_sides={sides} is not allowed; it must be even (a centrally "
                         "symmetric polygon is a sum of segments)")
    J_max = platform.params.J_max if J_max is None else check_positive("J_max", J_max, " N")
    m = sides // 2
    half = J_max * math.sin(math.pi / sides)
    # vertices at angles 2 pi k / sides; edge k -> k+1 points along 2 pi k/sides + pi/2 + pi/sides
    ang = np.pi / 2 + np.pi / sides + 2 * np.pi * np.arange(m) / sides
    seg = half * np.vstack([np.cos(ang), np.sin(ang)])            # (2, m) in (f_i1, f_i2)
    gens = [platform.B[:, 2 * i:2 * i + 2] @ seg for i in range(3)]
    return np.hstack(gens)


def zonotope_facets(G: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """H-representation ``{t : |N t| <= h}`` of the zonotope ``{G c : |c|_inf <= 1}`` in R^3.

    Every pair of non-parallel generators spans a facet pair with normal ``g_a x g_b`` and
    support ``sum_c |n^T g_c|``; normals that coincide up to sign are merged. Returns unit
    normals ``N`` (n_f, 3) and ``h`` (n_f,).
    """
    G = np.asarray(G, float)
    normals = []
    for a, b in itertools.combinations(range(G.shape[1]), 2):
        n = np.cross(G[:, a], G[:, b])
        nn = np.linalg.norm(n)
        if nn <= tol * np.linalg.norm(G[:, a]) * np.linalg.norm(G[:, b]):
            continue
        n = n / nn
        if any(abs(abs(n @ v) - 1.0) < 1e-9 for v in normals):
            continue
        normals.append(n)
    N = np.array(normals)
    h = np.abs(N @ G).sum(axis=1)
    return N, h


def capacity_polytope(platform: Platform, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """``(N, h)`` with ``{tau : |N tau| <= h}`` inscribed in what the three jets can produce."""
    return zonotope_facets(wrench_generators(platform, sides))


# --- settings ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ConstrainedLaguerreMPCConfig(LaguerreMPCConfig):
    """The Laguerre MPC's settings (same tuning, :class:`~ocp.lmpc.controller.LaguerreMPCConfig`)
    plus the constraints.

    Attributes
    ----------
    wrench_instants : tuple of float
        Prediction instants [s] (> 0) at which the predicted wrench must lie in the capacity
        polytope. Default (0.1, 1, 2, 4, 8) s: the first control period (the wrench commanded
        now) and the next seconds, over which the frozen-heading linearisation holds; later
        instants would constrain a prediction the feedback will have revised long before.
    rate_instants : tuple of float
        Instants [s] (>= 0) at which the predicted wrench rate is bounded. Default (0, 0.5, 1).
    polygon_sides : int
        Sides of the polygon inscribed in each jet's thrust disc (even, >= 4) [-]. 8: the
        polytope has 51 facet pairs and is within 7.6 % of the true capacity in every direction.
    capacity_fraction : float
        Scale of the capacity polytope (0, 1] [-] (a margin for the allocation and the lags).
    rate_time_s : float
        ``T_rate`` [s]: the wrench may change by at most the capacity polytope per ``T_rate``;
        0 means the jets' thrust time constant ``tau_J``.
    slack_l1 : float
        Safety factor [-] of the slack's linear (exact) penalty over the bound on the largest
        multiplier a feasible constraint can need (see :meth:`ConstrainedLaguerreMPC._qp_values`):
        > 1 meets every feasible constraint exactly.
    slack_l2 : float
        Quadratic slack penalty relative to the linear one [-] (strict convexity).
    osqp : OsqpSettings
        Solver settings: tolerances 1e-4 (on the O(1)-scaled QP) with polishing and 20
        refinement steps. Polishing solves the active set exactly, so with nothing active the
        first move equals the unconstrained law to ~1e-13; the tolerance only decides when ADMM
        stops. Task A, 0.5 m/s current, aggressiveness 2 (constraints active in 5 % of the
        steps), 200 s: 1e-6 took up to 3075 iterations (64 ms, p99 23 ms), 1e-4 at most 325
        (12 ms, p99 6 ms) for the same closed loop (E, G equal to 0.1 %); polishing succeeded
        in 88 % of the steps (in the rest the ADMM solution stands, within the tolerance).
    """

    wrench_instants: tuple = (0.1, 1.0, 2.0, 4.0, 8.0)
    rate_instants: tuple = (0.0, 0.5, 1.0)
    polygon_sides: int = 8
    capacity_fraction: float = 1.0
    rate_time_s: float = 0.0
    slack_l1: float = 100.0
    slack_l2: float = 1.0
    osqp: OsqpSettings = field(default_factory=lambda: OsqpSettings(eps_abs=1e-4, eps_rel=1e-4,
                                                                     polish_refine_iter=20))

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, low_open in (("wrench_instants", True), ("rate_instants", False)):
            v = np.atleast_1d(np.asarray(getattr(self, name), dtype=float)).ravel()
            if v.size < 1 or not np.all(np.isfinite(v)) or np.any(v < 0) or \
                    (low_open and np.any(v <= 0)):
                raise ValueError(f"{name}={v.tolist()} is not allowed; give one or more finite "
                                 f"instants {'> 0' if low_open else '>= 0'} s")
            if np.any(v > self.T_p):
                raise ValueError(f"{name}={v.tolist()} is not allowed; every instant must lie "
                                 f"in the horizon [0, T_p={self.T_p:g}] s")
            object.__setattr__(self, name, tuple(float(t) for t in v))
        object.__setattr__(self, "polygon_sides", check_int("polygon_sides", self.polygon_sides, 4))
        if self.polygon_sides % 2:
            raise ValueError(f"polygon_sides={self.polygon_sides} is not allowed; it must be even")
        check_range("capacity_fraction", self.capacity_fraction, 0.0, 1.0, low_open=True)
        if not (math.isfinite(self.rate_time_s) and self.rate_time_s >= 0):
            raise ValueError(f"rate_time_s={self.rate_time_s!r} is not allowed; it must be >= 0 s "
                             "(0: the jets' tau_J)")
        check_positive("slack_l1", self.slack_l1)
        check_positive("slack_l2", self.slack_l2)
        if not isinstance(self.osqp, OsqpSettings):
            raise ValueError(f"osqp={self.osqp!r} is not allowed; it must be an OsqpSettings")

    @classmethod
    def from_lmpc(cls, base: LaguerreMPCConfig, **changes) -> ConstrainedLaguerreMPCConfig:
        """This config with the tuning of an unconstrained one (and ``changes``)."""
        kw = {f.name: getattr(base, f.name) for f in dataclasses.fields(LaguerreMPCConfig)
              if f.init}
        kw.update(changes)
        return cls(**kw)


# --- the controller ---------------------------------------------------------------------------
class ConstrainedLaguerreMPC(LaguerreMPC):
    """Laguerre MPC whose coefficients come from a constrained QP each step (module docstring).

    The QP is scaled so that every quantity in it is O(1) whatever the size of the error
    (:meth:`_qp_values`). The patterns of the Hessian and the constraint matrix are fixed
    (dense in ``eta``); each step updates their values (heading, velocity linearisation,
    normalisation), the vectors, and warm-starts OSQP from the last solution.

    ``info`` adds ``qp_status``, ``qp_iter``, ``qp_solve_time_s`` (OSQP's), ``fallback``,
    ``constraints_active``, ``n_active`` (instants on a bound), ``capacity_use`` (n_w,) and
    ``rate_use`` (n_r,) (the predicted wrench and rate in units of their polytopes: <= 1
    inside), ``slack_used``, ``eta``, ``tau_pred`` (n_w, 3) and ``tau_dot_pred`` (n_r, 3) for the chosen
    ``eta`` (``tau_pred = c + tau_pred_gain @ eta``, ``tau_pred_gain`` (n_w, 3, n_coef)),
    ``f_fb_dot_unconstrained`` (``-K x_aug``); ``solve_time_s`` is the whole step.
    """

    name = "lmpc-constrained"

    def __init__(self, platform: Platform, problem: ControlProblem,
                 config: ConstrainedLaguerreMPCConfig):
        super().__init__(platform, problem, config)
        cfg = config
        d = self.design
        self.pm_w = d.prediction_matrices(cfg.wrench_instants)
        self.pm_r = d.prediction_matrices(cfg.rate_instants)
        pw, pr = self.pm_w, self.pm_r
        # constant pieces, one row block per instant (k): f_fb(tau_k) - f_fb0 = I_k eta,
        # eta_dot(tau_k) = E_k x_aug + V_k eta, and for the rate f_fb_dot = D_k eta,
        # eta_ddot(tau_k) = E'_k x_aug + V'_k eta
        self._I_w = pw["input_integral"]
        self._V_w = pw["phi_T_unweighted"][:, 0:3]
        self._E_w = pw["expA"][:, 0:3]
        self._D_r = pr["input_rate"]
        self._V_r = pr["phi_T_unweighted"][:, 3:6]
        self._E_r = pr["expA"][:, 3:6]
        N, h = capacity_polytope(platform, cfg.polygon_sides)
        self.facets = N / (cfg.capacity_fraction * h)[:, None]      # rows: N_hat tau <= 1
        T_rate = cfg.rate_time_s if cfg.rate_time_s > 0 else platform.params.tau_J
        self.rate_facets = self.facets * T_rate
        self.T_rate = T_rate
        self.S = 1.0 / np.sqrt(np.diag(d.Omega))
        # wrench of (77) and its derivatives in (eta_dot, f_fb), from the model, by AD
        f = model_based_wrench_function(platform)
        eta, eta_dot, f_fb = (ca.SX.sym(n, 3) for n in ("eta", "eta_dot", "f_fb"))
        tau = f(eta, eta_dot, f_fb)
        self._lin = ca.Function("wrench_lin", [eta, eta_dot, f_fb],
                                [tau, ca.jacobian(tau, eta_dot), ca.jacobian(tau, f_fb)])
        self.n_coef = d.basis.n_coef
        self.n_w, self.n_r = len(cfg.wrench_instants), len(cfg.rate_instants)
        nf = self.facets.shape[0]
        self.n_facets = nf
        self._nv = self.n_coef + self.n_w + self.n_r
        self._build_qp()

    # --- QP structure -------------------------------------------------------------------------
    def _build_qp(self) -> None:
        nc, nw, nr, nf, nv = self.n_coef, self.n_w, self.n_r, self.n_facets, self._nv
        # rows: per wrench instant 2 nf (upper / lower facet sides), per rate instant 2 nf,
        # then the slacks' sign bounds
        self._rows_w = 2 * nf * nw
        self._rows_r = 2 * nf * nr
        m = self._rows_w + self._rows_r + nw + nr
        mask = np.zeros((m, nv), bool)
        mask[: self._rows_w + self._rows_r, :nc] = True              # dense in eta
        for k in range(nw):
            mask[2 * nf * k: 2 * nf * (k + 1), nc + k] = True
        for k in range(nr):
            r0 = self._rows_w + 2 * nf * k
            mask[r0: r0 + 2 * nf, nc + nw + k] = True
        mask[self._rows_w + self._rows_r:, nc:] = np.eye(nw + nr, dtype=bool)
        rows, cols = np.nonzero(mask)
        self._A_sp = ca.Sparsity.triplet(m, nv, rows.tolist(), cols.tolist())
        A_csc = sp.csc_matrix((np.ones(rows.size), (rows, cols)), shape=(m, nv))
        A_csc.sort_indices()
        self._A_rows, self._A_cols = A_csc.nonzero()                  # CSC order
        order = np.lexsort((self._A_rows, self._A_cols))
        self._A_rows, self._A_cols = self._A_rows[order], self._A_cols[order]
        Pmask = np.zeros((nv, nv), bool)
        Pmask[:nc, :nc] = np.triu(np.ones((nc, nc), bool))
        Pmask[nc:, nc:] = np.eye(nw + nr, dtype=bool)
        pr, pc = np.nonzero(Pmask)
        self._P_sp = ca.Sparsity.triplet(nv, nv, pr.tolist(), pc.tolist())
        order = np.lexsort((pr, pc))
        self._P_rows, self._P_cols = pr[order], pc[order]
        self._m = m
        # constant parts of A and the bounds: slack columns and the slacks' sign rows
        self._A_tmpl = np.zeros((m, nv))
        self._lo_tmpl = np.full(m, -np.inf)
        self._up_tmpl = np.full(m, np.inf)
        for k in range(nw + nr):
            r0 = 2 * nf * k
            self._A_tmpl[r0:r0 + nf, nc + k] = -1.0
            self._A_tmpl[r0 + nf:r0 + 2 * nf, nc + k] = 1.0
        self._A_tmpl[self._rows_w + self._rows_r:, nc:] = np.eye(nw + nr)
        self._lo_tmpl[self._rows_w + self._rows_r:] = 0.0
        Sd = np.diag(self.S)
        self._P_xi = 2.0 * Sd @ self.design.Omega @ Sd                # unit diagonal, fixed
        self._P_lmax = float(np.linalg.eigvalsh(self._P_xi).max())
        chol = sla.cho_factor(self._P_xi)
        self._P_chol_solve = lambda b: sla.cho_solve(chol, b)
        # set up (and let OSQP equilibrate) at a representative state: 10 m, 0.2 rad off
        x_rep = np.array([0.05, 0.05, 0.005, 0.0, 0.0, 0.0, 10.0, 10.0, 0.2])
        P0, A0, q0, l0, u0, _ = self._qp_values(x_rep, np.zeros(3), np.zeros(3), x_rep[0:3])
        self.qp = FixedPatternQP(self._P_sp, self._A_sp, self.config.osqp, P0, A0, q0, l0, u0)

    def _qp_values(self, x_aug, f_fb0, eta0, eta_dot0):
        """Values of ``P, A, q, l, u`` (in the patterns' order) and the prediction data.

        Variables ``z = [zeta, slack]`` with ``eta = s S zeta``: ``S`` gives the Hessian a unit
        diagonal and ``s = |xi*|_inf`` (``xi*`` the unconstrained optimum) makes the optimum
        O(1), so that OSQP's absolute tolerance is relative in effect. Constraint rows are
        normalised to unit norm in ``zeta`` (their right-hand sides are distances), and the
        slack's linear penalty is ``slack_l1 * lambda_max(P) * max(|zeta*|, 1)``: above the
        largest multiplier a feasible constraint can need (``lambda <= lambda_max(P)
        dist(zeta*, feasible set)`` for unit rows), so feasible constraints are met exactly.
        """
        cfg = self.config
        nc, nw, nr = self.n_coef, self.n_w, self.n_r
        tau0, G_v, G_f = (np.asarray(v) for v in self._lin(eta0, eta_dot0, f_fb0))
        tau0 = tau0.reshape(3)
        q_xi = 2.0 * self.S * (self.design.Psi @ x_aug)
        xi_star = -self._P_chol_solve(q_xi)
        s = float(np.abs(xi_star).max())
        s = s if s > 1e-300 else 1.0
        zeta_star = xi_star / s
        rho1 = cfg.slack_l1 * self._P_lmax * max(float(np.linalg.norm(zeta_star)), 1.0)
        A, lo, up = self._A_tmpl, self._lo_tmpl.copy(), self._up_tmpl.copy()
        # predicted wrench (k, 3) = c_w + T_w xi, and its rate c_r + T_r xi (linearised (77))
        T_w = (np.einsum("ij,kjn->kin", G_f, self._I_w)
               + np.einsum("ij,kjn->kin", G_v, self._V_w)) * self.S
        c_w = tau0 + (np.einsum("kjn,n->kj", self._E_w, x_aug) - eta_dot0) @ G_v.T
        T_r = (np.einsum("ij,kjn->kin", G_f, self._D_r)
               + np.einsum("ij,kjn->kin", G_v, self._V_r)) * self.S
        c_r = np.einsum("kjn,n->kj", self._E_r, x_aug) @ G_v.T
        for (F, T, c, r0, r1) in ((self.facets, T_w, c_w, 0, self._rows_w),
                                  (self.rate_facets, T_r, c_r, self._rows_w,
                                   self._rows_w + self._rows_r)):
            FT = np.einsum("fi,kin->kfn", F, T) * s          # F (c + T s zeta) within [-1, 1]
            nrm = np.linalg.norm(FT, axis=2)                 # (k, nf)
            FTn = FT / nrm[:, :, None]
            Fc = c @ F.T
            # per instant: nf rows "<= upper" (slack -1), then nf rows ">= lower" (slack +1)
            A[r0:r1, :nc] = np.stack([FTn, FTn], axis=1).reshape(-1, nc)
            up[r0:r1] = np.stack([(1.0 - Fc) / nrm, np.full_like(nrm, np.inf)], axis=1).ravel()
            lo[r0:r1] = np.stack([np.full_like(nrm, -np.inf), (-1.0 - Fc) / nrm], axis=1).ravel()
        ns = nw + nr
        P = np.zeros((self._nv, self._nv))
        P[:nc, :nc] = self._P_xi
        P[nc:, nc:] = np.eye(ns) * 2.0 * cfg.slack_l2 * rho1
        q = np.concatenate([q_xi / s, np.full(ns, rho1)])
        data = {"T_w": T_w, "c_w": c_w, "T_r": T_r, "c_r": c_r, "s": s}
        return P[self._P_rows, self._P_cols], A[self._A_rows, self._A_cols], q, lo, up, data

    # --- the feedback -------------------------------------------------------------------------
    def constrained_coefficients(self, x_aug, m: Measurement) -> tuple[np.ndarray, dict]:
        """``eta`` from the constrained QP at ``x_aug`` (``self.f_fb`` the present feedback)."""
        x_aug = np.asarray(x_aug, float)
        P, A, q, lo, up, data = self._qp_values(x_aug, self.f_fb, np.asarray(m.eta, float),
                                                x_aug[0:3])
        self.qp.update(P=P, A=A, q=q, l=lo, u=up)
        z, qi = self.qp.solve()
        info = {"qp_status": qi["status"], "qp_iter": qi["iter"],
                "qp_solve_time_s": qi["solve_time_s"], "qp_polished": qi["polished"]}
        if not qi["solved"]:
            info.update(fallback=True, qp_reason=qp_reason(qi))
            return self.design.coefficients(x_aug), info
        xi = data["s"] * z[:self.n_coef]
        tau_pred = data["c_w"] + data["T_w"] @ xi
        tau_dot_pred = data["c_r"] + data["T_r"] @ xi
        # in units of the polytopes: <= 1 inside; the margin tells which constraints bind
        use_w = np.abs(tau_pred @ self.facets.T).max(axis=1)
        use_r = np.abs(tau_dot_pred @ self.rate_facets.T).max(axis=1)
        tol = max(1e-6, 2 * self.config.osqp.eps_abs)     # "on a bound" to OSQP's tolerance
        eta = self.S * xi
        info.update(fallback=False, eta=eta, tau_pred=tau_pred, tau_dot_pred=tau_dot_pred,
                    tau_pred_gain=data["T_w"] / self.S,
                    capacity_use=use_w, rate_use=use_r,
                    n_active=int(np.sum(use_w >= 1 - tol) + np.sum(use_r >= 1 - tol)),
                    constraints_active=bool(np.any(use_w >= 1 - tol) or np.any(use_r >= 1 - tol)),
                    slack_used=bool(np.any(z[self.n_coef:] > tol)))
        return eta, info

    def feedback(self, x_aug: np.ndarray, m: Measurement) -> tuple[np.ndarray, dict]:
        """The first move of the constrained coefficients, eq. (98) at tau = 0."""
        eta, qinfo = self.constrained_coefficients(x_aug, m)
        return self.design.basis.C_L @ eta, qinfo

    def annotate(self, info: dict, qinfo: dict, x_aug: np.ndarray) -> None:
        # the coefficient QP's fallback, the allocation's, or both: the detail in info["reason"]
        reasons = []
        if qinfo["fallback"]:
            reasons.append(qinfo["qp_reason"])
        if info.get("status", Status.OK) == Status.FALLBACK:
            reasons.append(f"allocation {info['reason']}")
        if reasons:
            info["reason"] = "; ".join(reasons)
        status = Status.FALLBACK if reasons else Status.OK
        info.update(qinfo)
        info.update(f_fb_dot_unconstrained=-self.K @ x_aug, status=status)


def make_lmpc_constrained(platform: Platform, problem: ControlProblem,
                          **settings) -> ConstrainedLaguerreMPC:
    """Registry factory ``lmpc-constrained``: the LMPC's shipped tuning for the task, the
    constraints' defaults, ``settings`` on top (``aggressiveness``, ``tuning`` as for ``lmpc``)."""
    base = ConstrainedLaguerreMPCConfig.from_lmpc(pop_tuning(settings, problem.name))
    cfg = config_from_settings(ConstrainedLaguerreMPCConfig, settings, base=base)
    return ConstrainedLaguerreMPC(platform, problem, cfg)


def make_lmpc_qp(platform: Platform, problem: ControlProblem, **settings) -> LaguerreMPC:
    """Registry factory ``lmpc+qp``: the unconstrained LMPC with the QP thrust allocation."""
    settings.setdefault("allocation", "qp")
    ctrl = make_lmpc(platform, problem, **settings)
    ctrl.name = "lmpc+qp"
    return ctrl
