"""The backstepping (BS) law of Sec. IV-A, eqs. (12)-(74), with CasADi derivatives, and its settings.

The system under control is the kinematics (14) = (4), the dynamics (15) = (5) without the
disturbance, and the second-order build-up of the jets' wrench, eq. (12):

    tau_c_ddot = -(1/tau1) tau_c_dot - (1/tau2) tau_c + (1/tau3) tau_c,des,     tau_c,des = u_F.

Eq. (16) repeats tau1 three times; (12) with tau1, tau2, tau3 is meant (docs/architecture.md). The paper's
first-order form (17) carries sign slips relative to (12) (it has ``- (1/tau1) tau_c,des``); from
(12) with ``p = tau_c_dot`` (18) we use

    tau_c_dot = p,    p_dot = -(1/tau1) p - (1/tau2) tau_c + (1/tau3) u_F,

so that (42) reads ``z_p_dot = -(1/tau1) p - (1/tau2) tau_c + (1/tau3) u_F - p_des_dot`` and
the inputs (45), (68) are ``u_F = tau3 (-rho3 z_F + p/tau1 + tau_c/tau2 + p_des_dot - c_p z_p)``.
The wrench is not measured: ``(tau_c, p)`` is the state of the model (12) integrated inside the
controller (exact zero-order-hold discretisation), driven by the controller's own command.

Recursive design, x/y (body frame of the platform, R2 = R(psi)[0:2, 0:2]):

* (22) ``[u_e,des, v_e,des] = -(k + k1) R2^T [x_e, y_e]``;
* (33) ``F_des = -q_xy + m11 (nu_R_dot + alpha_uv_dot - rho1 R2^T e_xy - C_uv z_uv)``;
* (39) ``p_des = F_des_dot - rho2 z_uv - C_F z_F``;
* (45) ``u_F = tau3 (-rho3 z_F + p/tau1 + F/tau2 + p_des_dot - C_p z_p)``;

yaw: (48) ``r_e,des = -c_psi psi_e``, (56) ``M_z,des = -q_z + m33 (r_R_dot + r_e,des_dot -
rho1 psi_e - c_r z_r)``, (62) ``p_z,des = M_z,des_dot - rho2 z_r - c_Mz z_Mz``, (68) ``u_Mz``.
Each virtual control is written once as a CasADi expression of the extended state
``X = [eta, nu, tau_c, p]`` and the reference jet; every time derivative (``alpha_dot``,
``F_des_dot``, ``p_des_dot``, ``nu_R_dot``, ...) is a Jacobian-times-vector (``casadi.jtimes``)
along the nominal extended dynamics ``[R nu, M^-1 (q(nu) + tau_c), p, .]`` and the reference's own
derivatives. With ``derivatives="paper"`` the angular rate of the platform frame is neglected in
those derivatives (the rotation R2(psi) is frozen), which reproduces the approximation (24)
exactly for the first step and extends it consistently to the later ones.

Lyapunov weights (a deviation, see below). The paper's V_f = 1/2 |w|^2 (70) adds m^2, (m/s)^2,
N^2 and (N/s)^2, which fixes the cross-couplings of (74) at ``rho1 = 1 s^-2``, ``rho2 = 1/m11`` and
``rho3 = 1 s^-2`` in SI units. Cancelling ``rho1 = 1 s^-2`` forces a position stiffness of at least
``m11 * 1 s^-2`` = 659 kN/m, so 9 cm of error already asks for the jets' whole 60 kN; measured,
the jets then sit on J_max 99.6-100 % of every task and E is 28 times that of the shipped tuning.
We therefore keep the design with the *weighted* ``V_f = 1/2 sum (w_i / s_i)^2``, the scales
``s_i`` given per chain as ``scales_xy = (L, V, F, P)`` [m, m/s, N, N/s] and ``scales_psi``
[rad, rad/s, N m, N m/s]. Then ``rho1 = (V/L)^2``, ``rho2 = (F/V)^2 / m11``, ``rho3 = (P/F)^2``
(:meth:`BacksteppingConfig.couplings`); all scales 1 is the paper's (70) exactly
(``--set scales_xy=1,1,1,1 --set scales_psi=1,1,1,1``). In the scaled errors ``w_i / s_i`` the
matrix A of (74) is ``-diag(gains) + skew`` (coupling rates ``(V/L, F/(m11 V), P/F)``), hence
Hurwitz for every positive gain and every heading, with every real part <= -min(gain) (71).

Reference (Sec. V, :mod:`ocp.classical.reference`): Task A the quintic from the problem's start to its
target, Task B the constant target (the paper's "psi_R = 5 deg" is read as the start heading).
The law needs the reference's derivatives up to the fourth (``p_des_dot``); the quintic's jerk
jumps at its ends, so u_F (and z_p, z_pz) jump there once.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from model import Platform
from model.validation import check_choice, check_positive, check_vector

from ..allocation import ALLOCATIONS
from ..interface import check_dt
from .reference import DEFAULT_DURATION

#: Reference jet columns the law uses: pose and derivatives 1..4 (p_des_dot needs the fourth).
REF_COLUMNS = 5
#: Order of the error vector w of (70) / (74).
ERROR_NAMES = ("x_e", "y_e", "psi_e", "z_u", "z_v", "z_r", "z_Fx", "z_Fy", "z_Mz",
               "z_px", "z_py", "z_pz")
GAIN_NAMES = ("k", "k1", "c_u", "c_v", "c_psi", "c_r", "c_Fx", "c_Fy", "c_Mz",
              "c_px", "c_py", "c_pz")


@dataclass(frozen=True)
class BacksteppingConfig:
    """Settings of the backstepping controller (Sec. IV-A).

    Attributes
    ----------
    k, k1 : float
        Gains of (22) [1/s]; x/y errors converge at ``k + k1`` in (23), k1 also bounds the
        residual ``|delta|^2 / 4 k1`` of (26).
    c_u, c_v : float
        Surge/sway velocity-error gains of (33) [1/s].
    c_psi, c_r : float
        Heading gain of (48) and yaw-rate-error gain of (56) [1/s].
    c_Fx, c_Fy, c_Mz : float
        Wrench-error gains of (39), (62) [1/s].
    c_px, c_py, c_pz : float
        Wrench-rate-error gains of (45), (68) [1/s].
    tau1, tau2, tau3 : float
        Coefficients of the wrench model (12) [s]: ``1/tau1`` multiplies the wrench rate,
        ``1/tau2`` the wrench and ``1/tau3`` the command. (The paper calls all three time
        constants; dimensionally tau2 and tau3 are in s^2. Paper: 50 each.)
    scales_xy : tuple of 4 float
        Lyapunov scales (L [m], V [m/s], F [N], P [N/s]) of ``(x_e, y_e)``, ``z_u, z_v``,
        ``z_Fx, z_Fy`` and ``z_px, z_py`` in ``V_f = 1/2 sum (w_i / s_i)^2``; all 1 is the
        paper's (70).
    scales_psi : tuple of 4 float
        Same for ``psi_e`` [rad], ``z_r`` [rad/s], ``z_Mz`` [N m], ``z_pz`` [N m/s].
    derivatives : {"ad", "paper"}
        Time derivatives of the virtual controls: exact by CasADi AD along the nominal
        dynamics, or with the platform's angular rate neglected as in (24).
    reference : {"auto", "quintic", "constant"}
        Reference of Sec. V (see :func:`ocp.classical.reference.make_reference`): ``"auto"`` is the
        quintic when the task moves the platform (Task A), the constant target otherwise
        (Task B).
    reference_duration : float
        Duration T_R of the quintic [s].
    model_input : {"saturated", "raw"}
        What drives the controller's model (12): ``"raw"`` the law's output u_F as printed in
        (13); ``"saturated"`` the wrench the jets can give for it (pseudo-inverse allocation
        with each jet capped at J_max), so that the model does not wind up beyond the jets'
        capacity. Identical while u_F is feasible.
    dt : float
        Control period [s].
    parasitic : bool
        Parasitic-thrust reduction of eq. (11) in the allocation (Fig. 7).
    allocation : str
        Allocation scheme: ``"pinv"`` or ``"qp"`` (:data:`ocp.allocation.ALLOCATIONS`; with
        ``"qp"``, ``model_input="saturated"`` still uses the pseudo-inverse capped estimate).

    Notes
    -----
    Tuning, the same for Task A and B (:data:`TASK_DEFAULTS` holds no override). Measured with
    ``vereniki run --task {A,B} --controller bs [--current 0.5] [--no-parasitic]`` and
    ``--set aggressiveness=S``; the requirement: end inside the 5 m circle at 0 +- 10 deg with
    the jets off their 20 kN bound, calm and against a constant 0.5 m/s current.

    * Structure: in each chain every gain and every coupling rate equals one rate omega
      (``k + k1 = c_u = c_F = c_p = V/L = F/(m11 V) = P/F = omega``), so that A of (74) is
      ``-omega I + skew`` per chain: eigenvalues ``-omega (1 +- 1.618 i)`` and
      ``-omega (1 +- 0.618 i)`` (damping 0.53 and 0.85); ``k = k1`` (the paper's split of (26)).
    * x/y: omega = 0.1 1/s. The static stiffness is then about 3.7 kN/m: a 0.5 m/s current
      (8.9 kN of drag) holds the platform 2.4 m off the target in Task B and 1.7 m per axis in
      Task A, inside the circle with margin. The instantaneous gains of u_F grow like omega^4
      times tau3 (the model (12) with 50 s asks ``u_F ~ tau_c + 50 tau_c_dot + 50 tau_c_ddot``):
      at omega = 0.15 the jets, slewing from 0 deg at the start, chase their own rotations for
      40 s when the parasitic reduction is off.
    * Yaw: omega_psi = 0.055 1/s (0.55 omega). The jets' yaw authority, ~1.4 MN m for
      m33 = 3.2e8 kg m^2 (4.4e-3 rad/s^2), is far below their 0.09 m/s^2 in translation, and the
      first yaw command grows like omega_psi^4: Task B's 5 deg start asks for 0.06 MN m at 0.055,
      0.69 MN m (half the jets' torque) at 0.1 and 3.5 MN m (jets on their bound) at 0.15. At
      0.055 the heading never competes with the station keeping; it ends within 1 deg.
    * tau1 = tau2 = tau3 = 50 s as in the paper. Robust range measured over aggressiveness
      0.5-1.75 (Task A calm, A and B with 0.5 m/s, parasitic on and off): every run is off the
      thrust bound for 0.5-1.25; at 1.5 Task A calm without the parasitic reduction is on it 5 %
      of the time (79 % at 1.75); below 0.75 the current pushes the platform out of the circle
      (9.6 m at 0.5: no integral action in BS). With tau = 10 s the whole range 0.5-1.5 stays off
      the bound with the same E, G: the knob for a more aggressive BS.
    * In the realistic sea with the GPS/compass sensor (the CLI's default; seed 0, also seeds 1,
      2 and plant mass x1.5, x1.9) the shipped tuning stays off the bound, ends in the circle
      (2.4 m off in Task A, 2.5 m in Task B, d_max 3.5 m); it tolerates aggressiveness 0.75-1.1
      there, at 1.25 the jets chatter on 20 kN for 54-91 % of the time (the filter's ~4 s lag on
      top of the model's lead). With tau = 10 s the sea runs are clean up to aggressiveness 2
      (Task B d_max 3.2 m at 1, 2.3 m at 1.25, 1.2 m at 2).
    * Reference duration 150 s (:data:`ocp.classical.reference.DEFAULT_DURATION`): the quintic asks for
      at most 46 % of the jets' 60 kN against a 1 kn current.
    * ``model_input="saturated"``: with the paper's unit scales, ``"raw"`` winds the model up
      beyond the jets and the platform is lost (Task A calm ends 51 m away).
    """

    k: float = 0.05
    k1: float = 0.05
    c_u: float = 0.1
    c_v: float = 0.1
    c_psi: float = 0.055
    c_r: float = 0.055
    c_Fx: float = 0.1
    c_Fy: float = 0.1
    c_Mz: float = 0.055
    c_px: float = 0.1
    c_py: float = 0.1
    c_pz: float = 0.055
    tau1: float = 50.0
    tau2: float = 50.0
    tau3: float = 50.0
    scales_xy: tuple = (1.0, 0.1, 6.6e3, 660.0)
    scales_psi: tuple = (1.0, 0.055, 9.6e5, 5.28e4)
    derivatives: str = "ad"
    reference: str = "auto"
    reference_duration: float = DEFAULT_DURATION
    model_input: str = "saturated"
    dt: float = 0.1
    parasitic: bool = True
    allocation: str = "pinv"

    def __post_init__(self) -> None:
        for name in GAIN_NAMES:
            check_positive(name, getattr(self, name), " 1/s")
        for name in ("tau1", "tau2", "tau3"):
            check_positive(name, getattr(self, name), " s")
        for name in ("scales_xy", "scales_psi"):
            v = check_vector(name, getattr(self, name), 4)
            if np.any(v <= 0):
                raise ValueError(f"{name}={v.tolist()} is not allowed; every scale must be > 0")
            object.__setattr__(self, name, tuple(float(s) for s in v))
        check_choice("derivatives", self.derivatives, ("ad", "paper"))
        check_choice("reference", self.reference, ("auto", "quintic", "constant"))
        check_positive("reference_duration", self.reference_duration, " s")
        check_choice("model_input", self.model_input, ("saturated", "raw"))
        check_dt(self.dt)
        check_choice("allocation", self.allocation, ALLOCATIONS)

    # --- derived ------------------------------------------------------------------------------
    def gains(self) -> dict:
        """The twelve gains by name."""
        return {n: getattr(self, n) for n in GAIN_NAMES}

    def couplings(self, m11: float, m33: float) -> dict:
        """Cross-coupling factors of the weighted design.

        ``rho1`` [1/s^2] multiplies ``R2^T e`` in (33) (``psi_e`` in (56)), ``rho2`` multiplies
        ``z_uv`` in (39) (``z_r`` in (62)), ``rho3`` [1/s^2] multiplies ``z_F`` in (45) (``z_Mz``
        in (68)). Paper (all scales 1): ``(1, 1/m11, 1)`` and ``(1, 1/m33, 1)``.
        """
        out = {}
        for chain, (L, V, F, P), m in (("xy", self.scales_xy, m11), ("psi", self.scales_psi, m33)):
            out[chain] = {"rho1": (V / L) ** 2, "rho2": (F / V) ** 2 / m, "rho3": (P / F) ** 2}
        return out

    def coupling_rates(self, m11: float, m33: float) -> dict:
        """Skew coupling rates of A in the scaled errors [1/s]: ``(V/L, F/(m V), P/F)``."""
        out = {}
        for chain, (L, V, F, P), m in (("xy", self.scales_xy, m11), ("psi", self.scales_psi, m33)):
            out[chain] = (V / L, F / (m * V), P / F)
        return out

    def weights(self) -> np.ndarray:
        """Diagonal of the weight matrix of ``V_f = 1/2 w^T diag(weights) w`` in ERROR_NAMES order."""
        L, V, F, P = self.scales_xy
        Lp, Vp, Fp, Pp = self.scales_psi
        s = np.array([L, L, Lp, V, V, Vp, F, F, Fp, P, P, Pp])
        return 1.0 / s**2

    def scaled(self, scale: float) -> BacksteppingConfig:
        """Copy whose closed-loop error dynamics (74) run ``scale`` times faster.

        Every gain (k, k1, c_*) is multiplied by ``scale`` and the scales are changed so that the
        coupling rates ``(V/L, F/(m V), P/F)`` are too (``V *= s, F *= s^2, P *= s^3``): the
        eigenvalues of A in (74) are exactly ``scale`` times the unscaled ones. The wrench model
        and the reference are not changed.
        """
        s = check_positive("aggressiveness", scale)
        kw = {n: getattr(self, n) * s for n in GAIN_NAMES}
        for name in ("scales_xy", "scales_psi"):
            L, V, F, P = getattr(self, name)
            kw[name] = (L, V * s, F * s**2, P * s**3)
        return dataclasses.replace(self, **kw)


# --- the control law as CasADi expressions ----------------------------------------------------

def _rot2(psi):
    c, s = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


class BacksteppingLaw:
    """The control law (22)-(68) as CasADi Functions.

    Parameters
    ----------
    platform : model.Platform
        Nominal model: M and the calm-water wrench ``q`` (eq. 3).
    config : BacksteppingConfig

    Attributes
    ----------
    law : casadi.Function
        ``(X, ref) -> (u_F, w)``: the command u_F = tau_c,des (3) of (45), (68) and the error
        vector w (12) of (70), for the extended state ``X = [eta, nu, tau_c, p]`` (12) and the
        reference jet ``ref`` (3 x 5: pose and derivatives 1..4).
    diagnostics : casadi.Function
        ``(X, ref) -> (virtual, virtual_dot, delta, w, u_F)``: the virtual controls
        ``[u_e,des, v_e,des, F_x,des, F_y,des, p_x,des, p_y,des, r_e,des, M_z,des, p_z,des]`` (9),
        their time derivatives as the law uses them (AD, or the paper's approximation), the
        disturbance delta of (21) and w, u_F.
    extended_ode : casadi.Function
        ``(X, tau_c_des) -> X_dot``: the nominal extended model the design assumes (4), (15),
        (12); used by tests and harnesses, not by the controller.
    """

    def __init__(self, platform: Platform, config: BacksteppingConfig):
        self.platform = platform
        self.config = config
        c = config
        m11, m33 = float(platform.M[0, 0]), float(platform.M[2, 2])
        self.m11, self.m33 = m11, m33
        cpl = c.couplings(m11, m33)
        rho_xy, rho_psi = cpl["xy"], cpl["psi"]

        X = ca.SX.sym("X", 12)
        ref = ca.SX.sym("ref", 3, REF_COLUMNS)
        psi_f = ca.SX.sym("psi_f")          # angle of the body frame's rotation R2
        eta, nu, tau, p = X[0:3], X[3:6], X[6:9], X[9:12]
        M_inv = ca.DM(platform.M_inv)
        q = platform.q(nu)
        R2f = _rot2(psi_f)

        # nominal extended dynamics; p_dot is never needed by a derivative (checked below)
        X_dot = ca.vertcat(R2f @ nu[0:2], nu[2], M_inv @ (q + tau), p, ca.SX.zeros(3))
        ref_dot = ca.horzcat(ref[:, 1:], ca.SX.zeros(3, 1))
        psi_f_dot = nu[2] if c.derivatives == "ad" else ca.SX(0.0)
        z_all = ca.vertcat(X, psi_f, ca.vec(ref))
        z_dot = ca.vertcat(X_dot, psi_f_dot, ca.vec(ref_dot))

        def D(expr):
            """Time derivative of ``expr`` along the nominal dynamics (Jacobian-times-vector)."""
            for sym, what in ((p, "p"), (ref[:, REF_COLUMNS - 1], "the last reference column")):
                if ca.depends_on(expr, sym):
                    raise RuntimeError(f"internal: a differentiated virtual control depends on {what}")
            return ca.jtimes(expr, z_all, z_dot)

        # references: nu_R from (4) inverted, in the reference's own frame
        eta_R, eta_R_dot = ref[:, 0], ref[:, 1]
        nu_R = ca.vertcat(_rot2(eta_R[2]).T @ eta_R_dot[0:2], eta_R_dot[2])
        nu_R_dot = D(nu_R)
        e_xy = eta[0:2] - eta_R[0:2]
        dpsi = eta[2] - eta_R[2]
        psi_e = ca.atan2(ca.sin(dpsi), ca.cos(dpsi))          # heading error wrapped to (-pi, pi]
        nu_e = nu - nu_R

        # --- x/y: (22), (27), (33), (35), (39), (41), (45)
        Kxy = c.k + c.k1
        C_uv = ca.diag(ca.DM([c.c_u, c.c_v]))
        C_F = ca.diag(ca.DM([c.c_Fx, c.c_Fy]))
        C_p = ca.diag(ca.DM([c.c_px, c.c_py]))
        alpha_uv = -Kxy * (R2f.T @ e_xy)                                          # (22)
        alpha_uv_dot = D(alpha_uv)                                                 # (24) exact
        z_uv = nu_e[0:2] - alpha_uv                                                # (27)
        F_des = -q[0:2] + m11 * (nu_R_dot[0:2] + alpha_uv_dot
                                 - rho_xy["rho1"] * (R2f.T @ e_xy) - C_uv @ z_uv)  # (33)
        z_F = tau[0:2] - F_des                                                     # (35)
        F_des_dot = D(F_des)
        p_des = F_des_dot - rho_xy["rho2"] * z_uv - C_F @ z_F                      # (39)
        z_p = p[0:2] - p_des                                                       # (41)
        p_des_dot = D(p_des)
        u_xy = c.tau3 * (-rho_xy["rho3"] * z_F + p[0:2] / c.tau1 + tau[0:2] / c.tau2
                         + p_des_dot - C_p @ z_p)                                 # (45)

        # --- yaw: (48), (50), (56), (57), (62), (63), (68)
        alpha_r = -c.c_psi * psi_e                                                 # (48)
        alpha_r_dot = D(alpha_r)
        z_r = nu_e[2] - alpha_r                                                    # (50)
        M_des = -q[2] + m33 * (nu_R_dot[2] + alpha_r_dot
                               - rho_psi["rho1"] * psi_e - c.c_r * z_r)            # (56)
        z_M = tau[2] - M_des                                                       # (57)
        M_des_dot = D(M_des)
        pz_des = M_des_dot - rho_psi["rho2"] * z_r - c.c_Mz * z_M                  # (62)
        z_pz = p[2] - pz_des                                                       # (63)
        pz_des_dot = D(pz_des)
        u_z = c.tau3 * (-rho_psi["rho3"] * z_M + p[2] / c.tau1 + tau[2] / c.tau2
                        + pz_des_dot - c.c_pz * z_pz)                              # (68)

        u_F = ca.vertcat(u_xy, u_z)
        w = ca.vertcat(e_xy, psi_e, z_uv, z_r, z_F, z_M, z_p, z_pz)
        virtual = ca.vertcat(alpha_uv, F_des, p_des, alpha_r, M_des, pz_des)
        virtual_dot = ca.vertcat(alpha_uv_dot, F_des_dot, p_des_dot, alpha_r_dot, M_des_dot,
                                 pz_des_dot)
        delta = (_rot2(eta[2]) - _rot2(eta_R[2])) @ nu_R[0:2]                      # (21)

        def sub(e):
            return ca.substitute(e, psi_f, eta[2])

        self.law = ca.Function("bs_law", [X, ref], [sub(u_F), sub(w)], ["X", "ref"], ["u_F", "w"])
        self.diagnostics = ca.Function(
            "bs_diagnostics", [X, ref],
            [sub(virtual), sub(virtual_dot), delta, sub(w), sub(u_F)],
            ["X", "ref"], ["virtual", "virtual_dot", "delta", "w", "u_F"])
        u_in = ca.SX.sym("tau_c_des", 3)
        X_dot_full = ca.vertcat(_rot2(eta[2]) @ nu[0:2], nu[2], M_inv @ (q + tau), p,
                                -p / c.tau1 - tau / c.tau2 + u_in / c.tau3)       # (4), (15), (12)
        self.extended_ode = ca.Function("bs_extended_ode", [X, u_in], [X_dot_full],
                                        ["X", "tau_c_des"], ["X_dot"])

    def closed_loop_matrix(self, psi: float = 0.0) -> np.ndarray:
        """A of (74) for heading ``psi`` [rad], in the order of :data:`ERROR_NAMES`.

        Built from the stabilised subsystems (28), (37), (43), (47), (51), (58)/(64), (69) with
        the weighted couplings (:meth:`BacksteppingConfig.couplings`).
        """
        return closed_loop_matrix(self.config, self.m11, self.m33, psi)

    def error_weights(self) -> np.ndarray:
        """Diagonal weights of V_f (70)."""
        return self.config.weights()


def closed_loop_matrix(config: BacksteppingConfig, m11: float, m33: float,
                       psi: float = 0.0) -> np.ndarray:
    """A (12 x 12) of the closed-loop error dynamics ``w_dot = A w + [delta; 0]`` (74).

    Rows, from the stabilised subsystems:

    * (28) ``e_dot = -(k + k1) e + R2(psi) z_uv (+ delta)``
    * (51) ``psi_e_dot = -c_psi psi_e + z_r``
    * (37) ``z_uv_dot = -C_uv z_uv - rho1 R2^T e + z_F / m11``
    * (58) ``z_r_dot = -c_r z_r - rho1' psi_e + z_Mz / m33``
    * (43) ``z_F_dot = -C_F z_F - rho2 z_uv + z_p``;  (64) the same for z_Mz
    * (47) ``z_p_dot = -C_p z_p - rho3 z_F``;  (69) the same for z_pz
    """
    c = config
    cp = c.couplings(m11, m33)
    xy, yz = cp["xy"], cp["psi"]
    g = c.gains()
    A = np.zeros((12, 12))
    cs, sn = math.cos(psi), math.sin(psi)
    R2 = np.array([[cs, -sn], [sn, cs]])
    ix = {n: i for i, n in enumerate(ERROR_NAMES)}
    e, uv, F, pp = [0, 1], [3, 4], [6, 7], [9, 10]
    A[np.ix_(e, e)] = -(c.k + c.k1) * np.eye(2)
    A[np.ix_(e, uv)] = R2
    A[np.ix_(uv, uv)] = -np.diag([g["c_u"], g["c_v"]])
    A[np.ix_(uv, e)] = -xy["rho1"] * R2.T
    A[np.ix_(uv, F)] = np.eye(2) / m11
    A[np.ix_(F, F)] = -np.diag([g["c_Fx"], g["c_Fy"]])
    A[np.ix_(F, uv)] = -xy["rho2"] * np.eye(2)
    A[np.ix_(F, pp)] = np.eye(2)
    A[np.ix_(pp, pp)] = -np.diag([g["c_px"], g["c_py"]])
    A[np.ix_(pp, F)] = -xy["rho3"] * np.eye(2)
    i_psi, i_r, i_M, i_pz = ix["psi_e"], ix["z_r"], ix["z_Mz"], ix["z_pz"]
    A[i_psi, i_psi], A[i_psi, i_r] = -c.c_psi, 1.0
    A[i_r, i_r], A[i_r, i_psi], A[i_r, i_M] = -c.c_r, -yz["rho1"], 1.0 / m33
    A[i_M, i_M], A[i_M, i_r], A[i_M, i_pz] = -c.c_Mz, -yz["rho2"], 1.0
    A[i_pz, i_pz], A[i_pz, i_M] = -c.c_pz, -yz["rho3"]
    return A
