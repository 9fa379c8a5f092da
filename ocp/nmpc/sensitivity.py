"""The real-time QP's first-order sensitivity: how its first command moves with the state and
the disturbance estimate (``NMPCConfig.rti_feedback="predictor"``).

The real-time step's QP (:func:`ocp.nmpc.rti.feedback_function`) has the initial state
``dz_0`` as an equality and the disturbance estimate ``d_hat`` in its constraint bounds and
gradient. Around one of its solutions, with the active set held, its solution is affine in
both; the first command's slope is the gain ``G`` of ``du_0 = G [dx_0; dd]`` (tangential
predictor, Diehl et al. 2005; the advanced-step controller of Zavala & Biegler 2009). With
it the preparation can solve the QP at the predicted state and the feedback is a product
with ``G``.

How: the QP restricted to its active set is an equality-constrained LQ problem on the OCP's
stages (the Hessian is block diagonal per stage, the gaps' Jacobian ``dz_{k+1} = -D_k
[dz_k; dv_k] + ...``). A box bound or a path constraint counts as active where its
multiplier is at least its slack (an interior point's solution has neither exactly zero).
One backward Riccati recursion over the stages (a ``mapaccum``, so the generated C is one
stage and a loop) carries the cost-to-go ``P`` and its affine part ``p`` in ``dd``; at each
stage the command's step solves the stage's small KKT system with its active command bounds
and path constraints held exactly (``dv = K_k dz + k_k dd``); a state held at a bound (this
OCP has none) by a penalty ``rho``. ``G`` is ``K_0`` and ``k_0`` in physical units. Checked
against finite differences of the QP itself (``tests/ocp/test_nmpc_sensitivity.py``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import ND, NX

from . import rti as nmpc_rti
from .target import NREF

__all__ = ["ACTIVE_PENALTY", "GAIN_INPUTS", "gain_function", "predicted_command"]

#: The penalty that holds a state at an active bound in the sensitivity [scaled cost per
#: scaled unit^2] (the OCP's states have no finite bounds; the commands' and the path
#: constraints' are held exactly).
ACTIVE_PENALTY = 1e6

#: Inputs of the gain Function (:func:`gain_function`).
GAIN_INPUTS = ("qp", "dw", "lam_x", "lam_g", "eta_ref", "d_hat")


def _stage_function(nx: int, nu: int, n_path: int) -> ca.Function:
    """One backward Riccati step of the sensitivity's LQ problem (module docstring): the
    stage's command minimises the stage cost plus the cost-to-go ``1/2 z' P z + z' p dd``
    subject to its active bounds and path constraints, which its small KKT system holds
    exactly (a masked row is the multiplier's ``mu = 0``)."""
    ns = nx + nu
    P, p = ca.SX.sym("P", nx, nx), ca.SX.sym("p", nx, ND)
    Hk, Dk = ca.SX.sym("H", ns, ns), ca.SX.sym("D", nx, ns)
    gd, q = ca.SX.sym("gd", nx, ND), ca.SX.sym("q", ns, ND)
    C, m, mc = ca.SX.sym("C", n_path, ns), ca.SX.sym("m", ns), ca.SX.sym("mc", n_path)
    A, B, c = -Dk[:, :nx], -Dk[:, nx:], -gd          # dz_{k+1} = A dz + B dv + c dd
    Q = Hk[:nx, :nx] + ACTIVE_PENALTY * ca.diag(m[:nx])     # a state held at its bound
    S, R = Hk[nx:, :nx], Hk[nx:, nx:]
    mv = m[nx:]
    PA, Pc_p = ca.mtimes(P, A), ca.mtimes(P, c) + p
    Q_hat = Q + ca.mtimes(A.T, PA)
    S_hat = S + ca.mtimes(B.T, PA)
    R_hat = R + ca.mtimes([B.T, P, B])
    g_v = q[nx:, :] + ca.mtimes(B.T, Pc_p)
    g_z = q[:nx, :] + ca.mtimes(A.T, Pc_p)
    Cz, Cv = C[:, :nx], C[:, nx:]
    Mc, Mv = ca.diag(mc), ca.diag(mv)
    kkt = ca.blockcat([[R_hat, ca.mtimes(Cv.T, Mc), Mv],
                       [ca.mtimes(Mc, Cv), -ca.diag(1 - mc), ca.SX(n_path, nu)],
                       [Mv, ca.SX(nu, n_path), -ca.diag(1 - mv)]])
    rhs = ca.vertcat(ca.horzcat(-S_hat, -g_v),
                     ca.horzcat(-ca.mtimes(Mc, Cz), ca.SX(n_path, ND)),
                     ca.SX(nu, nx + ND))
    sol = ca.solve(kkt, rhs)[:nu, :]
    K, kk = sol[:, :nx], sol[:, nx:]                 # dv = K dz + kk dd
    SK = ca.mtimes(S_hat.T, K)
    P_next = Q_hat + SK + SK.T + ca.mtimes([K.T, R_hat, K])
    p_next = g_z + ca.mtimes(K.T, g_v) + ca.mtimes(S_hat.T + ca.mtimes(K.T, R_hat), kk)
    return ca.Function("nmpc_riccati_stage", [P, p, Hk, Dk, gd, q, C, m, mc],
                       [P_next, p_next, K, kk])


def gain_function(ocp) -> ca.Function:
    """The sensitivity gain of the real-time QP's first command (module docstring).

    ``(qp, dw, lam_x, lam_g, eta_ref, d_hat) -> G`` (``6 x (12 + 3)``): ``qp`` the packed QP of
    :func:`ocp.nmpc.rti.prepare_function`, ``dw`` its solution (the step from the guess),
    ``lam_x`` and ``lam_g`` its multipliers, ``d_hat`` the estimate it was solved at (its
    steady-state target's slope enters the gradient) and ``eta_ref`` the reference; ``G`` in
    physical units: ``du_0 = G [dx_0; dd]`` [N, rad per m, rad, m/s, rad/s, N, N m].
    """
    N, nx, nu = ocp.N, ocp.nx, ocp.nu
    ns, n_path = nx + nu, ocp.n_path
    n_row = nx + n_path
    qp = ca.MX.sym("qp", sum(nmpc_rti.qp_sizes(ocp)))
    dw = ca.MX.sym("dw", ocp.nw)
    lam_x = ca.MX.sym("lam_x", ocp.nw)
    lam_g = ca.MX.sym("lam_g", ocp.ng)
    eta_ref = ca.MX.sym("eta_ref", NREF)
    d_hat = ca.MX.sym("d_hat", ND)
    pieces = nmpc_rti.unpack_qp(ocp, qp)
    H, A, gd = pieces["h"], pieces["a"], pieces["gd"]
    lba, uba, lbx, ubx = (pieces[k] for k in ("lba", "uba", "lbx", "ubx"))
    d_sym = ca.MX.sym("d", ND)
    dJ_dd = ca.Function("dJ_dd", [eta_ref, d_sym],
                        [ca.jacobian(ocp.target(eta_ref, d_sym), d_sym)])(eta_ref, d_hat)
    q = ca.mtimes(pieces["gj"], dJ_dd)      # d(gradient)/dd, nw x 3
    # active where the multiplier is at least the slack (infinite bounds: never)
    x_rest = dw[nx:]
    slack_x = ca.fmin(x_rest - lbx, ubx - x_rest)
    m_x = ca.vertcat(ca.DM.zeros(nx), ca.fabs(lam_x[nx:]) >= slack_x)
    Adw = ca.mtimes(A, dw)
    slack_g = ca.fmin(Adw - lba, uba - Adw)
    m_g = ca.fabs(lam_g) >= slack_g

    stage = _stage_function(nx, nu, n_path)
    cols = {key: [] for key in ("H", "D", "gd", "q", "C", "m", "mc")}
    for k in reversed(range(N)):       # backward: the last stage first
        w_k, g_k = slice(k * ns, (k + 1) * ns), k * n_row
        cols["H"].append(ca.densify(H[w_k, w_k]))
        cols["D"].append(ca.densify(A[g_k:g_k + nx, w_k]))
        cols["gd"].append(gd[g_k:g_k + nx, :])
        cols["q"].append(q[w_k, :])
        cols["C"].append(ca.densify(A[g_k + nx:g_k + n_row, w_k]))
        cols["m"].append(m_x[w_k])
        cols["mc"].append(m_g[g_k + nx:g_k + n_row])
    z_N = slice(N * ns, N * ns + nx)
    P_N = ca.densify(H[z_N, z_N])
    p_N = q[z_N, :]
    sweep = stage.mapaccum("nmpc_riccati", N, 2)
    _, _, K, kk = sweep(P_N, p_N, *(ca.horzcat(*cols[key]) for key in
                                    ("H", "D", "gd", "q", "C", "m", "mc")))
    K0, k0 = K[:, -nx:], kk[:, -ND:]          # the first stage's, computed last
    u_scale = ca.DM(ocp.u_scale)
    G = ca.horzcat(ca.mtimes(ca.diag(u_scale), ca.mtimes(K0, ca.diag(1.0 / ca.DM(ocp.x_scale)))),
                   ca.mtimes(ca.diag(u_scale), k0))
    assert G.shape == (nu, NX + ND)
    return ca.Function("nmpc_rti_gain", [qp, dw, lam_x, lam_g, eta_ref, d_hat], [G],
                       list(GAIN_INPUTS), ["G"])


def predicted_command(u_pred, G, dx, dd) -> np.ndarray:
    """The tangential predictor's command ``u_pred + G [dx; dd]`` (physical units)."""
    return np.asarray(u_pred, float).reshape(-1) + G @ np.concatenate([dx, dd])
