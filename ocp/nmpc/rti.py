"""The NMPC's real-time iteration on the structured QP (``NMPCConfig.mode="rti"``).

Per control step a full SQP step from the shifted previous solution: the exact Lagrangian
Hessian and the constraint Jacobian at the guess (one evaluation of the sqpmethod's
``nlp_jac_fg`` and ``nlp_hess_l``, the stage-wise ones of :mod:`ocp.nmpc.stagewise`: a generated step
takes 1.4 instead of 2.6 ms at the median on Task A's sea run with them), one QP solved by hpipm
on the OCP's stage structure (:meth:`ocp.nmpc.multiple_shooting.StageLayout.hpipm_options`), the QP's
multipliers as the next ones (:func:`ocp.nmpc.multiple_shooting.rti_step`). The NMPC
(:meth:`ocp.nmpc.NMPC.step`) accepts the plan when it violates the constraints by at most
``rti_accept_violation``, else takes a further step from it (up to ``real_time_iterations``). A
QP that hpipm does not solve raises (in memory, with ``error_on_fail``, as in the generated C,
which always does); the NMPC then tries the same step once more without the multipliers (the
cost's convex Hessian), and after that runs the converged ``cold_start_solver`` (fatrop) as the
rescue, which also solves the first step.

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

import numpy as np

from . import multiple_shooting as ms

__all__ = ["HPIPM_MAX_ITER", "evaluate", "is_rti", "qp_plugin", "rti_solution"]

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


def rti_solution(ocp, sqp, w0, par, lbw, ubw, lam_x0, lam_g0) -> dict:
    """One full SQP step of ``ocp`` (an :class:`ocp.nmpc.problem.NMPCProblem`) on hpipm, symbolic:
    ``{"x", "lam_x", "lam_g", "f"}`` like an nlpsol's outputs."""
    data = ms.rti_qp_data(sqp, w0, par, lam_g0)
    plugin = qp_plugin(ocp.config)
    opts = (ocp.hpipm_options(ocp.config.hpipm_mode, HPIPM_MAX_ITER, error_on_fail=True)
            if plugin == "hpipm" else dict(ms.QRQP_OPTIONS, max_iter=100))
    conic = ms.rti_conic(f"nmpc_rti_{plugin}", plugin, data, opts)
    w, lam_x, lam_g = ms.rti_step(conic, data, w0, lbw, ubw, ocp.lbg, ocp.ubg, lam_x0, lam_g0)
    return {"x": w, "lam_x": lam_x, "lam_g": lam_g, "f": ocp.f_fn(w, par)}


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
