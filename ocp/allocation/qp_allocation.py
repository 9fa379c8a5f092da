"""The QP thrust allocation: eq. (8) linearised about the jets' present set-points and solved with
OSQP for thrust and angle increments (Johansen, Fossen & Berge, IEEE TCST 12(1), 2004): thrust
bounds, the angle change one control period allows at 0.84 rad/s, a power proxy from the model's
power curve, angle travel, and a heavily weighted wrench slack (always feasible). Its fallback is
the pseudo-inverse allocation (:mod:`ocp.allocation.pseudo_inverse`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from model import Platform, PowerCurve, wrap_to_pi
from model.validation import check_choice, check_int, check_nonnegative, check_positive, check_range

from ..interface import Status, check_dt
from ..qp import FixedPatternQP, OsqpSettings, qp_reason
from .pseudo_inverse import PseudoInverseAllocator


@dataclass(frozen=True)
class QPAllocationConfig:
    """Settings of the QP thrust allocation (:class:`QPAllocator`).

    The QP is written in scaled increments ``z = [dJ / J_max, dphi / dphi_max, s / tau_scale]``
    (``dphi_max = phi_rate_max * dt``, ``tau_scale = [J_max, J_max, J_max d_AG]``) so that every
    variable is O(1) at its bound and the weights below are dimensionless.

    Attributes
    ----------
    w_slack : float
        Weight of the squared scaled wrench slack [-]. 1e4: a feasible request is then met to
        about ``tau_scale * y / (2 w_slack)`` with ``y`` ~ 0.5 the scaled power price of wrench,
        i.e. ~0.5 N at 9 kN (6e-5); heavier weights (1e5, 1e6) buy no closed-loop difference
        but make the QP ill-conditioned for OSQP's ADMM (max_iter reached in the transients of
        Task A with 1e6).
    w_power : float
        Weight of the power proxy, per ``P_ref = P(J_max) - P(0)`` of one jet [-].
    w_angle : float
        Weight of the squared angle step per one-period reach [-] (angle travel), on top of the
        Lagrangian curvature (see :class:`QPAllocator`). Tiny (1e-6) on purpose: an idle jet
        (J_min = 10 N) sees a gain of only ~4e-5 per reach from turning towards where it will
        be useful; any weight above that traps it pointing the wrong way (seen: 85.6 kW instead
        of the optimal 69.1 kW for a steady 9 kN). Loaded jets get their angle curvature from
        the Lagrangian term, ~6e-4 at 3 kN, so this weight only breaks ties.
    linearize_about : str
        ``"command"`` (default): the jets' present set-points, i.e. the previous command (the
        measured jets at the first step after ``reset``); the angle bound then limits the
        command's rate to ``phi_rate_max`` and the jets follow through their lags at full slew.
        ``"measured"``: the measured thrusts and angles; the command then stays within
        ``phi_rate_max dt`` of the measured angle and, through the 1 s angle lag, the jet turns
        at about ``dt / tau_phi`` of its rate limit (kept for comparison).
    resync_angle : float
        ``"command"`` mode: where a jet's previous command and its measured angle differ by more
        than this [rad] (the plant turns the shortest way, so a lead beyond pi would reverse the
        jet) the jet's set-point is taken from the measurement again. In (0, pi].
    curvature_floor : float
        Least curvature of the power proxy per ``P_ref / J_max^2`` [-] (keeps the QP strictly
        convex in the thrusts where the power curve is nearly straight).
    osqp : OsqpSettings
        Solver settings. Tolerances 1e-3 on the scaled problem: polishing then makes ~97 % of
        the solves exact; MB-PID on Tasks A and B (calm, 0.5 m/s current) had no failed solve
        in 24 000 steps, and 3 in 6 000 at ``aggressiveness=3`` with the jets saturated (with
        1e-5 a few transient steps reached ``max_iter``). OSQP's adaptive ``rho`` stays on:
        off, a third of the requests beyond capacity (slack active, large multipliers) failed.
    """

    w_slack: float = 1e4
    w_power: float = 1.0
    w_angle: float = 1e-6
    linearize_about: str = "command"
    resync_angle: float = math.pi / 2
    curvature_floor: float = 0.05
    osqp: OsqpSettings = field(default_factory=lambda: OsqpSettings(eps_abs=1e-3, eps_rel=1e-3))

    def __post_init__(self) -> None:
        check_positive("w_slack", self.w_slack)
        check_nonnegative("w_power", self.w_power)
        check_nonnegative("w_angle", self.w_angle)
        check_choice("linearize_about", self.linearize_about, ("command", "measured"))
        check_range("resync_angle", self.resync_angle, 0.0, math.pi, " rad", low_open=True)
        check_positive("curvature_floor", self.curvature_floor)
        if not isinstance(self.osqp, OsqpSettings):
            raise ValueError(f"osqp={self.osqp!r} is not allowed; it must be an OsqpSettings")


class QPAllocator:
    """Thrust allocation by a QP on the linearised jet wrench (Johansen, Fossen & Berge 2004).

    Each call linearises eq. (8), ``tau = B f(J, phi)``, about the set-point ``(J0, phi0)``
    (see :attr:`QPAllocationConfig.linearize_about`) with the model's ``Platform.jet_wrench``
    and its CasADi Jacobians, and solves ::

        min  sum_i Phat_i(dJ_i) + w_angle sum_i (dphi_i / dphi_max)^2 + w_slack |s / tau_scale|^2
        s.t. tau(J0, phi0) + dtau/dJ dJ + dtau/dphi dphi + s = tau_des           (eq. 8, linearised)
             J_min <= J0 + dJ <= J_max,   |dphi_i| <= dphi_max = phi_rate_max dt

    and commands ``J = J0 + dJ``, ``phi = phi0 + dphi``; ``s`` (``info["slack"]``) is the part
    of the request the (linearised) jets cannot give. This is one SQP iteration per control
    period, and like SQP it carries the curvature of the constraint into the cost: the angle
    terms get ``max(0, y^T d2c/dphi_i^2)`` added, the Hessian of the Lagrangian of eq. (8)
    (the wrench rows ``c``) with the previous step's multipliers ``y`` (by CasADi AD). It equals
    about ``dphi_max^2 J0_i P'(J0_i) / P_ref``: turning a loaded jet off its best direction costs
    power to second order, which the linearisation alone cannot see. Without it the angles have
    next to no curvature and chatter from bound to bound (a linearisation error of
    ``J dphi_max^2 / 2`` each step); an idle jet, on the other hand, gets next to none, so that
    it is free to turn towards where it will be needed — a heavy fixed angle weight would trap it
    (its angle moves eq. (8) by only ``J_min dphi``, the polar singularity at zero thrust).

    The power proxy ``Phat_i`` is the second-order Taylor model of the model's smooth power
    curve (``PowerCurve.smooth()``, a cubic B-spline of the shipped table) about ``J0_i``:
    ``P(J0) + P'(J0) dJ + 1/2 max(P''(J0), c_min) dJ^2``, from CasADi AD. The shipped curve is
    ``P_idle + k J^1.5``: convex and increasing, so minimising it over the wrench's solutions is a
    convex problem in the jet force vectors, and re-linearising every step (one SQP iteration per
    control period, as Johansen et al.) converges to its optimum for a steady request. The Taylor
    model is exact to second order where it matters (small steps near the present thrust); a
    global quadratic fit would misprice the low-thrust end, where ``J^1.5`` bends most
    (``P''`` there is five times its value at 10 kN).

    Angles: the pseudo-inverse returns angles in [0, 2 pi) and the plant turns the shortest way,
    so an angle's representation does not matter to the plant, but an increment does to the QP.
    The set-points are therefore kept continuous (unwrapped): ``phi = phi0 + dphi`` is never
    wrapped, a measured angle is used as it comes (the plant's angles are continuous), and a
    pseudo-inverse fallback angle is brought next to the set-point, ``phi0 + wrap(phi_pinv -
    phi0)``, which is the way the plant will turn anyway. The sines and cosines of eq. (8) make
    the linearisation indifferent to multiples of 2 pi.

    The problem is set up once (the patterns of the Hessian and constraint matrix come from
    CasADi and never change); each step only values are updated and OSQP warm-starts from the
    last solution. If OSQP does not return ``solved``, the pseudo-inverse (with the
    ``parasitic`` setting given here) allocates that step and ``info["fallback"]`` is ``True``.

    Parameters
    ----------
    platform : model.Platform
    dt : float
        Control period [s]: the angle reach per call is ``phi_rate_max dt``.
    parasitic : bool
        Parasitic-thrust reduction of the pseudo-inverse *fallback*. The QP itself needs no such
        factor: it knows the jets' present directions and limits their rate.
    config : QPAllocationConfig, optional
    power_curve : model.PowerCurve, optional
        Default the shipped curve.
    """

    name = "qp"

    def __init__(self, platform: Platform, dt: float, parasitic: bool = True,
                 config: QPAllocationConfig | None = None, power_curve: PowerCurve | None = None):
        self.platform = platform
        self.params = p = platform.params
        self.dt = check_dt(dt)
        self.config = cfg = config if config is not None else QPAllocationConfig()
        self.fallback = PseudoInverseAllocator(platform, parasitic=parasitic)
        self.power_curve = power_curve if power_curve is not None else PowerCurve()
        self.dphi_max = p.phi_rate_max * self.dt
        self.tau_scale = np.array([p.J_max, p.J_max, p.J_max * p.d_AG])
        self.J_upper = np.full(3, p.J_max)        # per-jet thrust bound: J_min for a failed jet

        # Linearised eq. (8) from the model, by AD; scaled constraint matrix as one SX expression
        J0 = ca.SX.sym("J0", 3)
        phi0 = ca.SX.sym("phi0", 3)
        tau0 = platform.jet_wrench(J0, phi0)
        inv_ts = ca.DM(np.diag(1.0 / self.tau_scale))
        A_eq = inv_ts @ ca.horzcat(ca.jacobian(tau0, J0) * p.J_max,
                                   ca.jacobian(tau0, phi0) * self.dphi_max,
                                   ca.DM(np.diag(self.tau_scale)))
        A = ca.vertcat(A_eq, ca.horzcat(ca.SX.eye(6), ca.SX.zeros(6, 3)))
        # curvature of the Lagrangian in the scaled angle steps: d2/dxphi^2 of y^T tau / ts
        y = ca.SX.sym("y", 3)
        H_phi, _ = ca.hessian(ca.dot(y, inv_ts @ tau0), phi0)
        h_phi = ca.diag(H_phi) * self.dphi_max**2         # eq. (8) is separable per jet
        self._lin = ca.Function("qp_alloc_lin", [J0, phi0, y], [tau0, A, h_phi])
        # Power proxy: Taylor coefficients of the smooth power curve, by AD
        Jm = ca.MX.sym("J")
        P = self.power_curve.smooth()(Jm)
        dP = ca.jacobian(P, Jm)
        self._power = ca.Function("power_taylor", [Jm], [P, dP, ca.jacobian(dP, Jm)]).map(3)
        P_lo, P_hi = (float(self.power_curve.smooth()(v)) for v in (0.0, p.J_max))
        self.P_ref = max(P_hi - P_lo, 1e-9)
        self._c_min = cfg.curvature_floor * self.P_ref / p.J_max**2

        self._A_sp = A.sparsity()
        P_sp = ca.Sparsity.diag(9)
        # OSQP equilibrates (Ruiz) the data it is set up with and keeps that scaling through
        # every update: set it up at a representative point (half thrust, generic angles), not
        # at idle, where the angle columns are 2000 times smaller than under load
        J_set, phi_set = np.full(3, 0.5 * p.J_max), np.array([0.4, 2.3, 4.4])
        Pv, q = self._cost(J_set, np.zeros(3))
        A0 = np.asarray(self._lin(J_set, phi_set, np.zeros(3))[1].nonzeros())
        l, u = self._bounds(np.zeros(3), np.zeros(3), J_set)
        self.qp = FixedPatternQP(P_sp, self._A_sp, cfg.osqp, Pv, A0, q, l, u)
        self.reset()

    # --- QP data ------------------------------------------------------------------------------
    def _cost(self, J0, h_phi):
        c = self.config
        P, dP, d2P = (np.asarray(v).reshape(3) for v in self._power(J0.reshape(1, 3)))
        curv = np.maximum(d2P, self._c_min)
        Jm = self.params.J_max
        Pdiag = np.concatenate([c.w_power * curv * Jm**2 / self.P_ref,
                                2.0 * c.w_angle + np.maximum(h_phi, 0.0),
                                np.full(3, 2.0 * c.w_slack)])
        q = np.concatenate([c.w_power * dP * Jm / self.P_ref, np.zeros(6)])
        return Pdiag, q

    def _h_floor(self, J0, h_y):
        """Angle curvature: the Lagrangian's with the last multipliers, at least its estimate.

        At a KKT point with the thrust bounds inactive ``y^T dc/dxJ_i = -q_J,i``, and
        ``d2c/dxphi_i^2 = -(dphi_max^2 J0_i / J_max) dc/dxJ_i`` (eq. 8), so the curvature is
        ``dphi_max^2 (J0_i / J_max) q_J,i`` without any multiplier: used as a floor for the
        first step after ``reset`` or a fallback (no multipliers yet) and where the last ones
        are stale.
        """
        q_J = self.config.w_power * self._power_slope(J0) * self.params.J_max / self.P_ref
        return np.maximum(h_y, self.dphi_max**2 * (J0 / self.params.J_max) * q_J)

    def _power_slope(self, J0):
        return np.asarray(self._power(J0.reshape(1, 3))[1]).reshape(3)

    def _bounds(self, tau_des, tau0, J0):
        p = self.params
        rhs = (tau_des - tau0) / self.tau_scale
        l = np.concatenate([rhs, (p.J_min - J0) / p.J_max, -np.ones(3)])
        u = np.concatenate([rhs, (self.J_upper - J0) / p.J_max, np.ones(3)])
        return l, u

    # --- allocator interface ------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the set-points and the warm start."""
        self._J_cmd = None
        self._phi_cmd = None
        self._y = np.zeros(3)
        self.qp.reset_warm_start()
        self.fallback.reset()

    def fail_jet(self, index: int) -> None:
        """Take jet ``index`` (0, 1, 2 for A, B, C) out of service: its thrust bound becomes
        ``J_min`` in the QP (and for the pseudo-inverse fallback's command), so the other two
        jets take its share (a single failure)."""
        index = check_int("jet", index, 0, 2)
        self.J_upper[index] = self.params.J_min

    def setpoint(self, measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The linearisation point ``(J0, phi0)`` and which jets were resynchronised."""
        p = self.params
        J_m = np.clip(np.asarray(measurement.J, float), p.J_min, p.J_max)
        phi_m = np.asarray(measurement.phi, float)
        if self.config.linearize_about == "measured" or self._J_cmd is None:
            return J_m, phi_m.copy(), np.zeros(3, bool)
        resync = np.abs(wrap_to_pi(self._phi_cmd - phi_m)) > self.config.resync_angle
        return (np.where(resync, J_m, self._J_cmd), np.where(resync, phi_m, self._phi_cmd),
                resync)

    def allocate(self, tau_des, measurement) -> tuple[np.ndarray, dict]:
        p = self.params
        tau_des = np.asarray(tau_des, dtype=float).reshape(3)
        J0, phi0, resync = self.setpoint(measurement)
        tau0_dm, A_dm, h_dm = self._lin(J0, phi0, self._y)
        tau0 = np.asarray(tau0_dm).reshape(3)
        Pv, q = self._cost(J0, self._h_floor(J0, np.asarray(h_dm).reshape(3)))
        l, u = self._bounds(tau_des, tau0, J0)
        self.qp.update(P=Pv, A=np.asarray(A_dm.nonzeros()), q=q, l=l, u=u)
        z, qinfo = self.qp.solve()
        info = {"allocation": "qp", "tau_des": tau_des, "osqp_status": qinfo["status"],
                "osqp_iter": qinfo["iter"], "osqp_polished": qinfo["polished"],
                "osqp_solve_time_s": qinfo["solve_time_s"],
                "osqp_wall_time_s": qinfo["wall_time_s"], "resync": resync}
        if qinfo["solved"]:
            # polishing makes the bounds exact; the clip only removes solver round-off
            J_cmd = np.clip(J0 + z[0:3] * p.J_max, p.J_min, self.J_upper)
            phi_cmd = phi0 + np.clip(z[3:6], -1.0, 1.0) * self.dphi_max
            self._y = qinfo["y"][0:3]
            info.update(fallback=False, status=Status.OK, angle_curvature=Pv[3:6],
                        slack=z[6:9] * self.tau_scale)
        else:
            u_pinv, finfo = self.fallback.allocate(tau_des, measurement)
            J_cmd = u_pinv[:3]
            phi_cmd = phi0 + wrap_to_pi(u_pinv[3:] - phi0)      # continuous, as the plant turns
            info.update(fallback=True, status=Status.FALLBACK, reason=qp_reason(qinfo),
                        slack=np.full(3, np.nan), parasitic_factor=finfo["parasitic_factor"])
        # a failed jet stays at J_min, also where the pinv fallback allocated this step
        J_cmd = np.where(self.J_upper < p.J_max, self.J_upper, J_cmd)
        self._J_cmd = np.clip(J_cmd, p.J_min, p.J_max)
        self._phi_cmd = phi_cmd
        tau_alloc = np.asarray(self.platform.jet_wrench(self._J_cmd, phi_cmd)).reshape(3)
        info.update(J_alloc=J_cmd, tau_alloc=tau_alloc, saturated=J_cmd >= p.J_max * (1 - 1e-9),
                    power_proxy_W=float(np.sum(self.power_curve.power(J_cmd))))
        return np.concatenate([J_cmd, phi_cmd]), info
