"""The offline part of the Laguerre MPC (eqs. (91)-(100)): prediction matrices and ``K_mpc``,
and the stability of the closed loop over the data weighting ``alpha``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from model.validation import check_int, check_positive

from .config import N_AUG, N_IN, LaguerreMPCConfig, augmented_model
from .laguerre import LaguerreBasis, phi_block_exponential, phi_sylvester, prediction_gramian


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
    basis : ocp.lmpc.laguerre.LaguerreBasis
        The Laguerre functions of the three input channels.
    Omega, Psi : arrays
        Eq. (96): ``Omega = int phi Q phi^T + W_L`` (n_coef x n_coef), ``Psi = int phi Q
        exp(A_alpha tau)`` (n_coef x 9), in closed form (:func:`ocp.lmpc.laguerre.prediction_gramian`).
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
