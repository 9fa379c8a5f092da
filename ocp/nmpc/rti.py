"""The NMPC's real-time iteration on the structured QP (``NMPCConfig.mode="rti"``).

Per control step a full SQP step from the shifted previous solution: the Lagrangian Hessian
and the constraint Jacobian at the guess (one evaluation of the stage-wise linearisation,
:func:`ocp.nmpc.stagewise.linearisation`: the values of the sqpmethod's ``nlp_jac_fg`` and
``nlp_hess_l`` in one call; stage by stage a generated step takes 1.4 instead of 2.6 ms at the
median on Task A's sea run; with ``rti_hessian="jets"``, the default, the Hessian keeps the
dynamics' curvature in the jets' thrusts and angles alone, where the bilinear jet forces put
it, and the cost's whole), one QP solved by hpipm
on the OCP's stage structure (:meth:`ocp.nmpc.multiple_shooting.StageLayout.hpipm_options`), the QP's
multipliers as the next ones (:func:`ocp.nmpc.multiple_shooting.rti_step`). The NMPC
(:meth:`ocp.nmpc.NMPC.step`) accepts the plan when it violates the constraints by at most
``rti_accept_violation``, else takes a further step from it (up to ``real_time_iterations``),
and applies the last one while it violates them by at most ``rti_last_violation`` (not in
two steps in a row: the second is rescued, which resets the drifted guess). A
QP that hpipm does not solve raises (in memory, with ``error_on_fail``, as in the generated C,
which always does); the NMPC then tries the same step once more without the multipliers (the
cost's convex Hessian), and after that runs the converged ``cold_start_solver`` (fatrop) as the
rescue, which also solves the first step.

The QP's Hessian carries ``rti_angle_regularisation`` (default 0.3 per rad^2 in the scaled
cost, times the velocity weights relative to the shipped ones, so ``aggressiveness`` s
scales it by s^2 as it does them) on its diagonal at the jets' commanded angles
(:func:`qp_data`): a proximal term that
shortens the angle steps where the exact Hessian is indefinite and leaves the SQP's fixed
points where they are (the gradient and the constraints are the NLP's). Why: without it, after
a swing of the disturbance estimate in the sea, one full step turned an idling jet's planned
angles by up to 15 rad, the linearisation failed there (shooting gaps of up to 0.3 in scaled
velocity, mid-horizon, against ``rti_accept_violation`` 0.01), the further steps diverged or
hpipm failed, and fatrop rescued 2-8 steps of 600 in the sea and 5-6 in the approach (Task
A, sea, GPS, seeds 0-2). With it the same QPs end within 0.005 after one step, no rescue is
left in the sea and 4 remain in the approach (jets turning round at full thrust), which 5 SQP
steps or 200 hpipm iterations do not remove.

The Hessian is indefinite where a jet idles (see :mod:`ocp.nmpc.problem`). hpipm's speed modes
factorise it with the classical Riccati recursion (``square_root_alg=0``, set in the generated
C by the codegen fix-up, :mod:`codegen.fixups`) but not with the square-root one, CasADi's
only choice in memory. Measured on 40 QPs recorded on Task A (calm, the first 40 s, the
approach, 46-68 negative eigenvalues each), each QP generated alone: ``speed_abs`` with
``square_root_alg=0`` solved all 40 (2.1 ms per call), ``speed`` and ``balance`` too (2.3, 2.7
ms), ``robust`` (square root) failed 12 at 100 iterations (28 ms); in memory ``speed_abs``
failed 34 of 40 at 50 iterations. So in memory (``codegen=False``) with
``hpipm_square_root_alg=0`` the QP is CasADi's qrqp instead (:func:`qp_plugin`): the same QP,
solved by the active set the converged SQP uses. Being indefinite, such a QP may have several
KKT points, and qrqp and hpipm do not always find the same one (on recorded steps of an
8-interval horizon one jet's planned thrust differed by up to 2.4 kN), so an in-memory and a
generated real-time NMPC are two controllers of the same design, not one bit for bit; the
generated one is what ``nmpc_rti_match.py`` checks against the converged NMPC. A failed hpipm
QP in memory (``hpipm_square_root_alg=1``) prints CasADi's dump of its inputs to stderr.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import ND, NX

from . import multiple_shooting as ms
from .layout import FUNCTION_OUTPUTS, NJ, NPW
from .sections import CostWeights
from .target import NREF

__all__ = ["FEEDBACK_INPUTS", "HPIPM_MAX_ITER", "PREPARE_INPUTS", "PREPARE_OUTPUTS", "evaluate",
           "feedback_function", "is_rti", "prepare_function", "qp_data", "qp_plugin", "qp_sizes",
           "rti_solution", "unpack_qp"]

#: Inputs and outputs of the preparation Function (:func:`prepare_function`).
PREPARE_INPUTS = ("eta_ref", "d_hat", "J_s", "w0", "lam_g0", "pose_weights")
PREPARE_OUTPUTS = ("qp",)
#: Inputs of the feedback Function (:func:`feedback_function`); its outputs are the OCP
#: Function's (:data:`ocp.nmpc.layout.FUNCTION_OUTPUTS`).
FEEDBACK_INPUTS = ("x0", "d_prepared", "d_hat", "eta_ref", "pose_weights", "J_s", "qp", "w0",
                   "lam_x0", "lam_g0")

#: hpipm's iterations per QP (its speed_abs default of 15 is short for the approach of Task A).
HPIPM_MAX_ITER = 50


def qp_plugin(config) -> str:
    """The QP solver of the sqp solver of ``config``: ``"hpipm"`` where it runs as configured
    (generated C, or ``hpipm_square_root_alg=1``), else ``"qrqp"`` (see the module docstring);
    ``"qrqp"`` with ``qp_solver="qrqp"``."""
    if config.qp_solver != "hpipm":
        return "qrqp"
    return "hpipm" if config.codegen or config.hpipm_square_root_alg == 1 else "qrqp"


def is_rti(config, solver: str, overrides: dict) -> bool:
    """Whether ``solver`` with ``overrides`` is the real-time iteration of ``mode="rti"`` (the
    rescue's cold solves carry overrides; they never are)."""
    return solver == "sqp" and config.mode == "rti" and not overrides


def qp_data(ocp, w0, par, lam_g0) -> dict:
    """The QP of one real-time SQP step (:func:`ocp.nmpc.multiple_shooting.rti_qp_data` on the
    OCP's ``rti_linearisation``), its
    Hessian with ``rti_angle_regularisation`` added on the diagonal at the jets' commanded
    angles, times the velocity weights ``q_nu`` of ``par`` relative to the shipped ones (the
    module docstring); the sparsity stays the sqpmethod's."""
    data = ms.rti_qp_data(ocp.rti_linearisation, w0, par, lam_g0)
    mu = ocp.config.rti_angle_regularisation
    if mu == 0:
        return data
    q_nu = ocp.parameter_parts(par)[3][2]          # runtime input: every scale, one C
    mu = mu * ca.sum1(q_nu) / float(np.sum(CostWeights().q_nu))
    stage = ocp.nx + ocp.nu
    idx = [ocp.nx + k * stage + 3 + j for k in range(ocp.N) for j in range(3)]
    H = data["h"] + ca.MX(ca.Sparsity.triplet(ocp.nw, ocp.nw, idx, idx),
                          ca.repmat(mu, len(idx), 1))
    assert H.sparsity() == data["h"].sparsity()     # the angles' diagonal is in the Hessian's
    return dict(data, h=H)


def rti_solution(ocp, w0, par, lbw, ubw, lam_x0, lam_g0) -> dict:
    """One full SQP step of ``ocp`` (an :class:`ocp.nmpc.problem.NMPCProblem`) on hpipm, symbolic:
    ``{"x", "lam_x", "lam_g", "f"}`` like an nlpsol's outputs."""
    data = qp_data(ocp, w0, par, lam_g0)
    plugin = qp_plugin(ocp.config)
    opts = (ocp.hpipm_options(ocp.config.hpipm_mode, HPIPM_MAX_ITER, error_on_fail=True)
            if plugin == "hpipm" else dict(ms.QRQP_OPTIONS, max_iter=100))
    conic = ms.rti_conic(f"nmpc_rti_{plugin}", plugin, data, opts)
    w, lam_x, lam_g = ms.rti_step(conic, data, w0, lbw, ubw, ocp.lbg, ocp.ubg, lam_x0, lam_g0)
    return {"x": w, "lam_x": lam_x, "lam_g": lam_g, "f": ocp.f_fn(w, par)}


def _qp_parts(ocp):
    """The sparsities of the QP's Hessian and Jacobian (those of the OCP's
    ``rti_linearisation``) and the lengths of the pieces of the packed QP vector, in order:
    the Hessian's and the Jacobian's nonzeros, the gradient, the constraint bounds, the
    variable bounds but those of ``z_0`` (which the feedback sets from the measured state)."""
    lin = ocp.rti_linearisation
    h_sp, a_sp = lin.sparsity_out("hess_gamma_x_x"), lin.sparsity_out("jac_g_x")
    rest = ocp.nw - ocp.nx
    return h_sp, a_sp, (h_sp.nnz(), a_sp.nnz(), ocp.nw, ocp.ng, ocp.ng, rest, rest, ND * ocp.ng,
                        NJ * ocp.nw)


def _gradient_sensitivity(ocp) -> ca.Function:
    """``(w, p) -> d(grad_w f)/dJ_s`` (``nw x 3``): how the cost's gradient moves with the
    steady-state target (its power term's tangent point; the Hessian does not)."""
    w, p = ca.MX.sym("w", ocp.nw), ca.MX.sym("p", ocp.np)
    js = ca.MX.sym("J_s", NJ)
    o = NX + NREF + ND
    grad = ca.gradient(ocp.f_fn(w, ca.vertcat(p[:o], js, p[o + NJ:])), w)
    jac = ca.Function("dgrad_dJ", [w, p, js], [ca.jacobian(grad, js)])
    return ca.Function("nmpc_gradient_sensitivity", [w, p], [jac(w, p, p[o:o + NJ])])


def _gap_sensitivity(ocp) -> ca.Function:
    """``(w, p) -> dg/dd_hat`` (``ng x 3``): how the constraints move with the disturbance
    estimate at fixed variables (only the shooting gaps do)."""
    w, p = ca.MX.sym("w", ocp.nw), ca.MX.sym("p", ocp.np)
    d = ca.MX.sym("d", ND)
    o = NX + NREF
    g = ocp.g_fn(w, ca.vertcat(p[:o], d, p[o + ND:]))
    jac = ca.Function("dg_dd", [w, p, d], [ca.jacobian(g, d)])
    return ca.Function("nmpc_gap_sensitivity", [w, p], [jac(w, p, p[o:o + ND])])


def qp_sizes(ocp) -> tuple[int, ...]:
    """Lengths of the pieces of the packed QP vector of :func:`prepare_function`: Hessian
    nonzeros, Jacobian nonzeros, gradient, lower and upper constraint bounds, lower and upper
    variable bounds of ``w`` without ``z_0``, the constraints' sensitivity to ``d_hat``
    (``ng x 3``, column-major) and the gradient's to ``J_s`` (``nw x 3``)."""
    return _qp_parts(ocp)[2]


def unpack_qp(ocp, qp) -> dict:
    """The pieces of the packed QP vector ``qp`` of :func:`prepare_function` (symbolic):
    ``h`` and ``a`` (the Hessian and the Jacobian, sparse), ``g``, ``lba``, ``uba``, ``lbx``,
    ``ubx`` (``lbx``/``ubx`` of ``w`` but ``z_0``), ``gd`` (``dg/dd_hat``, ``ng x 3``) and
    ``gj`` (``d(grad f)/dJ_s``, ``nw x 3``)."""
    h_sp, a_sp, sizes = _qp_parts(ocp)
    parts, o = [], 0
    for n in sizes:
        parts.append(qp[o:o + n])
        o += n
    h_nz, a_nz, g, lba, uba, lbx, ubx, gd, gj = parts
    return {"h": ca.MX(h_sp, h_nz), "a": ca.MX(a_sp, a_nz), "g": g, "lba": lba, "uba": uba,
            "lbx": lbx, "ubx": ubx, "gd": ca.reshape(gd, ocp.ng, ND),
            "gj": ca.reshape(gj, ocp.nw, NJ)}


def prepare_function(ocp) -> ca.Function:
    """The preparation phase of a real-time step: the QP of one SQP step at the guess ``w0``.

    ``(eta_ref, d_hat, J_s, w0, lam_g0, pose_weights) -> qp``, ``J_s`` the steady-state target
    of ``d_hat`` (the caller has it: the last feedback's ``J_target``): the Lagrangian Hessian at
    the multipliers ``lam_g0``, the constraint Jacobian, the gradient and the bounds of the
    step ``dw`` (constraints ``lbg - g(w0) <= A dw <= ubg - g(w0)``, variables ``lbw - w0 <= dw
    <= ubw - w0``) and the constraints' sensitivity to the disturbance estimate ``dg/dd``,
    packed into one vector of nonzeros (:func:`qp_sizes`).
    Nothing here depends on the measurement: the guess's own initial state ``z_0`` (the
    shifted plan's prediction) is the linearisation point of the first stage, and ``d_hat``
    is the EKF's prediction; the measured state enters the feedback as the bound on ``dz_0``
    (the initial-state constraint), the measurement-updated estimate through ``dg/dd``. The
    OCP's parameter ``x0`` is not read by its cost or constraints; it is set to the guess's.
    """
    eta_ref = ca.MX.sym("eta_ref", NREF)
    d_hat = ca.MX.sym("d_hat", ND)
    w0 = ca.MX.sym("w0", ocp.nw)
    lam_g0 = ca.MX.sym("lam_g0", ocp.ng)
    pw = ca.MX.sym("pose_weights", NPW)
    J_s = ca.MX.sym("J_s", NJ)
    par = ca.vertcat(w0[:NX] * ca.DM(ocp.x_scale), eta_ref, d_hat, J_s, pw)
    data = qp_data(ocp, w0, par, lam_g0)
    lbx, ubx = ca.DM(ocp.lbw) - w0, ca.DM(ocp.ubw) - w0
    qp = ca.vertcat(data["h"].nz[:], data["a"].nz[:], data["g"], ca.DM(ocp.lbg) - data["g0"],
                    ca.DM(ocp.ubg) - data["g0"], lbx[NX:], ubx[NX:],
                    ca.vec(ca.densify(_gap_sensitivity(ocp)(w0, par))),
                    ca.vec(ca.densify(_gradient_sensitivity(ocp)(w0, par))))
    return ca.Function("nmpc_rti_prepare", [eta_ref, d_hat, J_s, w0, lam_g0, pw], [qp],
                       list(PREPARE_INPUTS), list(PREPARE_OUTPUTS))


def feedback_function(ocp) -> ca.Function:
    """The feedback phase of a real-time step: the QP of :func:`prepare_function` with the
    measured initial state, solved (hpipm on the OCP's stages, or qrqp: :func:`qp_plugin`).

    ``(x0, d_prepared, d_hat, eta_ref, pose_weights, J_s, qp, w0, lam_x0, lam_g0)`` (``J_s``
    the prepared ``J_target``) -> the outputs of the OCP Function
    (:data:`ocp.nmpc.layout.FUNCTION_OUTPUTS`). The measured inputs: ``dz_0 = x0 / x_scale -
    z_0``, the initial-state constraint, and the estimate ``d_hat`` after the measurement
    update, whose change from the prepared ``d_prepared`` moves the constraint bounds to first
    order (``lbg - g - dg/dd (d_hat - d_prepared)``), and the steady-state target of it moves
    the gradient to first order (``d(grad f)/dJ_s``); the Jacobian and the Hessian stay at the
    prediction. Out: the new point ``w0 + dw`` with the QP's multipliers, the plan, the cost
    and the constraint violation at the new point with ``d_hat`` (by which the step is
    judged; ``kkt_inf`` NaN as in the unsplit real-time Function).
    """
    x0 = ca.MX.sym("x0", NX)
    d_prep = ca.MX.sym("d_prepared", ND)
    d_hat = ca.MX.sym("d_hat", ND)
    eta_ref = ca.MX.sym("eta_ref", NREF)
    pw = ca.MX.sym("pose_weights", NPW)
    J_s = ca.MX.sym("J_s", NJ)
    qp = ca.MX.sym("qp", sum(qp_sizes(ocp)))
    w0 = ca.MX.sym("w0", ocp.nw)
    lam_x0 = ca.MX.sym("lam_x0", ocp.nw)
    lam_g0 = ca.MX.sym("lam_g0", ocp.ng)
    q = unpack_qp(ocp, qp)
    H, A, lbx, ubx = q["h"], q["a"], q["lbx"], q["ubx"]
    shift = ca.mtimes(q["gd"], d_hat - d_prep)
    lba, uba = q["lba"] - shift, q["uba"] - shift
    J_new = ocp.target(eta_ref, d_hat)        # the target of the updated estimate
    g = q["g"] + ca.mtimes(q["gj"], J_new - J_s)
    dz0 = x0 / ca.DM(ocp.x_scale) - w0[:NX]
    plugin = qp_plugin(ocp.config)
    opts = (ocp.hpipm_options(ocp.config.hpipm_mode, HPIPM_MAX_ITER, error_on_fail=True)
            if plugin == "hpipm" else dict(ms.QRQP_OPTIONS, max_iter=100))
    conic = ms.rti_conic(f"nmpc_rti_{plugin}", plugin, {"h": H, "a": A}, opts)
    q = conic(h=H, g=g, a=A, lba=lba, uba=uba, lbx=ca.vertcat(dz0, lbx),
              ubx=ca.vertcat(dz0, ubx), x0=ca.DM.zeros(ocp.nw), lam_x0=lam_x0, lam_a0=lam_g0)
    w = w0 + q["x"]
    par = ca.vertcat(x0, eta_ref, d_hat, J_new, pw)
    u_plan, x_plan, viol, kkt = ocp.post_rti(x0, eta_ref, d_hat, J_new, pw, w, q["lam_x"],
                                             q["lam_a"])
    outs = [w, q["lam_x"], q["lam_a"], u_plan, x_plan, ocp.f_fn(w, par), viol, kkt, J_new]
    return ca.Function("nmpc_rti_feedback", [x0, d_prep, d_hat, eta_ref, pw, J_s, qp, w0,
                                             lam_x0, lam_g0], outs, list(FEEDBACK_INPUTS),
                       list(FUNCTION_OUTPUTS))


def evaluate(ocp, fn, x0, eta_ref, d_hat, w0, lam_x0=None, lam_g0=None,
             pose_weights=None) -> dict:
    """The in-memory solve of the real-time iteration: its Function ``fn`` evaluated, with the
    outputs of :meth:`ocp.nmpc.problem.NMPCProblem.solve` (``stats=None``: it has none)."""
    pw = ocp.pose_weights if pose_weights is None else pose_weights
    lx = np.zeros(ocp.nw) if lam_x0 is None else lam_x0
    lg = np.zeros(ocp.ng) if lam_g0 is None else lam_g0
    out = ms.outputs_dict(fn(x0, eta_ref, d_hat, w0, lx, lg, pw), fn.name_out())
    out["stats"] = None
    return out
