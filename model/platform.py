"""The platform Vereniki as CasADi expressions: the single source of truth for its physics.

State, command and disturbance layouts (docs/architecture.md):

* ``x = [x, y, psi, u, v, r, J_A, J_B, J_C, phi_A, phi_B, phi_C]`` (12): inertial position [m]
  and heading [rad], body velocities [m/s, rad/s], jet thrusts [N] and angles [rad].
* ``u = [Jdes_A, Jdes_B, Jdes_C, phides_A, phides_B, phides_C]`` (6): jet commands [N, rad].
* ``w`` (15): ``w[0:6]`` the water's velocity at the cylinders A, B, C as
  ``[vx_A, vy_A, vx_B, vy_B, vx_C, vy_C]`` in the inertial frame {I} [m/s] (current plus wave
  orbital velocity); ``w[6:12]`` the water's acceleration at A, B, C, same layout, in {I} [m/s^2];
  ``w[12:15]`` the wind wrench ``[X, Y, N]`` in the body frame {B} [N, N, N m].

Equations: kinematics (4), M nu_dot = q + q_dist + tau_c (5) with M of (6), Morison force per
corner cylinder (2) summed with the moment s x f about G (3), jet wrench (7)-(8), jet lags (1).
As in the paper's eq. (5) there is no Coriolis/centripetal term: the platform turns slowly.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .jets import jet_lag
from .params import VerenikiParams

STATE_NAMES = ("x", "y", "psi", "u", "v", "r", "J_A", "J_B", "J_C", "phi_A", "phi_B", "phi_C")
COMMAND_NAMES = ("Jdes_A", "Jdes_B", "Jdes_C", "phides_A", "phides_B", "phides_C")
DISTURBANCE_NAMES = tuple(
    [f"vwat_{c}_{k}" for k in "ABC" for c in "xy"]
    + [f"awat_{c}_{k}" for k in "ABC" for c in "xy"]
    + ["X_wind", "Y_wind", "N_wind"]
)
NX, NU, NW = 12, 6, 15
JETS = ("A", "B", "C")


def rotation(psi):
    """R(psi) of eq. (4), body -> inertial, for a CasADi or float heading."""
    c, s = ca.cos(psi), ca.sin(psi)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


class Platform:
    """CasADi model of Vereniki built from :class:`VerenikiParams`.

    Every controller, the NMPC, the observer and the simulator take their physics from an
    instance of this class; nothing else in the package writes these equations.

    Attributes (all :class:`casadi.Function` unless noted)
    ----------------------------------------------------
    ode : (x, u, w) -> xdot
        The plant: jets with hard limits (thrust clipped to [J_min, J_max], angle rate
        saturated, shortest-way rotation).
    nominal_ode : (x, u) -> xdot
        ``ode`` in calm water (w = 0).
    smooth_ode : (x, u, w) -> xdot
        Same physics with the plain linear jet lags and unwrapped angles (no clipping): for
        optimisers that impose the jet limits as constraints.
    morison : (nu, vwat_b, awat_b) -> (tau, f)
        Eq. (2)-(3): the hydrodynamic wrench about G (3) and the per-corner forces (2, 3) for
        body velocities ``nu`` and the water's velocity and acceleration at the corners in {B}
        (each 2x3, one column per corner).
    q : (nu) -> q
        Eq. (3): the velocity-dependent hydrodynamic wrench in calm water.
    jet_wrench : (J, phi) -> tau
        Eqs. (7)-(8): the wrench of the jets about G.
    R : (psi) -> R
        Eq. (4).
    eta_ddot : (x, xdot) -> eta_ddot
        Inertial acceleration d/dt (R nu) along a state derivative (by AD).
    params : VerenikiParams (not a Function)
    M, M_inv, B : numpy.ndarray (not Functions)
        Mass matrix (6), its inverse, and the allocation matrix B (3x6) of eq. (8), with
        ``tau = B @ [J_A sin phi_A, J_A cos phi_A, J_B sin phi_B, ...]``.
    """

    @classmethod
    def shared(cls, params: VerenikiParams | None = None) -> Platform:
        """The process's one ``Platform`` of ``params`` (default the paper's), built on first
        use: what the simulator and the studies take per run, instead of building the same
        CasADi expressions again (about 17 ms each time). Treat it as read-only.

        Raises
        ------
        ValueError
            For ``params`` that is not a :class:`VerenikiParams`.
        """
        params = params if params is not None else VerenikiParams()
        if not isinstance(params, VerenikiParams):
            raise ValueError(f"params={params!r} is not allowed; pass a model.VerenikiParams")
        return _shared_platform(cls, params)

    def __init__(self, params: VerenikiParams | None = None):
        self.params = p = params if params is not None else VerenikiParams()
        self.M = p.M
        self.M_inv = np.diag(1.0 / np.diag(self.M))
        pos = p.jet_positions
        self.jet_positions = pos
        # eq. (8): jet i pushes the body with (J sin phi, -J cos phi) at (x_i, y_i).
        cols = []
        for xi, yi in pos:
            cols.append([1.0, 0.0, -yi])           # coefficient of J_i sin(phi_i)
            cols.append([0.0, -1.0, -xi])          # coefficient of J_i cos(phi_i)
        self.B = np.array(cols).T

        psi = ca.SX.sym("psi")
        self.R = ca.Function("R", [psi], [rotation(psi)], ["psi"], ["R"])

        nu = ca.SX.sym("nu", 3)
        vb = ca.SX.sym("vwat_b", 2, 3)
        ab = ca.SX.sym("awat_b", 2, 3)
        tau_h, f_h = self._morison_expr(nu, vb, ab)
        self.morison = ca.Function("morison", [nu, vb, ab], [tau_h, f_h],
                                   ["nu", "vwat_b", "awat_b"], ["tau", "f"])
        q_calm, _ = self._morison_expr(nu, ca.SX.zeros(2, 3), ca.SX.zeros(2, 3))
        self.q = ca.Function("q", [nu], [q_calm], ["nu"], ["q"])

        J = ca.SX.sym("J", 3)
        phi = ca.SX.sym("phi", 3)
        self.jet_wrench = ca.Function("jet_wrench", [J, phi], [self._jet_wrench_expr(J, phi)],
                                      ["J", "phi"], ["tau"])

        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        w = ca.SX.sym("w", NW)
        self.ode = ca.Function("ode", [x, u, w], [self._ode_expr(x, u, w, True)],
                               ["x", "u", "w"], ["xdot"])
        self.smooth_ode = ca.Function("smooth_ode", [x, u, w], [self._ode_expr(x, u, w, False)],
                                      ["x", "u", "w"], ["xdot"])
        xdot = ca.SX.sym("xdot", NX)
        eta_dot = rotation(x[2]) @ x[3:6]
        self.eta_ddot = ca.Function("eta_ddot", [x, xdot], [ca.jtimes(eta_dot, x, xdot)],
                                    ["x", "xdot"], ["eta_ddot"])
        self.nominal_ode = ca.Function("nominal_ode", [x, u],
                                       [self._ode_expr(x, u, ca.SX.zeros(NW), True)],
                                       ["x", "u"], ["xdot"])

    # --- expressions --------------------------------------------------------------------------
    def _morison_expr(self, nu, vwat_b, awat_b):
        """Eq. (2) at each corner and eq. (3): wrench about G."""
        p = self.params
        u, v, r = nu[0], nu[1], nu[2]
        tau = ca.SX.zeros(3)
        forces = []
        for i, (xi, yi) in enumerate(self.jet_positions):
            v_cyl = ca.vertcat(u - r * yi, v + r * xi)          # velocity of corner i in {B}
            v_rel = vwat_b[:, i] - v_cyl
            # sqrt(eps + |v|^2) keeps the drag twice differentiable at zero relative speed
            speed = ca.sqrt(ca.sumsqr(v_rel) + 1e-12)
            f = p.inertia_factor * awat_b[:, i] + p.drag_factor * speed * v_rel
            # The -C_a*rho*V*a_cylinder part of eq. (2) is the added mass in M (eq. 6).
            forces.append(f)
            tau += ca.vertcat(f[0], f[1], xi * f[1] - yi * f[0])
        return tau, ca.horzcat(*forces)

    def _jet_wrench_expr(self, J, phi):
        f = ca.vertcat(*[ca.vertcat(J[i] * ca.sin(phi[i]), J[i] * ca.cos(phi[i]))
                         for i in range(3)])
        return ca.mtimes(ca.DM(self.B), f)

    def _ode_expr(self, x, u, w, limited: bool):
        p = self.params
        eta, nu = x[0:3], x[3:6]
        J, phi = x[6:9], x[9:12]
        Rm = rotation(eta[2])
        Rt2 = Rm[0:2, 0:2].T                                      # {I} -> {B} for plane vectors
        vb = ca.horzcat(*[Rt2 @ w[2 * i:2 * i + 2] for i in range(3)])
        ab = ca.horzcat(*[Rt2 @ w[6 + 2 * i:6 + 2 * i + 2] for i in range(3)])
        tau_h, _ = self._morison_expr(nu, vb, ab)
        tau_c = self._jet_wrench_expr(J, phi)
        nu_dot = ca.DM(self.M_inv) @ (tau_h + w[12:15] + tau_c)
        J_dot, phi_dot = jet_lag(J, phi, u[0:3], u[3:6], p, limited=limited)
        return ca.vertcat(Rm @ nu, nu_dot, J_dot, phi_dot)

    # --- helpers ------------------------------------------------------------------------------
    def initial_state(self, eta, nu=(0.0, 0.0, 0.0), J=None, phi=(0.0, 0.0, 0.0)) -> np.ndarray:
        """A 12-state with jets idling at J_min (unless ``J`` is given) and angles ``phi``."""
        J = np.full(3, self.params.J_min) if J is None else np.asarray(J, float)
        return np.concatenate([np.asarray(eta, float), np.asarray(nu, float), J,
                               np.asarray(phi, float)])


@functools.lru_cache(maxsize=16)
def _shared_platform(cls: type, params: VerenikiParams) -> Platform:
    """:meth:`Platform.shared`'s store: one instance per class and parameter set (frozen, so
    equal parameters are the same model)."""
    return cls(params)
