"""Static (quasi-static, Level 1/2 style) DP capability.

For each direction and case, the largest wind speed ``V`` of the intensity scale whose mean
wrench (:class:`~sim.study.capability.loads.MeanLoads`) the jets can balance with every jet's
thrust at most ``utilisation_limit * J_max``:

    maximise  V  over  (J, phi, V)
    s.t.      jet_wrench(J, phi) + tau_env(V, beta) = 0          (eq. 8, the model's function)
              J_min <= J_i <= u J_max   (a failed jet: J_i = J_min)
              0 <= V <= V_max

solved by IPOPT on :attr:`model.Platform.jet_wrench` itself, not on a linearisation. The jets'
attainable wrench set is the image of three thrust discs under eq. (8), a convex set; polar
coordinates with ``J >= J_min > 0`` map it smoothly, so a local optimum of the allocation is the
global one. A tiny cost on the thrusts picks, among equal limits, the allocation with the least
thrust, which is the utilisation reported.

Each limit is then checked by a second problem, the least achievable largest utilisation

    r(V) = min max_i J_i / J_max   s.t.  jet_wrench(J, phi) + tau_env(V, beta) = 0,

is the fallback: where the direct problem fails (IPOPT does not converge, or its answer does
not balance the load within the bounds) the limit is found by bisection on ``r(V) <= u``.
Whether the held wind speeds form one interval from 0 (so that the local maximum of the direct
problem is the limit) is checked by ``tests/capability`` against that bisection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from model import Platform

from .loads import MeanLoads
from .result import CASES, CapabilityCurve, failed_jet

#: Scale of the balance constraints [N, N, N m] (conditioning).
_G_SCALE = np.array([1e4, 1e4, 3e5])
#: Weight of the least-thrust tie-break relative to the wind speed objective.
_TIE_BREAK = 1e-5
_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10,
          "ipopt.max_iter": 300, "ipopt.mu_strategy": "adaptive"}


@dataclass(frozen=True)
class Limit:
    """One direction and case at its limit.

    Attributes
    ----------
    wind_speed_m_s : float
        The limiting wind speed [m/s].
    J : numpy.ndarray
        The jets' thrusts there [N] (A, B, C).
    phi : numpy.ndarray
        Their angles [rad].
    method : str
        ``"nlp"`` (the direct problem, confirmed) or ``"bisection"`` (the fallback).
    """

    wind_speed_m_s: float
    J: np.ndarray
    phi: np.ndarray
    method: str


class StaticCapability:
    """The static capability of one platform on one intensity scale.

    Parameters
    ----------
    loads : MeanLoads
        The mean environmental wrench (any object with ``function(V, beta) -> tau, ...``, a
        CasADi Function, ``relation.max_wind_speed_m_s`` and ``platform``).
    wind_tolerance_m_s : float
        Bracket width at which the fallback bisection stops [m/s].
    thrust_loss : float
        Factor on each jet's thrust [-], in (0, 1]: the usable thrust ``J_max`` of the analysis
        (bounds and utilisations) is ``thrust_loss`` times the model's.
    """

    def __init__(self, loads: MeanLoads, wind_tolerance_m_s: float = 0.01,
                 thrust_loss: float = 1.0):
        self.loads = loads
        self.wind_tolerance_m_s = wind_tolerance_m_s
        self.platform: Platform = loads.platform
        p = self.platform.params
        self.J_min, self.J_max = p.J_min, p.J_max * thrust_loss
        self.V_max = loads.relation.max_wind_speed_m_s
        J = ca.SX.sym("J", 3)
        phi = ca.SX.sym("phi", 3)
        V = ca.SX.sym("V")
        beta = ca.SX.sym("beta")
        g_scale = ca.DM(1.0 / _G_SCALE)
        tau = loads.function(V, beta)[0]
        balance = g_scale * (self.platform.jet_wrench(J, phi) + tau)
        Jn = J / self.J_max
        self._limit = ca.nlpsol("capability_limit", "ipopt", {
            "x": ca.vertcat(J, phi, V), "p": beta, "g": balance,
            "f": -V / self.V_max + _TIE_BREAK * ca.sumsqr(Jn)}, _IPOPT)
        # r(V) in the jets' Cartesian forces f = (J_i sin phi_i, J_i cos phi_i), the variables of
        # eq. (8)'s matrix B (exact, convex): min s  s.t.  B f + tau = 0, |f_i|^2 / J_max^2 <= s
        f = ca.SX.sym("f", 6)
        s = ca.SX.sym("s")
        sq = ca.vertcat(*[ca.sumsqr(f[2 * i:2 * i + 2]) for i in range(3)]) / self.J_max**2
        water = g_scale * (ca.mtimes(ca.DM(self.platform.B), f) + tau)
        self._ratio = ca.nlpsol("capability_ratio", "ipopt", {
            "x": ca.vertcat(f, s), "p": ca.vertcat(beta, V),
            "g": ca.vertcat(water, sq - s, sq), "f": s}, _IPOPT)

    # --- the two problems -------------------------------------------------------------------
    def _bounds(self, case: str, upper: float, beta: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on (J, phi): thrust in [J_min, upper]; a failed jet idles at J_min, its angle
        held against the environment (its 10 N cannot matter, and a free angle that moves
        nothing would leave the problem singular)."""
        lo = np.r_[np.full(3, self.J_min), -np.inf * np.ones(3)]
        hi = np.r_[np.full(3, max(upper, self.J_min)), np.inf * np.ones(3)]
        k = failed_jet(case)
        if k is not None:
            hi[k] = self.J_min
            lo[3 + k] = hi[3 + k] = self._start(beta, 0.5 * self.V_max, case)[3 + k]
        return lo, hi

    def ratio(self, beta: float, V: float, case: str = "intact") -> tuple[float, np.ndarray,
                                                                          np.ndarray]:
        """``r(V)``: the least largest thrust utilisation that balances the mean wrench at wind
        speed ``V`` and direction ``beta`` [rad] (``inf`` if nothing balances it: the failed
        jet alone cannot), with the thrusts and angles of that allocation. A failed jet's
        thrust is at most J_min; the others' J_min floor (10 N) is left out of this convex
        problem."""
        cap = np.full(3, np.inf)                 # the last block: |f_i|^2 / J_max^2 <= cap_i
        k = failed_jet(case)
        if k is not None:
            cap[k] = (self.J_min / self.J_max) ** 2
        sol = self._ratio(x0=np.r_[np.zeros(6), 1.0], p=[beta, V],
                          lbg=np.r_[np.zeros(3), -np.inf * np.ones(6)],
                          ubg=np.r_[np.zeros(6), cap])
        x = np.asarray(sol["x"]).ravel()
        f = x[:6].reshape(3, 2)
        J = np.hypot(f[:, 0], f[:, 1])
        phi = np.arctan2(f[:, 0], f[:, 1])
        if not self._ratio.stats()["success"]:
            return math.inf, J, phi
        return float(math.sqrt(max(x[6], 0.0))), J, phi

    def _residual(self, J, phi, V, beta) -> np.ndarray:
        tau = np.asarray(self.loads.function(V, beta)[0]).ravel()
        return (np.asarray(self.platform.jet_wrench(J, phi)).ravel() + tau) / _G_SCALE

    def _start(self, beta: float, V: float, case: str) -> np.ndarray:
        """Each working jet pushes against the environment with an equal share."""
        k = failed_jet(case)
        tau = np.asarray(self.loads.function(V, beta)[0]).ravel()
        ang = math.atan2(-tau[0], tau[1])      # (J sin phi, -J cos phi) along -tau's force
        share = np.hypot(tau[0], tau[1]) / (2.0 if k is not None else 3.0)
        J = np.full(3, max(share, self.J_min))
        if k is not None:
            J[k] = self.J_min
        return np.r_[J, np.full(3, ang), V]

    def limit(self, beta: float, case: str, utilisation: float, x0=None) -> Limit:
        """The limiting wind speed of one direction ``beta`` [rad] and case (from ``x0``, then,
        if that fails, from the cold start, then by bisection)."""
        lo, hi = self._bounds(case, utilisation * self.J_max, beta)
        cold = self._start(beta, 0.5 * self.V_max, case)
        # a warm start can stall on a kink of the piecewise-linear relation: retry cold
        for start in ([cold] if x0 is None else [x0, cold]):
            sol = self._limit(x0=start, p=beta, lbx=np.r_[lo, 0.0], ubx=np.r_[hi, self.V_max],
                              lbg=0.0, ubg=0.0)
            x = np.asarray(sol["x"]).ravel()
            V = float(np.clip(x[6], 0.0, self.V_max))
            if self._limit.stats()["success"] and self._confirmed(beta, V, case, utilisation, x):
                return Limit(V, x[:3], x[3:6], "nlp")
        return self._bisect(beta, case, utilisation)

    def _confirmed(self, beta, V, case, utilisation, x) -> bool:
        """The direct problem's answer balances the load within the bounds, and is the limit:
        below the top of the scale the convex problem needs the whole utilisation there. (A jet
        idling at J_min pointing the wrong way is a stationary point of the polar coordinates,
        the one place where a local maximum need not be the global one.)"""
        J = x[:3]
        inside = (np.all(J >= self.J_min * (1 - 1e-9))
                  and np.all(J <= max(utilisation * self.J_max, self.J_min) * (1 + 1e-7)))
        if not (inside and np.max(np.abs(self._residual(J, x[3:6], V, beta))) < 1e-6):
            return False
        # r(V) omits the J_min floors, so at the limit it is a little below the utilisation
        return bool(V >= self.V_max * (1 - 1e-9)
                    or self.ratio(beta, V, case)[0] >= utilisation - 5e-3)

    def _bisect(self, beta: float, case: str, utilisation: float, tol: float | None = None
                ) -> Limit:
        """Largest ``V`` with ``r(V) <= utilisation`` from a grid scan and bisection to ``tol``
        (default ``wind_tolerance_m_s``)."""
        tol = self.wind_tolerance_m_s if tol is None else tol
        grid = np.linspace(0.0, self.V_max, 33)
        held = [self.ratio(beta, V, case)[0] <= utilisation for V in grid]
        if not held[0]:
            _, J, phi = self.ratio(beta, 0.0, case)
            return Limit(0.0, J, phi, "bisection")
        i = len(held) - 1 if all(held) else held.index(False) - 1
        a, b = grid[i], grid[min(i + 1, len(grid) - 1)]
        while b - a > tol:
            m = 0.5 * (a + b)
            a, b = (m, b) if self.ratio(beta, m, case)[0] <= utilisation else (a, m)
        _, J, phi = self.ratio(beta, a, case)
        return Limit(float(a), J, phi, "bisection")

    # --- the sweep ----------------------------------------------------------------------------
    def curve(self, directions_deg, case: str, utilisation: float, progress=None
              ) -> CapabilityCurve:
        """One case over the directions (each solve warm-started from its neighbour)."""
        relation = self.loads.relation
        limits, numbers, util = [], [], []
        x0 = None
        for d in directions_deg:
            lim = self.limit(math.radians(d), case, utilisation, x0)
            x0 = np.r_[lim.J, lim.phi, lim.wind_speed_m_s]
            limits.append(lim.wind_speed_m_s)
            numbers.append(relation.beaufort(lim.wind_speed_m_s))
            util.append(tuple(lim.J / self.J_max))
            if progress is not None:
                progress.update(1)
        return CapabilityCurve(case, tuple(directions_deg), tuple(limits), tuple(numbers),
                               tuple(util))

    def curves(self, directions_deg, utilisation: float, cases=CASES, progress=None) -> dict:
        """Every case's :class:`CapabilityCurve` (dict in ``cases`` order)."""
        return {c: self.curve(directions_deg, c, utilisation, progress) for c in cases}


__all__ = ["Limit", "StaticCapability"]
