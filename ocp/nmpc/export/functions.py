"""The CasADi Functions the exported NMPC is made of, and the constants its driver reads.

The solvers are the ones the Python NMPC loads (:meth:`ocp.nmpc.NMPCProblem.solver_specs` in
``mode="rti"``: the real-time step's preparation and feedback, the unsplit real-time step the
feedback falls back on, the converged rescue); around them the pieces the Python controller
evaluates in memory: the steady-state target, the cost and constraints of the guess check,
the model's interval (the warm start's tail), the EKF's prediction and measurement update
(:attr:`ocp.nmpc.observer.DisturbanceEKF.predict_fn`, ``update_fn``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import ND, NX
from model.validation import check_choice

from ..observer import DisturbanceEKF

__all__ = ["EXPORTED_MODES", "c_array", "check_exportable", "export_functions"]

#: The NMPC modes an export supports: the real-time iteration (the deployable one).
EXPORTED_MODES = ("rti",)


def check_exportable(config) -> None:
    """``ValueError`` naming the setting when ``config`` is not one the export reproduces."""
    check_choice("mode", config.mode, EXPORTED_MODES)
    if config.deadline:
        raise ValueError("deadline=True is not allowed in an export; the exported controller "
                         "is bounded by its iteration limits (measure its time with the replay)")
    if config.rti_feedback != "qp":
        raise ValueError(f"rti_feedback={config.rti_feedback!r} is not allowed in an export; "
                         "the exported driver's feedback solves the QP at the measured state "
                         "(rti_feedback=qp)")
    if not config.codegen:
        raise ValueError("codegen=False is not allowed in an export; its solvers are the "
                         "generated C")
    if config.host_blas:
        raise ValueError(f"host_blas={config.host_blas!r} is not allowed in an export; the "
                         "exported project ships the CasADi wheel's libraries (host_blas='')")


def export_functions(ocp, ekf: DisturbanceEKF | None) -> dict:
    """Role -> (solver name for its compile options, Function), in the driver's order
    (``vn_generated.h``'s ``VN_FUNCTIONS``). Every input and output is dense."""
    specs = ocp.solver_specs()
    cfg = ocp.config
    rescue = cfg.cold_solver
    z = ca.SX.sym("z", NX + ND)
    P = ca.SX.sym("P", NX + ND, NX + ND)
    u = ca.SX.sym("u", 6)
    # without an EKF the driver never calls these two; they keep the library's shape
    q = ca.SX.sym("q", NX + ND)
    predict = ekf.predict_fn if ekf is not None else ca.Function(
        "ekf_predict", [z, P, u, q], [z, P], ["z", "P", "u", "q"], ["z_next", "P_next"])
    update = ekf.update_fn if ekf is not None else ca.Function(
        "ekf_update", [z, P, ca.SX.sym("y", NX)], [z, P], ["z", "P", "y"],
        ["z_next", "P_next"])
    roles = {
        "prepare": ("rti_prepare", specs["rti_prepare"][0]),
        "feedback": ("rti_feedback", specs["rti_feedback"][0]),
        "rti": ("sqp", specs["sqp"][0]),
        "rescue": (rescue, specs[rescue][0]),
        "target": ("target", ocp.target),
        "f": ("f", ocp.f_fn),
        "g": ("g", ocp.g_fn),
        "rk4": ("rk4", ocp.F),
        "ekf_predict": ("ekf_predict", predict),
        "ekf_update": ("ekf_update", update),
    }
    for role, (_, fn) in roles.items():
        for i in range(fn.n_in()):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"{role}: input {fn.name_in(i)} of {fn.name()} is sparse; the "
                                 "driver passes dense arrays")
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"{role}: output {fn.name_out(i)} of {fn.name()} is sparse")
    return roles


def c_array(values) -> str:
    """A C initialiser of doubles that reads back to the same numbers (``repr``; inf as
    INFINITY)."""
    out = []
    for v in np.asarray(values, float).reshape(-1):
        out.append("INFINITY" if v == np.inf else "-INFINITY" if v == -np.inf else repr(float(v)))
    return "{" + ", ".join(out) + "}"
