"""The NMPC's steady-state target: the power-optimal jet thrusts that hold the platform at the
reference heading against the disturbance estimate (offset-free MPC's target problem).

Solved inside the NMPC's OCP Function (:mod:`ocp.nmpc.problem`), so that a generated solver carries it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import ND, Platform

__all__ = ["NREF", "build_target"]

NREF = 3        # reference pose [x_r, y_r, psi_r]


def build_target(platform: Platform, jets_available, P: ca.Function) -> tuple:
    """The target problem's solver and Functions.

    In the jets' Cartesian forces ``c_i = (J_i sin phi_i, J_i cos phi_i)`` the problem
    ``min sum_i P(J_i) + rho |B c - tau_s|^2`` with ``J_i = sqrt(|c_i|^2 + J_min^2)`` is smooth
    and convex (P convex and increasing), so a few Newton steps of sqpmethod from the
    minimum-norm allocation ``c = B^+ tau_s`` solve it; the penalty (rho: 1e4 per kN^2) keeps it
    solvable when the estimate exceeds the jets' capacity. A jet out of service has ``c_i = 0``.
    Result clipped to the thrust bounds.

    Parameters
    ----------
    platform : model.Platform
    jets_available : sequence of bool
        A jet out of service has no force and its thrust at ``J_min``.
    P : casadi.Function
        Thrust [N] -> shaft power [W] (the smooth power curve).

    Returns
    -------
    (solver, target, forces)
        The sqpmethod of the target problem; ``target(eta_ref, d_hat) -> J_target`` (3, N);
        ``forces(eta_ref, d_hat) -> (c, tau)``, the jets' Cartesian forces and the wrench.
    """
    p = platform.params
    c = ca.SX.sym("c", 6)
    tau = ca.SX.sym("tau", 3)
    B = ca.DM(platform.B)
    J = ca.vertcat(*[ca.sqrt(ca.sumsqr(c[2 * i:2 * i + 2]) + p.J_min**2) for i in range(3)])
    cost = sum(P(J[i]) for i in range(3)) / 1e3 + 1e4 * ca.sumsqr((B @ c - tau) / 1e3)
    # scaled variables (kN): every entry O(1)
    cs = ca.SX.sym("cs", 6)
    nlp = {"x": cs, "p": tau, "f": ca.substitute(cost, c, 1e3 * cs)}
    opts = {"print_time": False, "error_on_fail": False, "qpsol": "qrqp",
            "qpsol_options": {"print_iter": False, "print_header": False,
                              "print_info": False, "error_on_fail": False},
            "print_header": False, "print_iteration": False, "print_status": False,
            "max_iter": 30, "tol_pr": 1e-10, "tol_du": 1e-10}
    solver = ca.nlpsol("nmpc_target", "sqpmethod", nlp, opts)
    avail = np.repeat(np.asarray(jets_available, float), 2)
    eta_ref = ca.MX.sym("eta_ref", NREF)
    d_hat = ca.MX.sym("d_hat", ND)
    cp, sp = ca.cos(eta_ref[2]), ca.sin(eta_ref[2])
    # what the jets must give at rest at the reference heading: -d in {B}
    tau_s = -ca.vertcat(cp * d_hat[0] + sp * d_hat[1], -sp * d_hat[0] + cp * d_hat[1],
                        d_hat[2])
    B_av = platform.B * avail[None, :]
    c0 = ca.DM(np.linalg.pinv(B_av)) @ tau_s / 1e3
    lim = ca.DM(np.where(avail > 0, np.inf, 0.0))
    sol = solver(x0=c0, p=tau_s, lbx=-lim, ubx=lim)
    cs_opt = sol["x"] * 1e3
    Jt = ca.vertcat(*[ca.sqrt(ca.sumsqr(cs_opt[2 * i:2 * i + 2]) + p.J_min**2)
                      for i in range(3)])
    J_hi = ca.DM(np.where(jets_available, p.J_max, p.J_min))
    Jt = ca.fmin(ca.fmax(Jt, p.J_min), J_hi)
    target = ca.Function("nmpc_target_thrust", [eta_ref, d_hat], [Jt],
                              ["eta_ref", "d_hat"], ["J_target"])
    forces = ca.Function("nmpc_target_forces", [eta_ref, d_hat], [cs_opt, tau_s],
                                     ["eta_ref", "d_hat"], ["c", "tau"])
    return solver, target, forces
