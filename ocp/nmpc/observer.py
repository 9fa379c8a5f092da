"""Offset-free estimation for the NMPC: an EKF on the state augmented with a disturbance wrench.

The augmented state is ``z = [x (12), d (3)]`` with ``d = [X, Y, N]`` a wrench in the inertial
frame {I} [N, N, N m] modelled as a random walk. The prediction is the model's
:attr:`model.Platform.smooth_ode` (the same physics as the OCP) integrated by RK4 over one
control period, with ``d`` entering through the wind slot ``w[12:15]`` turned into {B}
(:func:`model.disturbance_w`); its Jacobian comes from CasADi's AD of that same
expression. The measurement is the whole state ``[eta, nu, J, phi]`` (pose from GPS/compass,
velocities estimated by the sensor, thrusts and angles reported by the jets), so the update is
the linear Kalman update, one SX Function as well (:attr:`DisturbanceEKF.update_fn`), so that
the exported C library (:mod:`ocp.nmpc.export`) runs the same operations.

Why {I}: what the controller cannot model — current, mean wind, wave drift — has a direction
fixed in {I} while the platform turns; a random walk in {I} therefore stays (nearly) constant
when the heading changes, whereas a body-frame estimate would have to re-converge after every
turn. Why a wrench and not a current velocity: the wrench is what enters the prediction
linearly (eq. 5), so every residual force — wind, current drag, added mass or drag mismatch —
is absorbed by the same three numbers, and at rest the current's push is exactly a constant
wrench (the drag's velocity dependence only matters while the platform moves).

Offset-free argument: at a steady state of the closed loop the innovation is zero, so the
model with ``d_hat`` reproduces the measured (steady) motion; the OCP, given the same model and
``d_hat``, steers this model to the reference, hence the plant sits at the reference.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from model import ND, NU, NX, Platform, disturbance_w, wrap_angle, wrap_to_pi
from model.integrators import rk4
from model.numeric import NumericFunction

from .config import NMPCConfig

ANGLE_INDEX = (2, 9, 10, 11)   # psi and the jet angles: innovations are wrapped, states unwrapped
#: The EKF's Functions by name: the time update and the measurement update.
EKF_FUNCTIONS = ("ekf_predict", "ekf_update")


def unwrap_like(x, ref) -> np.ndarray:
    """``x`` with its angles (psi, phi_A..C) moved by multiples of 2 pi next to ``ref``
    (:func:`model.wrap_angle`: the same bits as the exported C's)."""
    x = np.array(x, float)
    for i in ANGLE_INDEX:
        x[i] = ref[i] + wrap_angle(float(x[i] - ref[i]))
    return x


class DisturbanceEKF:
    """Extended Kalman filter on ``[x, d]`` (see the module docstring).

    Parameters
    ----------
    platform : model.Platform
        The controller's model.
    dt : float
        Period between two updates [s] (the control period).
    config : NMPCConfig
        Noise settings (``ekf_*`` fields).
    functions : dict, optional
        The two updates' Functions (:meth:`functions` of an EKF of the same platform, period
        and config) instead of building them.

    Attributes
    ----------
    z : numpy.ndarray (15,)
        Present estimate ``[x, d]``.
    P : numpy.ndarray (15, 15)
        Its covariance.
    q_diag : numpy.ndarray (15,)
        The process noise of one period, the diagonal of its covariance (``ekf_*`` settings
        times the period) [m^2 (x, y), rad^2 (psi), m^2/s^2 (u, v), rad^2/s^2 (r), N^2 (J),
        rad^2 (phi), N^2, N^2, N^2 m^2 (d)].
    predict_fn : casadi.Function
        ``(z, P, u, q) -> (z_next, P_next)``, ``q`` the process noise's diagonal: an input,
        not a constant, so that one Function (and its generated C) serves every noise setting,
        such as the studies' tuning search, which scales the disturbance's rate.
    update_fn : casadi.Function
        ``(z, P, y) -> (z_next, P_next)``: the measurement update (:meth:`update`).
    """

    def __init__(self, platform: Platform, dt: float, config: NMPCConfig,
                 functions: dict | None = None):
        self.platform = platform
        self.dt = float(dt)
        self.config = config
        self.nz = NX + ND
        self.R = np.diag(self._measurement_std() ** 2)
        self.H = np.hstack([np.eye(NX), np.zeros((NX, ND))])
        self.d_max = np.asarray(config.ekf_disturbance_max, float)
        self.q_diag = self._process_noise()
        # the same Functions (not rebuilt: 50 ms) where the NMPC's problem has them
        fns = functions if functions is not None else {"ekf_predict": self._predict_function(),
                                                       "ekf_update": self._update_function()}
        self.predict_fn, self.update_fn = fns["ekf_predict"], fns["ekf_update"]
        self._predict = NumericFunction(self.predict_fn)
        self._update = NumericFunction(self.update_fn)
        self.z = np.zeros(self.nz)
        self.P = np.eye(self.nz)

    def functions(self) -> dict:
        """Name -> Function of the two updates (:data:`EKF_FUNCTIONS`): what the NMPC's
        factory generates to C with its solvers."""
        return {"ekf_predict": self.predict_fn, "ekf_update": self.update_fn}

    def use_function(self, name: str, function) -> None:
        """Run the update ``name`` (``"ekf_predict"`` or ``"ekf_update"``) with ``function``
        (the same inputs and outputs, e.g. its generated C loaded by ``casadi.external``)."""
        if name not in EKF_FUNCTIONS:
            raise ValueError(f"name={name!r} is not known; choose one of {EKF_FUNCTIONS}")
        ref = self.functions()[name]
        if (list(function.name_in()) != list(ref.name_in())
                or list(function.name_out()) != list(ref.name_out())):
            raise ValueError(f"function {function.name()!r} has inputs {function.name_in()} "
                             f"and outputs {function.name_out()}; {name} has {ref.name_in()} "
                             f"and {ref.name_out()}")
        if name == "ekf_predict":
            self._predict = NumericFunction(function)
        else:
            self._update = NumericFunction(function)

    def _predict_function(self) -> ca.Function:
        """``(z, P, u, q) -> (z, P)``: the model's RK4 over one period (steps of at most
        0.5 s) and the covariance through its Jacobian, plus the process noise ``diag(q)``."""
        z = ca.SX.sym("z", self.nz)
        u = ca.SX.sym("u", NU)
        q = ca.SX.sym("q", self.nz)
        x, d = z[:NX], z[NX:]
        n = max(1, int(np.ceil(self.dt / 0.5)))       # RK4 steps of <= 0.5 s
        xk = rk4(lambda xx: self.platform.smooth_ode(xx, u, disturbance_w(xx, d)), x, self.dt, n)
        z_next = ca.vertcat(xk, d)
        A = ca.jacobian(z_next, z)
        P = ca.SX.sym("P", self.nz, self.nz)
        P_next = A @ P @ A.T + ca.diag(q)
        return ca.Function("ekf_predict", [z, P, u, q], [z_next, P_next], ["z", "P", "u", "q"],
                           ["z_next", "P_next"])

    def _update_function(self) -> ca.Function:
        """``(z, P, y) -> (z, P)``: the innovation with wrapped angles, the Kalman gain
        ``P H^T S^-1`` (``H = [I 0]``), the disturbance clamped to ``d_max``, the Joseph form
        (stays symmetric positive semidefinite)."""
        z = ca.SX.sym("z", self.nz)
        P = ca.SX.sym("P", self.nz, self.nz)
        y = ca.SX.sym("y", NX)
        innov = [y[i] - z[i] for i in range(NX)]
        for i in ANGLE_INDEX:
            innov[i] = wrap_to_pi(innov[i])
        innov = ca.vertcat(*innov)
        R = ca.DM(self.R)
        K = ca.solve(P[:NX, :NX] + R, P[:NX, :]).T
        zn = z + K @ innov
        dmax = ca.DM(self.d_max)
        zn = ca.vertcat(zn[:NX], ca.fmin(ca.fmax(zn[NX:], -dmax), dmax))
        IKH = ca.DM.eye(self.nz) - K @ ca.DM(self.H)
        Pn = IKH @ P @ IKH.T + K @ R @ K.T
        return ca.Function("ekf_update", [z, P, y], [zn, Pn], ["z", "P", "y"],
                           ["z_next", "P_next"])

    def _process_noise(self) -> np.ndarray:
        """Discrete process covariance for one period, its diagonal: intensities times dt."""
        c = self.config
        pos, psi, vel, rate = c.ekf_process_std
        std = np.concatenate([[pos, pos, psi, vel, vel, rate], np.full(3, 1.0),
                              np.full(3, 1e-4), c.ekf_disturbance_rate])
        return std**2 * self.dt

    def _measurement_std(self) -> np.ndarray:
        pos, psi, vel, rate = self.config.ekf_measurement_std
        return np.concatenate([[pos, pos, psi, vel, vel, rate], np.full(3, 1.0),
                               np.full(3, 1e-3)])

    def reset(self, x0, d0=None) -> None:
        """Start at state ``x0`` with disturbance ``d0`` (default 0) and a wide prior on ``d``."""
        self.z = np.concatenate([np.asarray(x0, float).reshape(NX),
                                 np.zeros(ND) if d0 is None else np.asarray(d0, float)])
        std0 = np.concatenate([self._measurement_std(), 0.5 * self.d_max])
        self.P = np.diag(std0**2)

    @property
    def x(self) -> np.ndarray:
        """State estimate (12,)."""
        return self.z[:NX].copy()

    @property
    def d(self) -> np.ndarray:
        """Disturbance wrench estimate in {I} [N, N, N m] (3,)."""
        return self.z[NX:].copy()

    def update(self, y) -> np.ndarray:
        """Measurement update with the full state ``y`` (12); returns the innovation."""
        y = np.asarray(y, float).reshape(NX)
        innov = y - self.z[:NX]
        for i in ANGLE_INDEX:
            innov[i] = wrap_angle(float(innov[i]))
        z, P = self._update(self.z, self.P, y)              # update_fn
        self.z, self.P = z.reshape(self.nz), P
        return innov

    def predict(self, u) -> None:
        """Time update over one period under the applied command ``u`` (6)."""
        z, P = self._predict(self.z, self.P, np.asarray(u, float).reshape(NU), self.q_diag)
        if np.all(np.isfinite(z)) and np.all(np.isfinite(P)):
            self.z = z
            self.P = 0.5 * (P + P.T)
