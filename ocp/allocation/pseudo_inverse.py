"""The pseudo-inverse allocation, eqs. (7)-(11): the minimum-norm ``f_c,des = B^+ tau_des``,
resolved per jet into thrust and angle (eq. 9, angle in [0, 2 pi)), with the optional
parasitic-thrust reduction of eq. (11): ``J_des,i <- c_i J_des,i``,
``c_i = exp(-a |phi_des,i - phi_i|)``, the angle difference wrapped to [0, pi]. Written once as a
CasADi Function (:meth:`PseudoInverseAllocator.allocation_function`), evaluated in one call per
step; the MB-PID and the LMPC compose it with the model-based wrench (77)
(:meth:`ocp.model_based.ModelBasedWrench.command`).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from model import Platform, wrap_to_pi
from model.numeric import NumericFunction
from model.validation import check_nonnegative

TWO_PI = 2.0 * math.pi


def mod_2pi(angle):
    """``angle`` modulo 2 pi into [0, 2 pi) as a CasADi expression, with ``numpy.mod``'s rule
    (C's ``fmod``, plus 2 pi where that is negative)."""
    r = ca.fmod(angle, TWO_PI)
    return ca.if_else(r < 0, r + TWO_PI, r)


def parasitic_factor(phi_des, phi, a: float):
    """Eq. (11) as a CasADi expression: ``exp(-a |phi_des - phi|)`` with the difference
    wrapped to [0, pi]."""
    return ca.exp(-a * ca.fabs(wrap_to_pi(phi_des - phi)))


def resolve_jets(f):
    """Eq. (9) as CasADi expressions: the ``[J sin phi, J cos phi]`` pairs ``f`` (6,) ->
    thrusts [N] (3,) and angles in [0, 2 pi) (3,)."""
    f_x, f_y = f[0::2], f[1::2]
    return ca.hypot(f_x, f_y), mod_2pi(ca.atan2(f_x, f_y))


class PseudoInverseAllocator:
    """Pseudo-inverse allocation with optional parasitic-thrust reduction (Sec. II-C, III).

    Parameters
    ----------
    platform : model.Platform
        Supplies the allocation matrix B of eq. (8) and the jet limits.
    parasitic : bool
        Apply the factor of eq. (11).
    a : float, optional
        Exponent of eq. (11) [1/rad], default the platform's ``a_parasitic`` (0.735).
    hold_below : float, optional
        Allocated thrust [N] below which a jet keeps its present angle; default ``J_min``.
        ``0`` gives the paper's eq. (9) everywhere but for the zero vector.

    Notes
    -----
    Where a jet's allocated thrust is below ``hold_below`` its angle is held at the jet's
    present angle: eq. (9) gives no direction for a zero vector and a noisy one for a tiny
    vector, and turning a jet that barely pushes only wastes its slew time. Measured on calm
    Task B (LMPC, ideal sensor): with ``hold_below = 0`` the idle jets sit on their rate bound
    ~70 % of the time, with ``J_min`` (10 N) ~10 %, with 200 N ~6 % but G doubles (3.7 -> 8.4),
    because small yaw moments are then not produced; hence the default ``J_min``. In a sea
    the share is below 1 % for every value. The commanded thrust is not capped at ``J_max``: the plant clips
    it, as in the paper; ``info["saturated"]`` says where the command exceeded the limit.
    """

    name = "pinv"

    def __init__(self, platform: Platform, parasitic: bool = True, a: float | None = None,
                 hold_below: float | None = None):
        self.platform = platform
        self.params = platform.params
        self.hold_below = check_nonnegative(
            "hold_below", self.params.J_min if hold_below is None else hold_below, " N")
        self.B = platform.B
        self.B_pinv = np.linalg.pinv(self.B)
        self.parasitic = bool(parasitic)
        self.a = check_nonnegative("a", self.params.a_parasitic if a is None else a, " 1/rad")
        #: eqs. (7)-(11) in one Function (:meth:`allocation_function`), evaluated through its buffer
        self.function = self.allocation_function()
        self._numeric = NumericFunction(self.function)

    def allocation_function(self) -> ca.Function:
        """Eqs. (7)-(11) as one CasADi Function ``(tau_des, phi) -> (command, J_alloc,
        parasitic_factor, saturated)`` of the desired wrench and the jets' measured angles
        (``saturated`` 1 where the command exceeds ``J_max``, else 0)."""
        tau_des = ca.SX.sym("tau_des", 3)
        phi = ca.SX.sym("phi", 3)
        J, phi_des = resolve_jets(ca.DM(self.B_pinv) @ tau_des)        # eqs. (7), (9), (10)
        phi_now = mod_2pi(phi)
        phi_des = ca.if_else(J < max(self.hold_below, 1e-9), phi_now, phi_des)
        c = parasitic_factor(phi_des, phi_now, self.a) if self.parasitic else ca.DM.ones(3)
        J_cmd = ca.fmax(c * J, self.params.J_min)
        return ca.Function("pinv_allocation", [tau_des, phi],
                           [ca.vertcat(J_cmd, phi_des), J, c, J_cmd > self.params.J_max],
                           ["tau_des", "phi"],
                           ["command", "J_alloc", "parasitic_factor", "saturated"])

    def reset(self) -> None:
        """Stateless; present for the allocator interface."""

    def allocate(self, tau_des, measurement) -> tuple[np.ndarray, dict]:
        tau_des = np.asarray(tau_des, dtype=float).reshape(3)
        return self.evaluated(tau_des, *self._numeric(tau_des, measurement.phi))

    @staticmethod
    def evaluated(tau_des, command, J, c, saturated) -> tuple[np.ndarray, dict]:
        """``(command, info)`` from the outputs of :attr:`function` (or of a Function that
        ends in it, :meth:`ocp.model_based.ModelBasedWrench.command`)."""
        return command, {"tau_des": tau_des, "J_alloc": J, "parasitic_factor": c,
                         "saturated": saturated != 0.0}
