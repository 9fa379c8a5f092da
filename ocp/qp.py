"""A small OSQP wrapper for QPs whose sparsity is fixed and whose values change every step.

Used by the QP thrust allocation (:mod:`ocp.allocation`) and the constrained Laguerre MPC. The
problem ``min 1/2 z^T P z + q^T z  s.t.  l <= A z <= u`` is set up once from CasADi sparsity
patterns (so that the pattern never depends on a value that happens to be zero); each step only
the nonzeros of ``P`` and ``A`` and the vectors ``q, l, u`` are passed to ``OSQP.update``. OSQP
warm-starts from the previous primal-dual solution.

Works with OSQP 0.6 and 1.x (setting names and ``solve`` signature differ between them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import osqp
import scipy.sparse as sp

from model.validation import check_int, check_positive

#: Largest magnitude of a finite QP value [-] passed to OSQP; beyond it (OSQP reads 1e30 as
#: infinity, and its scaling overflows well before) the data are rejected before OSQP sees them.
DATA_LIMIT = 1e20
#: ADMM iterations between OSQP's rho adaptations: a count, so that a solve never depends on
#: how fast the machine is.
ADAPTIVE_RHO_INTERVAL = 50


@dataclass(frozen=True)
class OsqpSettings:
    """OSQP settings used by the project's QPs.

    Attributes
    ----------
    max_iter : int
        ADMM iteration limit [-].
    eps_abs, eps_rel : float
        Absolute and relative tolerances [-] (on the scaled problem).
    polish : bool
        Solution polishing (active-set refinement: exact solutions of these small QPs).
    time_limit : float
        Wall-clock limit per solve [s]; 0 means none.
    rho : float
        ADMM step size [-] (OSQP's default 0.1).
    polish_refine_iter : int
        Iterative-refinement steps of the polished solution [-] (OSQP's default 3). Polishing
        solves the active set's KKT system regularised by 1e-6; refinement removes that
        regularisation's error, which on an ill-conditioned Hessian is ~1e-5 relative.
    adaptive_rho : bool
        Let OSQP adapt ``rho`` during the solve (its default). Either choice has its hard cases
        on the allocation QP: with adaptation ~1 % of cold random problems stall (primal
        residual 1e-9, dual 1e-2 for 1e5 iterations) that a fixed ``rho`` solves in a few
        hundred, but without it a third of the requests beyond capacity fail.
    """

    max_iter: int = 4000
    eps_abs: float = 1e-6
    eps_rel: float = 1e-6
    polish: bool = True
    time_limit: float = 0.0
    rho: float = 0.1
    adaptive_rho: bool = True
    polish_refine_iter: int = 3

    def __post_init__(self) -> None:
        check_int("max_iter", self.max_iter, 1)
        check_positive("eps_abs", self.eps_abs)
        check_positive("eps_rel", self.eps_rel)
        check_positive("rho", self.rho)
        check_int("polish_refine_iter", self.polish_refine_iter, 0)
        if not (np.isfinite(self.time_limit) and self.time_limit >= 0):
            raise ValueError(f"time_limit={self.time_limit!r} is not allowed; it must be >= 0 s")


def csc_from_sparsity(sparsity: ca.Sparsity, values=None) -> sp.csc_matrix:
    """A SciPy CSC matrix with exactly CasADi's (column-major, CCS) pattern, zeros kept."""
    colind = np.asarray(sparsity.colind(), dtype=np.int64)
    row = np.asarray(sparsity.row(), dtype=np.int64)
    data = np.ones(row.size) if values is None else np.asarray(values, float).reshape(-1)
    return sp.csc_matrix((data, row, colind), shape=(sparsity.size1(), sparsity.size2()))


class FixedPatternQP:
    """OSQP problem with fixed sparsity; values are updated in place.

    Parameters
    ----------
    P_sparsity, A_sparsity : casadi.Sparsity
        Patterns of the (upper-triangular) Hessian and of the constraint matrix.
    settings : OsqpSettings
    P, A, q, l, u : initial values (nonzeros of P and A in CasADi order; vectors).
    """

    def __init__(self, P_sparsity: ca.Sparsity, A_sparsity: ca.Sparsity, settings: OsqpSettings,
                 P, A, q, l, u):
        self._osqp = osqp
        self.settings = settings
        self.n = P_sparsity.size1()
        self.m = A_sparsity.size1()
        self.P0 = csc_from_sparsity(P_sparsity, P)
        self.A0 = csc_from_sparsity(A_sparsity, A)
        if not _is_upper(self.P0):
            raise ValueError("the Hessian pattern must be upper triangular for OSQP")
        self.solver = osqp.OSQP()
        self.data_error: str | None = None     # why the last update's data cannot be solved
        major = int(str(getattr(osqp, "__version__", "0")).split(".")[0] or 0)
        self._v1 = major >= 1
        kw = dict(verbose=False, max_iter=int(settings.max_iter), eps_abs=settings.eps_abs,
                  eps_rel=settings.eps_rel, rho=float(settings.rho),
                  adaptive_rho=bool(settings.adaptive_rho),
                  # rho adapted every 50 iterations (OSQP 1.x's default): OSQP 0.6's automatic
                  # interval (0) is a fraction of the measured setup time, i.e. of the clock
                  adaptive_rho_interval=ADAPTIVE_RHO_INTERVAL,
                  polish_refine_iter=int(settings.polish_refine_iter))
        if settings.time_limit > 0:
            kw["time_limit"] = float(settings.time_limit)
        if self._v1:
            kw.update(polishing=bool(settings.polish), warm_starting=True)
        else:
            kw.update(polish=bool(settings.polish), warm_start=True)
        self.solver.setup(P=self.P0, q=np.asarray(q, float), A=self.A0,
                          l=np.asarray(l, float), u=np.asarray(u, float), **kw)

    def update(self, P=None, A=None, q=None, l=None, u=None) -> None:
        """New values (same patterns). ``None`` keeps the present value.

        Data OSQP cannot solve (a NaN, a finite value beyond :data:`DATA_LIMIT`, ``l > u``, or
        an update OSQP itself rejects) are not solved: the next :meth:`solve` reports status
        ``data_invalid`` with the reason (OSQP would otherwise print its error, keep the old
        data and return ``solved`` for them).
        """
        kw = {}
        if P is not None:
            kw["Px"] = np.asarray(P, float).reshape(-1)
        if A is not None:
            kw["Ax"] = np.asarray(A, float).reshape(-1)
        for name, v in (("q", q), ("l", l), ("u", u)):
            if v is not None:
                kw[name] = np.asarray(v, float).reshape(-1)
        self.data_error = _data_error(kw)
        if kw and self.data_error is None:
            try:
                flag = self.solver.update(**kw)
            except ValueError as exc:       # OSQP's own validation (1.x raises, 0.6 returns)
                self.data_error = f"OSQP rejected the update: {exc}"
            else:
                if isinstance(flag, int) and flag != 0:
                    self.data_error = f"OSQP rejected the update (error {flag})"

    def reset_warm_start(self) -> None:
        """Forget the previous solution (warm start from zero)."""
        self.solver.warm_start(x=np.zeros(self.n), y=np.zeros(self.m))

    def solve(self) -> tuple[np.ndarray, dict]:
        """Solve; ``(z, info)`` with ``info`` keys ``status`` (OSQP's string), ``solved``,
        ``iter``, ``y`` (the duals, OSQP's sign: ``P z + q + A^T y = 0``),
        ``polished`` (polishing succeeded), ``solve_time_s`` (OSQP's own, setup-free time) and
        ``wall_time_s``. After an update with invalid data: status ``data_invalid``, the
        reason in ``info["data_error"]``, ``z`` NaN, and OSQP is not called."""
        t0 = time.perf_counter()
        if self.data_error is not None:
            return np.full(self.n, np.nan), {
                "status": "data_invalid", "solved": False, "iter": 0,
                "y": np.full(self.m, np.nan), "polished": False, "solve_time_s": 0.0,
                "wall_time_s": time.perf_counter() - t0, "data_error": self.data_error}
        res = self.solver.solve(raise_error=False) if self._v1 else self.solver.solve()
        wall = time.perf_counter() - t0
        status = str(res.info.status)
        z = np.array(res.x, dtype=float) if res.x is not None else np.full(self.n, np.nan)
        y = np.array(res.y, dtype=float) if res.y is not None else np.full(self.m, np.nan)
        solved = status == "solved" and bool(np.all(np.isfinite(z)))
        return z, {"status": status, "solved": solved, "iter": int(res.info.iter), "y": y,
                   "polished": int(getattr(res.info, "status_polish", 0)) == 1,
                   "solve_time_s": float(res.info.solve_time), "wall_time_s": wall}


def qp_reason(info: dict) -> str:
    """The reason of a failed :meth:`FixedPatternQP.solve`: OSQP's status, and for
    ``data_invalid`` what was wrong with the data."""
    err = info.get("data_error")
    return f"{info['status']}: {err}" if err else str(info["status"])


def _data_error(kw: dict) -> str | None:
    """Why OSQP cannot be given ``kw`` (its update arguments), or ``None``."""
    for name, v in kw.items():
        bounds = name in ("l", "u")
        bad = np.isnan(v) if bounds else ~np.isfinite(v)
        bad |= np.isfinite(v) & (np.abs(v) > DATA_LIMIT)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            return (f"{name}[{i}]={float(v[i])!r} is not allowed: QP data must be "
                    f"{'non-NaN' if bounds else 'finite'} with |value| <= {DATA_LIMIT:g}")
    if "l" in kw and "u" in kw and kw["l"].shape == kw["u"].shape and np.any(kw["l"] > kw["u"]):
        i = int(np.flatnonzero(kw["l"] > kw["u"])[0])
        return f"l[{i}]={float(kw['l'][i])!r} > u[{i}]={float(kw['u'][i])!r}"
    return None


def _is_upper(M: sp.csc_matrix) -> bool:
    coo = M.tocoo()
    return bool(np.all(coo.row <= coo.col))
