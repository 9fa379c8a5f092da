"""Settings of the paper's Laguerre MPC (Sec. IV-B): :class:`LaguerreMPCConfig`, the augmented
model (80) it is validated against, and the shipped tunings :data:`TUNINGS`.

Sign of ``alpha``
-----------------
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

:func:`ocp.lmpc.design.stability_table` gives ``max Re eig(A - B K_mpc)`` over
``alpha`` for a tuning; the table for the shipped tunings is in :class:`LaguerreMPCConfig`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from model.validation import (
    check_choice,
    check_finite,
    check_int,
    check_nonnegative,
    check_positive,
)

from ..allocation import ALLOCATIONS
from ..interface import check_dt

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
      (:mod:`ocp.lmpc.design`, ``benchmarks/lmpc_report.py``):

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


TUNINGS: dict[str, LaguerreMPCConfig] = {
    "A": LaguerreMPCConfig(),
    # stiffer on position: Task B is limited by the measurement lag only, not by thrust (Notes)
    "B": LaguerreMPCConfig(p=(0.06, 0.06, 0.06)),
}


def pop_tuning(settings: dict, problem_name: str | None) -> LaguerreMPCConfig:
    """The shipped tuning a factory starts from; pops ``tuning`` from ``settings``.

    ``settings["tuning"]`` (``"A"`` or ``"B"``), when given, picks that task's tuning whatever the
    problem; otherwise the problem's own, Task A's for an unknown task.
    """
    tuning = settings.pop("tuning", None)
    if tuning is not None:
        check_choice("tuning", tuning, TUNINGS)
    return TUNINGS.get(tuning or problem_name or "", TUNINGS["A"])

