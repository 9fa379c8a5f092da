"""The NMPC problem's scaling and the names of its Function's inputs and outputs: the contract
between the problem (:mod:`ocp.nmpc.problem`), its solvers (:mod:`ocp.nmpc.solvers`), the
controller and the generated code."""

from __future__ import annotations

import numpy as np

from model import NU, NX

#: Scale of the state: the NLP's variables are ``z = x / X_SCALE``, O(1) in operation.
X_SCALE = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.01, 1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
#: Scale of the command: ``v = u / U_SCALE``.
U_SCALE = np.array([1e3, 1e3, 1e3, 1.0, 1.0, 1.0])
#: The jets' thrusts and angles among one stage's variables ``(z, v)``, as states (``z[6:12]``)
#: and as commands (``v``): where the bilinear jet forces ``J sin phi`` put the dynamics'
#: curvature that a real-time step needs (``rti_hessian="jets"``).
JET_VARIABLES = tuple(range(6, NX + NU))
NJ = 3          # steady-state thrust target of the jets [N]
NPW = 14        # runtime: q_eta, terminal_eta, q_nu, terminal_nu (3 each), w_travel, travel_smoothing

#: Names of the OCP Function's inputs and outputs (the controller and the generated code use them).
FUNCTION_INPUTS = ("x0", "eta_ref", "d_hat", "w0", "lam_x0", "lam_g0", "pose_weights")
FUNCTION_OUTPUTS = ("w", "lam_x", "lam_g", "u_plan", "x_plan", "cost", "max_violation",
                    "kkt_inf", "J_target")

__all__ = ["FUNCTION_INPUTS", "FUNCTION_OUTPUTS", "JET_VARIABLES", "NJ", "NPW", "U_SCALE", "X_SCALE"]
