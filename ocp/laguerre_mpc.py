"""The paper's Laguerre MPC (Sec. IV-B, eqs. (75)-(100)): the reference controller.

Pipeline per control period (Fig. 8):

1. augmented state (80) ``x_aug = [x_dot, y_dot, psi_dot, x_ddot, y_ddot, psi_ddot, x_e, y_e,
   psi_e]`` with the pose errors relative to the target (heading error wrapped to (-pi, pi]);
   velocity and acceleration from the measurement (``derivatives="measurement"``) or by
   differencing the measured pose inside the controller (``"difference"``, the paper's way);
2. ``f_fb_dot = -K_mpc x_aug`` (eqs. (81), (100)), integrated to ``f_fb`` (Wang's velocity
   form: the controller's own integrator gives integral action against constant disturbances);
3. ``tau_des`` from the model-based wrench (77) (:class:`ocp.model_based.ModelBasedWrench`);
4. pseudo-inverse allocation with or without the parasitic-thrust reduction (eq. 11).

``K_mpc`` is computed once, at construction (:class:`LaguerreMPCDesign`), from the augmented
model (80), the Laguerre parameterisation (82)-(83), (94) of ``f_fb_dot``, the exponential data
weighting (84)-(90) and the closed-form prediction integrals (92)-(96) of :mod:`ocp.laguerre`.
The controller knows nothing of the thrust and angle-rate limits: the plant enforces them, and
``info["saturated"]`` says per step which jets were commanded above ``J_max``.

Sign of ``alpha`` (DESIGN.md)
-----------------------------
We keep the paper's formulas literally: the cost (84) weights the prediction by
``exp(-2 alpha tau)`` and the design model is ``A_alpha = A - alpha I`` (89). Then

* ``alpha > 0`` (what the text of Sec. IV-B-4/7 asks for: "positive enough so that all
  eigenvalues have negative real parts" -- the eigenvalues of ``A_alpha``, all ``-alpha``, not
  those of the closed loop) *discounts* the future: a well-conditioned prediction for long
  horizons, but the gain is optimal for ``A_alpha``, and the real closed loop is
  ``eig(A - B K) = eig(A_alpha - B K) + alpha``: less damped than the design, and unstable
  above a bound (0.030 1/s for the Task A tuning, about its closed-loop bandwidth);
* ``alpha < 0`` (the number the paper quotes, ``a = -0.00001``) weights the future *more*:
  with a long horizon every closed-loop eigenvalue has ``Re < alpha`` (a prescribed degree of
  stability ``|alpha|``), faster convergence -- "a higher a would increase the convergence rate
  ... to levels not supported by the platform" matches this reading of magnitude;
* ``alpha = -1e-5`` is, numerically, no weighting at all: the triple integrator of (80) only
  grows polynomially over the horizon and Omega of (96) stays well conditioned for the horizons
  used here, so the shipped tunings use a small negative ``alpha`` as the paper did.

:func:`stability_table` gives ``max Re eig(A - B K_mpc)`` over ``alpha`` for a tuning; the
table for the shipped tunings is in :class:`LaguerreMPCConfig`.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from model import Platform, wrap_to_pi
from model.validation import (
    check_choice,
    check_finite,
    check_int,
    check_nonnegative,
    check_positive,
)

from .allocation import ALLOCATIONS, make_allocator
from .interface import ControlProblem, Measurement, check_dt, config_from_settings
from .laguerre import LaguerreBasis, phi_block_exponential, phi_sylvester, prediction_gramian
from .model_based import ModelBasedWrench

N_AUG = 9          # [eta_dot, eta_ddot, eta_error]
N_IN = 3           # f_fb_dot
STATE_LABELS = ("x_dot", "y_dot", "psi_dot", "x_ddot", "y_ddot", "psi_ddot", "x_e", "y_e", "psi_e")


def augmented_model() -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of eq. (80): ``d/dt [eta_dot; eta_ddot; eta] = A x_aug + B f_fb_dot``.

    Per axis a triple integrator: the acceleration integrates ``f_fb_dot`` (from eq. (78) with
    the disturbance treated as unknown and constant), the velocity the acceleration, the pose the
    velocity. All nine eigenvalues are zero; ``(A, B)`` is controllable.
    """
    A = np.zeros((N_AUG, N_AUG))
    A[0:3, 3:6] = np.eye(3)
    A[6:9, 0:3] = np.eye(3)
    B = np.zeros((N_AUG, N_IN))
    B[3:6, :] = np.eye(3)
    return A, B


def _weight_matrix(name: str, value, n: int, definite: bool) -> np.ndarray:
    """``value`` as an n x n symmetric matrix: n entries -> diagonal, n*n -> full (row-major)."""
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not numeric; give {n} diagonal entries or "
                         f"{n * n} entries of a full matrix") from None
    if arr.size == n:
        M = np.diag(arr)
    elif arr.size == n * n:
        M = arr.reshape(n, n)
    else:
        raise ValueError(f"{name} has {arr.size} entries; give {n} (a diagonal) or {n * n} "
                         f"(a full matrix, row by row)")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} has non-finite entries; finite numbers are required")
    scale = max(1.0, float(np.abs(M).max()))
    if np.abs(M - M.T).max() > 1e-9 * scale:
        raise ValueError(f"{name} is not symmetric; a symmetric matrix is required")
    lam = np.linalg.eigvalsh(0.5 * (M + M.T))
    if definite and lam.min() <= 0.0:
        raise ValueError(f"{name} is not positive definite (smallest eigenvalue {lam.min():g}); "
                         f"every eigenvalue must be > 0")
    if not definite and lam.min() < -1e-12 * scale:
        raise ValueError(f"{name} is not positive semidefinite (smallest eigenvalue "
                         f"{lam.min():g}); every eigenvalue must be >= 0")
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class LaguerreMPCConfig:
    """Settings of the Laguerre MPC (Sec. IV-B). Defaults: the Task A tuning.

    Attributes
    ----------
    Q : tuple of 9 (diagonal) or 81 (full, row-major) float
        State weight of the cost (84) on ``x_aug = [x_dot, y_dot, psi_dot, x_ddot, y_ddot,
        psi_ddot, x_e, y_e, psi_e]``, units [(m/s)^-2 | (rad/s)^-2, (m/s^2)^-2 | (rad/s^2)^-2,
        m^-2 | rad^-2] relative to ``W``. Symmetric positive semidefinite, and the position
        errors must be weighted (detectability, see :class:`LaguerreMPCDesign`).
    W : tuple of 3 (diagonal) or 9 (full) float
        Weight on ``f_fb_dot`` [(m/s^3)^-2, (m/s^3)^-2, (rad/s^3)^-2]; positive definite.
    T_p : float
        Prediction horizon [s], > 0.
    p : tuple of 3 float
        Laguerre scale factors ``p_j`` of the three input channels (x, y, psi) [1/s], > 0.
    N : tuple of 3 int
        Number of Laguerre functions ``N_j`` per channel, >= 1.
    alpha : float
        Exponential data weighting of (84), ``A_alpha = A - alpha I`` [1/s] (sign: module
        docstring). Where ``alpha = p_j`` the Sylvester equation (93) is singular and
        ``phi(tau)`` comes from the block exponential instead (K_mpc never needs (93)).
    dt : float
        Control period [s]; ``f_fb`` is integrated by explicit Euler over it.
    parasitic : bool
        Parasitic-thrust reduction of eq. (11) on or off.
    allocation : str
        Allocation scheme: ``"pinv"`` or ``"qp"`` (:data:`ocp.allocation.ALLOCATIONS`).
    derivatives : str
        Where ``x_aug`` gets velocity and acceleration: ``"measurement"`` (the Measurement's
        ``eta_dot``, ``eta_ddot``: true values from the ideal sensor, finite differences of
        filtered GPS from a realistic one) or ``"difference"`` (backward differences of the
        measured pose inside the controller, the paper's way).
    derivative_filter_s : float
        Time constant [s] of a first-order low-pass on the differenced velocity and
        acceleration (``"difference"`` only); 0 = raw differences.

    Notes
    -----
    **Tuning (Sec. IV-B-7).** With eq. (77) every axis is a triple integrator from
    ``f_fb_dot`` to the pose error (eq. 80); ``Q``, ``W`` and the Laguerre set place its closed
    loop. Per axis ``Q = diag(q_v, q_a, q_e)`` and ``w``; the three axes share the numbers (the
    heading in rad: 20 deg then asks for ~0.1 MN m, a tenth of the jets' yaw capacity, so the
    turn never starves the translation).

    * *What limits the bandwidth.* Two things the design model (80) leaves out: the jets'
      thrust lag (tau_J = 2 s) and the lag of the measured velocity and acceleration, which a
      real sensor gets by differencing low-passed GPS (e.g. 4th-order Butterworth at 0.1 Hz:
      4.2 s group delay). The acceleration feedback ``K_a`` closes a loop around both; its
      crossover is about ``K_a`` [rad/s]. :meth:`LaguerreMPCDesign.lagged_loop_eigenvalues`
      gives the linear loop with those lags: for Task A we required a damping ratio >= 0.3 there
      and >= 0.65 in the design model, and then maximised the position gain (a grid over
      q_v, w, p). That gives ``K_a ~ 0.12 1/s``.
      A first tuning at 1.6x this bandwidth (``w = 3e6``, ``q_v = 300``, ``p = 0.06``) was
      better with exact measurements (Task A G = 1178 vs 1333) but has damping 0.02 with the
      filtered GPS (in simulation with such a sensor, Task A then commanded 28 kN and Task B at
      2x oscillated with the thrust on its bound 80 % of the time; the shipped tuning at
      ``aggressiveness = 1.5`` commands 49 kN in the realistic sea).
    * *Q and W.* ``q_e = 1 m^-2`` fixes the scale; ``w = 1e8 (m/s^3)^-2`` ("very small W ->
      inputs above the limits; very high W -> cannot overcome the disturbances", Sec. V-A);
      ``q_v = 100 (m/s)^-2`` damps the approach (linear model from 20 m: 0.09 m overshoot, peak
      0.015 m/s^2 and 0.35 m/s per axis); ``q_a = 0`` (``w`` already penalises the change of
      acceleration). On the plant, Task A against a 0.5 m/s head current commands at most
      13.7 kN (15.4 kN with the GPS/compass sensor of :mod:`sim.sensors`; 17.0 kN in the
      realistic sea with a 0.5 m/s mean current, seed 0): below the 20 kN bound throughout.
    * ``N_j = 3`` ("two or three Laguerre functions are adequate"): with ``N = 1`` the slowest
      pole is at -0.005 1/s, with ``N = 2`` at -0.024, with 3 at -0.039 +- 0.040j; 4 is slower
      again (-0.023 +- 0.044j).
    * ``p_j = 0.045 1/s`` (Task A), near the closed-loop bandwidth: "not given high values to
      avoid zero input at the very beginning of the horizon" -- ``p = 0.1`` gives a poorly
      damped loop (-0.013 +- 0.048j; damping 0.22 with the lags), ``p = 0.03`` a slower one.
      Task B uses ``p = 0.06``: 20 % more position gain (K_p 1.69e-4 vs 1.40e-4) for a little
      less damping (0.55 nominal, 0.36 with the lags), since station keeping needs far less
      thrust than Task A's 28 m approach.
    * ``T_p = 250 s``, "sufficiently large to capture the evolution of the state vector":
      8-10 time constants of the slowest mode (26 s Task A, 30 s Task B). Task A's K moves by
      10-35 % for T_p in 50-1000 s (a finite horizon with three functions is not the LQR: 29 %
      from the LQR gain of the same (Q, W)); cond(Omega) grows from 3 to 2e6 (7e3 at 250 s).
    * ``alpha = -1e-5 1/s``, the paper's value: no weighting in effect (module docstring for
      the sign). Stability over alpha, ``max Re eig(A - B K_mpc)`` [1/s]
      (:func:`stability_table`, :func:`critical_alpha`, ``benchmarks/lmpc_report.py``):

      ===========  =========  =========  =========  =========  =========  =========  ========
      alpha [1/s]    -0.05      -0.01      -1e-5       0.01       0.02       0.03      0.10
      ===========  =========  =========  =========  =========  =========  =========  ========
      Task A        -0.0944    -0.0535    -0.0387    -0.0211    -0.0074    +0.0001    +0.0044
      Task B        -0.1095    -0.0566    -0.0335    -0.0143    -0.0039    +0.0009    +0.0045
      ===========  =========  =========  =========  =========  =========  =========  ========

      Stable for every ``alpha`` below 0.0298 1/s (Task A) and 0.0276 1/s (Task B), unstable
      above (checked to 0.3). ``alpha < 0`` only adds damping and speed.

    ``aggressiveness`` (:meth:`scaled`) time-scales the design-model loop exactly; note that
    with the lagged measurements above the damping falls to ~0.19 at 1.2x and ~0 at 1.5x.
    """

    Q: tuple = (100.0, 100.0, 100.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    W: tuple = (1e8, 1e8, 1e8)
    T_p: float = 250.0
    p: tuple = (0.045, 0.045, 0.045)
    N: tuple = (3, 3, 3)
    alpha: float = -1e-5
    dt: float = 0.1
    parasitic: bool = True
    allocation: str = "pinv"
    derivatives: str = "measurement"
    derivative_filter_s: float = 0.0

    def __post_init__(self) -> None:
        Qm = _weight_matrix("Q", self.Q, N_AUG, definite=False)
        _weight_matrix("W", self.W, N_IN, definite=True)
        object.__setattr__(self, "Q", tuple(float(v) for v in np.asarray(self.Q, float).ravel()))
        object.__setattr__(self, "W", tuple(float(v) for v in np.asarray(self.W, float).ravel()))
        check_positive("T_p", self.T_p, " s")
        p = np.atleast_1d(np.asarray(self.p, dtype=float)).ravel()
        N = np.atleast_1d(np.asarray(self.N, dtype=object)).ravel()
        if p.size == 1:
            p = np.repeat(p, N_IN)
        if N.size == 1:
            N = np.repeat(N, N_IN)
        if p.size != N_IN or N.size != N_IN:
            raise ValueError(f"p and N need {N_IN} entries (one per input channel x, y, psi); "
                             f"got {p.size} and {N.size}")
        p = tuple(check_positive(f"p[{j}]", v, " 1/s") for j, v in enumerate(p))
        N = tuple(check_int(f"N[{j}]", v, 1, 30) for j, v in enumerate(N))
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "N", N)
        check_finite("alpha", self.alpha)
        check_dt(self.dt)
        check_choice("allocation", self.allocation, ALLOCATIONS)
        check_choice("derivatives", self.derivatives, ("measurement", "difference"))
        check_nonnegative("derivative_filter_s", self.derivative_filter_s, " s")
        if not isinstance(self.parasitic, (bool, np.bool_)):
            raise ValueError(f"parasitic={self.parasitic!r} is not allowed; use true or false")
        A, _ = augmented_model()
        # PBH test at the only eigenvalue of A (0): the position errors must be seen by Q
        if np.linalg.matrix_rank(np.vstack([A, Qm]), tol=1e-12 * max(1.0, np.abs(Qm).max())) \
                < N_AUG:
            raise ValueError("Q does not weight every position error: (A, Q^1/2) is not "
                             "detectable and the pose would not be regulated; give the entries "
                             "for x_e, y_e, psi_e (the last three) values > 0")

    @property
    def Q_matrix(self) -> np.ndarray:
        """``Q`` as a 9 x 9 array."""
        return _weight_matrix("Q", self.Q, N_AUG, definite=False)

    @property
    def W_matrix(self) -> np.ndarray:
        """``W`` as a 3 x 3 array."""
        return _weight_matrix("W", self.W, N_IN, definite=True)

    def scaled(self, scale: float) -> LaguerreMPCConfig:
        """Copy whose closed loop is this one's, time-scaled: every eigenvalue times ``scale``.

        With ``t' = t / s`` the triple integrator's optimal control problem maps onto itself if
        the weights on velocity, acceleration and pose become ``s^4, s^2, s^6`` times theirs (W
        fixed), ``T_p -> T_p / s``, ``p_j -> s p_j`` and ``alpha -> s alpha``; the gain then has
        ``K_pose * s^3``, ``K_vel * s^2``, ``K_acc * s`` and ``eig(A - B K)`` scales by ``s``
        exactly. ``scale > 1`` is a faster, more thrust-hungry controller.
        """
        s = check_positive("aggressiveness", scale)
        d = np.concatenate([np.full(3, s**4), np.full(3, s**2), np.full(3, s**6)])
        Q = self.Q_matrix * np.sqrt(np.outer(d, d))
        Qt = tuple(np.diag(Q)) if len(self.Q) == N_AUG else tuple(Q.ravel())
        return dataclasses.replace(self, Q=Qt, T_p=self.T_p / s,
                                   p=tuple(s * v for v in self.p), alpha=s * self.alpha)


class LaguerreMPCDesign:
    """The offline part of the Laguerre MPC: prediction matrices and ``K_mpc`` (eqs. (91)-(100)).

    Parameters
    ----------
    config : LaguerreMPCConfig

    Attributes
    ----------
    A, B : arrays
        The augmented model (80).
    A_alpha : array
        ``A - alpha I`` (89).
    basis : ocp.laguerre.LaguerreBasis
        The Laguerre functions of the three input channels.
    Omega, Psi : arrays
        Eq. (96): ``Omega = int phi Q phi^T + W_L`` (n_coef x n_coef), ``Psi = int phi Q
        exp(A_alpha tau)`` (n_coef x 9), in closed form (:func:`ocp.laguerre.prediction_gramian`).
    W_L : array
        ``blkdiag(w_1 I_N1, w_2 I_N2, w_3 I_N3)``; for a full ``W`` the coupled generalisation
        ``int_0^inf Lblk W Lblk^T`` (identical for a diagonal W by orthonormality).
    K : (3, 9) array
        ``K_mpc = blkdiag(L_j(0)^T) Omega^-1 Psi`` of eq. (100); ``f_fb_dot = -K x_aug``.

    Notes
    -----
    Detectability. ``(A, B)`` is controllable (a chain of integrators from ``f_fb_dot``), but
    a pose error that ``Q`` does not weight is an unobservable mode at 0 of ``(A, Q^1/2)``: its
    gain is zero and the closed loop keeps an eigenvalue at 0 (the pose is never regulated).
    The config therefore requires the pose entries of ``Q`` to be seen (PBH test at 0); velocity
    and acceleration weights may be zero.
    """

    def __init__(self, config: LaguerreMPCConfig):
        self.config = config
        self.A, self.B = augmented_model()
        self.alpha = float(config.alpha)
        self.A_alpha = self.A - self.alpha * np.eye(N_AUG)
        self.Q = config.Q_matrix
        self.W = config.W_matrix
        self.T_p = float(config.T_p)
        self.basis = LaguerreBasis(config.p, config.N)
        b = self.basis
        self.W_L = np.zeros((b.n_coef, b.n_coef))
        for j in range(N_IN):
            for k in range(N_IN):
                if self.W[j, k] == 0.0:
                    continue
                if j == k:
                    blk = np.eye(b.N[j])
                else:     # int_0^inf L_j L_k^T dt: Sylvester A_pj X + X A_pk^T = -L_j(0) L_k(0)^T
                    Aj = b.A_L[b.slices[j], b.slices[j]]
                    Ak = b.A_L[b.slices[k], b.slices[k]]
                    blk = sla.solve_sylvester(Aj, Ak.T, -np.outer(b.C_L[j, b.slices[j]],
                                                                   b.C_L[k, b.slices[k]]))
                self.W_L[b.slices[j], b.slices[k]] = self.W[j, k] * blk
        H = prediction_gramian(self.A_alpha, self.B, self.Q, b, self.T_p)
        n = N_AUG
        self.Omega = H[n:, n:] + self.W_L
        self.Psi = H[n:, :n]
        self._chol = sla.cho_factor(self.Omega)
        self.K = b.C_L @ sla.cho_solve(self._chol, self.Psi)

    # -- analysis ------------------------------------------------------------------------------
    def closed_loop_eigenvalues(self) -> np.ndarray:
        """``eig(A - B K_mpc)`` of the augmented model (80) under the gain (100), sorted by real part."""
        lam = np.linalg.eigvals(self.A - self.B @ self.K)
        return lam[np.argsort(-lam.real)]

    def is_stable(self) -> bool:
        """Every closed-loop eigenvalue strictly in the left half plane."""
        return bool(np.max(self.closed_loop_eigenvalues().real) < 0.0)

    def lagged_loop_eigenvalues(self, jet_lag_s: float = 2.0, filter_order: int = 4,
                                cutoff_hz: float = 0.1) -> np.ndarray:
        """Eigenvalues of the linear loop with the lags the design model (80) leaves out.

        Per axis: the jets' thrust lag ``a = f_fb / (1 + jet_lag_s s)`` (eq. (1), tau_J) between
        ``f_fb`` and the acceleration, and a Butterworth low-pass of ``filter_order`` at
        ``cutoff_hz`` on the measured pose, the measured velocity and acceleration being its
        first and second derivatives (finite differences of filtered GPS, as a realistic sensor
        gives them; ``filter_order = 0``: exact measurements). Linear, continuous; ignores the
        jets' angle slew, the limits and the sampling. An analysis aid for the robustness of a
        tuning: the group delay of a 4th-order 0.1 Hz filter is 4.2 s.
        """
        import scipy.signal as sig

        tau = check_positive("jet_lag_s", jet_lag_s, " s")
        order = check_int("filter_order", filter_order, 0, 8)
        if order in (1, 2):
            raise ValueError(f"filter_order={order} is not allowed; use 0 (no filter) or 3..8 "
                             f"(the acceleration is the filter output's second derivative)")
        nf = order
        if order:
            b, a = sig.butter(order, 2.0 * np.pi * check_positive("cutoff_hz", cutoff_hz, " Hz"),
                              analog=True)
            Af, Bf, Cf, _ = sig.tf2ss(b, a)
        n = 12 + 3 * nf                 # [a_true, v, p, f_fb] x 3 axes, then the filters
        M = np.zeros((n, n))
        I3 = np.eye(3)
        ia, iv, ip, i_f = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
        M[ia, ia] = -I3 / tau
        M[ia, i_f] = I3 / tau
        M[iv, ia] = I3
        M[ip, iv] = I3
        Kv, Ka, Kp = self.K[:, 0:3], self.K[:, 3:6], self.K[:, 6:9]
        if order:
            for k in range(3):
                ik = slice(12 + k * nf, 12 + (k + 1) * nf)
                M[ik, ik] = Af
                M[ik, 6 + k] = Bf[:, 0]
                rows = {"p": Cf[0], "v": (Cf @ Af)[0], "a": (Cf @ Af @ Af)[0]}
                for Kx, key in ((Kv, "v"), (Ka, "a"), (Kp, "p")):
                    M[i_f, ik] -= np.outer(Kx[:, k], rows[key])
        else:
            M[i_f, iv] = -Kv
            M[i_f, ia] = -Ka
            M[i_f, ip] = -Kp
        lam = np.linalg.eigvals(M)
        return lam[np.argsort(-lam.real)]

    def lqr_gain(self) -> np.ndarray:
        """Infinite-horizon LQR gain of the same ``(Q, W)`` on ``(A_alpha, B)``: ``W^-1 B^T P``.

        For ``alpha = 0``, ``T_p -> inf`` and ``N_j -> inf`` the Laguerre MPC gain tends to it.
        """
        P = sla.solve_continuous_are(self.A_alpha, self.B, self.Q, self.W)
        return np.linalg.solve(self.W, self.B.T @ P)

    def coefficients(self, x_aug) -> np.ndarray:
        """The unconstrained optimum ``eta = -Omega^-1 Psi x_aug`` of eq. (97)."""
        return -sla.cho_solve(self._chol, self.Psi @ np.asarray(x_aug, float))

    def phi(self, tau: float) -> np.ndarray:
        """``phi(tau)^T`` (9, n_coef) of eq. (92), from the Sylvester equation (93).

        Falls back to the block exponential where (93) is ill-posed (``alpha`` close to a p_j).
        """
        try:
            return phi_sylvester(self.A_alpha, self.B, self.basis, tau)
        except ValueError:
            return phi_block_exponential(self.A_alpha, self.B, self.basis, tau)

    def prediction_matrices(self, taus) -> dict:
        """Everything a QP over the Laguerre coefficients ``eta`` needs (constrained variants).

        The cost (88) is ``J(eta) = eta^T Omega eta + 2 eta^T Psi x_aug(0) + const``; its
        unconstrained minimiser is (97). Predictions at the times ``taus`` [s] (length T):

        * ``x_aug(tau) = expA[k] @ x_aug(0) + phi_T_unweighted[k] @ eta`` (the *unweighted*
          state of (80), ``= e^{alpha tau} x_aug,alpha``);
        * ``f_fb_dot(tau) = input_rate[k] @ eta`` (``e^{alpha tau} Lblk(tau)^T``, eq. (98));
        * ``f_fb(tau) = f_fb(0) + input_integral[k] @ eta``;

        so that constraints on the predicted feedback, and through a linearisation of (77)
        about the current pose on the predicted wrench, are linear in ``eta``.

        Returns
        -------
        dict with keys ``taus`` (T,), ``alpha``, ``A``, ``B``, ``A_alpha``, ``Omega``, ``Psi``,
        ``W_L``, ``L0_block`` (3, n_coef) (the matrix of (100)), ``A_L`` (n_coef, n_coef),
        ``slices`` (coefficient slice per channel), ``K``, ``expA_alpha`` (T, 9, 9),
        ``phi_T`` (T, 9, n_coef) (``phi(tau)^T`` of (92), weighted coordinates),
        ``expA`` (T, 9, 9), ``phi_T_unweighted`` (T, 9, n_coef), ``input_rate`` (T, 3, n_coef),
        ``input_integral`` (T, 3, n_coef).
        """
        taus = np.atleast_1d(np.asarray(taus, float))
        if np.any(taus < 0) or not np.all(np.isfinite(taus)):
            raise ValueError("taus must be finite and >= 0 s")
        b = self.basis
        expAa = np.stack([sla.expm(self.A_alpha * t) for t in taus])
        phiT = np.stack([self.phi(t) for t in taus])
        w = np.exp(self.alpha * taus)
        return {
            "taus": taus, "alpha": self.alpha, "A": self.A, "B": self.B, "A_alpha": self.A_alpha,
            "Omega": self.Omega, "Psi": self.Psi, "W_L": self.W_L, "L0_block": b.C_L,
            "A_L": b.A_L, "slices": b.slices, "K": self.K,
            "expA_alpha": expAa, "phi_T": phiT,
            "expA": expAa * w[:, None, None], "phi_T_unweighted": phiT * w[:, None, None],
            "input_rate": np.stack([wk * b.block(t) for wk, t in zip(w, taus, strict=True)]),
            "input_integral": np.stack([b.integral(t, self.alpha) for t in taus]),
        }


def stability_table(config: LaguerreMPCConfig, alphas) -> list[dict]:
    """``max Re eig(A - B K_mpc)`` for each ``alpha`` with the rest of ``config`` fixed.

    Returns a list of ``{"alpha", "max_real", "stable", "slowest"}`` (``slowest``: the
    eigenvalue with the largest real part).
    """
    rows = []
    for a in alphas:
        d = LaguerreMPCDesign(dataclasses.replace(config, alpha=float(a)))
        lam = d.closed_loop_eigenvalues()
        rows.append({"alpha": float(a), "max_real": float(lam[0].real),
                     "stable": bool(lam[0].real < 0.0), "slowest": complex(lam[0])})
    return rows


def critical_alpha(config: LaguerreMPCConfig, alpha_max: float = 2.0, tol: float = 1e-5) -> float:
    """Smallest ``alpha > config.alpha`` at which ``A - B K_mpc`` loses asymptotic stability.

    Scans a geometric grid up to ``alpha_max`` [1/s], then bisects to ``tol``. Returns ``inf``
    if the loop stays stable on the whole grid.
    """
    def max_real(a):
        return LaguerreMPCDesign(dataclasses.replace(config, alpha=float(a))) \
            .closed_loop_eigenvalues()[0].real

    lo = float(config.alpha)
    if max_real(lo) >= 0.0:
        raise ValueError(f"the closed loop is not stable at alpha={lo:g}; nothing to bound")
    for hi in np.geomspace(max(abs(lo), 1e-3), alpha_max, 40):
        if hi <= lo:
            continue
        if max_real(hi) >= 0.0:
            break
        lo = hi
    else:
        return float("inf")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if max_real(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


TUNINGS: dict[str, LaguerreMPCConfig] = {
    "A": LaguerreMPCConfig(),
    # stiffer on position: Task B is limited by the measurement lag only, not by thrust (Notes)
    "B": LaguerreMPCConfig(p=(0.06, 0.06, 0.06)),
}


class LaguerreMPC:
    """The Laguerre MPC controller (see the module docstring and :class:`LaguerreMPCConfig`).

    Attributes
    ----------
    design : LaguerreMPCDesign
        ``K_mpc`` and the prediction matrices, computed once at construction.
    K : (3, 9) array
        ``K_mpc``.
    """

    name = "lmpc"

    def __init__(self, platform: Platform, problem: ControlProblem, config: LaguerreMPCConfig):
        self.platform = platform
        self.problem = problem
        self.config = config
        self.dt = config.dt
        self.design = LaguerreMPCDesign(config)
        self.K = self.design.K
        self.wrench = ModelBasedWrench(platform)
        self.allocator = make_allocator(config.allocation, platform, parasitic=config.parasitic,
                                        dt=config.dt)
        self.reset(0.0, None)

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        self.f_fb = np.zeros(3)
        self._t_last = None
        self._eta_last = None
        self._vel = np.zeros(3)
        self._acc = np.zeros(3)
        self._vel_raw = None
        self._u_last = None
        self.allocator.reset()

    def error(self, eta) -> np.ndarray:
        """Pose error relative to the target, heading wrapped to (-pi, pi]."""
        e = np.asarray(eta, float) - self.problem.eta_target
        e[2] = wrap_to_pi(e[2])
        return e

    def _differenced(self, m: Measurement, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Backward differences of the measured pose, optionally low-passed (first call: at rest)."""
        eta = np.asarray(m.eta, float)
        if self._eta_last is None or h <= 0.0:
            self._eta_last = eta.copy()
            return self._vel, self._acc
        d = eta - self._eta_last
        d[2] = wrap_to_pi(d[2])
        vel_raw = d / h
        acc_raw = np.zeros(3) if self._vel_raw is None else (vel_raw - self._vel_raw) / h
        self._vel_raw = vel_raw
        tf = self.config.derivative_filter_s
        g = 1.0 if tf == 0.0 else h / (tf + h)
        self._vel = self._vel + g * (vel_raw - self._vel)
        self._acc = self._acc + g * (acc_raw - self._acc)
        self._eta_last = eta.copy()
        return self._vel, self._acc

    def augmented_state(self, m: Measurement, h: float) -> np.ndarray:
        """``x_aug`` of eq. (80) from a measurement (``h``: time since the previous call)."""
        if self.config.derivatives == "difference":
            vel, acc = self._differenced(m, h)
        else:
            vel, acc = np.asarray(m.eta_dot, float), np.asarray(m.eta_ddot, float)
        return np.concatenate([vel, acc, self.error(m.eta)])

    def step(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        t0 = time.perf_counter()
        if not m.finite:
            u = self._u_last if self._u_last is not None else np.concatenate([m.J, m.phi])
            return np.asarray(u, float), {"status": "non-finite measurement",
                                          "solve_time_s": time.perf_counter() - t0}
        first = self._t_last is None
        h = self.dt if first else max(t - self._t_last, 0.0)
        self._t_last = t
        x_aug = self.augmented_state(m, 0.0 if first else h)
        f_fb_dot = -self.K @ x_aug                      # eqs. (81), (100)
        self.f_fb = self.f_fb + h * f_fb_dot            # Wang's velocity form: integrate
        tau = self.wrench(m.eta, x_aug[0:3], self.f_fb)   # eq. (77)
        u, info = self.allocator.allocate(tau, m)
        self._u_last = u
        info.update(f_fb=self.f_fb.copy(), f_fb_dot=f_fb_dot, x_aug=x_aug,
                    thrust_command_over_limit=bool(np.any(info["saturated"])),
                    solve_time_s=time.perf_counter() - t0,
                    status=info.get("status", "ok"))    # the QP allocation's fallback shows
        return u, info


def make_lmpc(platform: Platform, problem: ControlProblem, **settings) -> LaguerreMPC:
    """Registry factory: the task's shipped tuning (:data:`TUNINGS`) with ``settings`` on top.

    Extra settings: ``aggressiveness`` (float, closed-loop bandwidth scale, see
    :meth:`LaguerreMPCConfig.scaled`) and ``tuning`` (``"A"`` or ``"B"``: use that task's tuning
    whatever the problem; default the problem's own, Task A's for an unknown task).
    """
    scale = settings.pop("aggressiveness", None)
    tuning = settings.pop("tuning", None)
    if tuning is not None:
        check_choice("tuning", tuning, TUNINGS)
    base = TUNINGS.get(tuning or problem.name, TUNINGS["A"])
    cfg = config_from_settings(LaguerreMPCConfig, settings, base=base)
    if scale is not None:
        cfg = cfg.scaled(scale)
    return LaguerreMPC(platform, problem, cfg)
