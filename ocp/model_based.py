"""The model-based wrench of eq. (77), shared by the MB-PID and the Laguerre MPC.

``tau_c,des = M R^-1 f_fb - M R^-1 R_dot R^-1 eta_dot - q``: with it the plant (5) becomes the
double integrator ``eta_ddot = f_fb - R M^-1 q_dist`` of eq. (78). ``R_dot`` comes from CasADi's
automatic differentiation of the model's R(psi); ``q`` is the model's calm-water Morison wrench at
``nu = R^-1 eta_dot``. :meth:`ModelBasedWrench.command` composes it with a CasADi allocation
(the pseudo-inverse one) into one Function: the controller's command in one call per period.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import Platform
from model.numeric import NumericFunction


def model_based_wrench_function(platform: Platform) -> ca.Function:
    """CasADi Function ``(eta, eta_dot, f_fb) -> tau_des`` of eq. (77)."""
    eta = ca.SX.sym("eta", 3)
    eta_dot = ca.SX.sym("eta_dot", 3)
    f_fb = ca.SX.sym("f_fb", 3)
    R = platform.R(eta[2])
    R_dot = ca.jacobian(ca.vec(R), eta[2]) * eta_dot[2]       # dR/dpsi * psi_dot, by AD
    R_dot = ca.reshape(R_dot, 3, 3)
    R_inv = R.T                                                # R is orthogonal
    M = ca.DM(platform.M)
    nu = R_inv @ eta_dot
    tau = M @ R_inv @ f_fb - M @ R_inv @ R_dot @ R_inv @ eta_dot - platform.q(nu)
    return ca.Function("model_based_wrench", [eta, eta_dot, f_fb], [tau],
                       ["eta", "eta_dot", "f_fb"], ["tau_des"])


class ModelBasedWrench:
    """Callable NumPy wrapper of :func:`model_based_wrench_function`, evaluated through its
    buffer (:class:`model.numeric.NumericFunction`: bit-identical, a tenth of the call cost)."""

    def __init__(self, platform: Platform):
        self.function = model_based_wrench_function(platform)
        self._numeric = NumericFunction(self.function)
        self._command = (None, None)        # (allocator, the composed Function or None)

    def __call__(self, eta, eta_dot, f_fb) -> np.ndarray:
        return self._numeric(eta, eta_dot, f_fb)

    def command(self, eta, eta_dot, f_fb, allocator, measurement) -> tuple[np.ndarray, dict]:
        """Eq. (77), then ``allocator.allocate``: the command and the allocator's info.

        An allocator whose allocation is a CasADi Function (``allocator.function``, with
        ``allocator.evaluated`` turning its outputs into ``(command, info)``: the pseudo-inverse
        one, :class:`ocp.allocation.PseudoInverseAllocator`) is composed with the wrench into
        one Function, evaluated in one call per control period: the same operations as the two
        calls. Another allocator (the QP) gets the wrench.
        """
        owner, composed = self._command
        if owner is not allocator:          # built on first use (an allocator may be swapped)
            composed = self._composed(allocator)
            self._command = (allocator, composed)
        if composed is None:
            return allocator.allocate(self(eta, eta_dot, f_fb), measurement)
        tau, *allocated = composed(eta, eta_dot, f_fb, measurement.phi)
        return allocator.evaluated(tau, *allocated)

    def _composed(self, allocator) -> NumericFunction | None:
        alloc = getattr(allocator, "function", None)
        if not (isinstance(alloc, ca.Function) and callable(getattr(allocator, "evaluated", None))):
            return None
        eta, eta_dot, f_fb = (ca.SX.sym(n, 3) for n in ("eta", "eta_dot", "f_fb"))
        phi = ca.SX.sym("phi", 3)
        tau = self.function(eta, eta_dot, f_fb)
        return NumericFunction(ca.Function(
            "model_based_command", [eta, eta_dot, f_fb, phi], [tau, *alloc(tau, phi)],
            ["eta", "eta_dot", "f_fb", "phi"], ["tau_des", *alloc.name_out()]))
