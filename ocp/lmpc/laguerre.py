"""Continuous-time Laguerre functions and Wang's prediction integrals (Sec. IV-B-3 to IV-B-6).

Pure linear algebra, nothing of the platform:

* :func:`laguerre_matrix`, :func:`laguerre_initial` — ``A_p`` of eq. (94) and
  ``L(0) = sqrt(2p) [1, ..., 1]^T``, so that ``L(t) = exp(A_p t) L(0)``;
* :func:`laguerre_functions` (state-space form) and :func:`laguerre_rodrigues` (the analytic
  formula (83), Rodrigues' derivative expanded by Leibniz' rule);
* :func:`laguerre_gram` — ``int_0^inf L L^T dt`` from a Lyapunov equation (the identity: the
  functions are orthonormal);
* :class:`LaguerreBasis` — the block structure of eq. (82) for several input channels;
* :func:`phi_sylvester` — ``phi(tau)^T`` of eq. (92) from the Sylvester equation (93);
* :func:`phi_block_exponential` — the same from one matrix exponential (a cross-check and the
  fallback where (93) is singular, i.e. ``alpha = p_j``);
* :func:`prediction_gramian` — ``int_0^Tp G(tau)^T Q G(tau) dtau`` with
  ``G(tau) = [exp(A_a tau), phi(tau)^T]``, which holds ``Omega - W_L`` and ``Psi`` of eq. (96),
  in closed form: Van Loan's block exponential on a short interval followed by exact interval
  doubling (no Riemann sum, no cancellation of huge exponentials).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla


def laguerre_matrix(p: float, N: int) -> np.ndarray:
    """``A_p`` of eq. (94): ``-p`` on the diagonal, ``-2p`` below it, zero above (N x N)."""
    A = -2.0 * p * np.tril(np.ones((N, N)), -1)
    A[np.diag_indices(N)] = -p
    return A


def laguerre_initial(p: float, N: int) -> np.ndarray:
    """``L(0) = sqrt(2p) [1, ..., 1]^T`` (N,)."""
    return math.sqrt(2.0 * p) * np.ones(N)


def laguerre_functions(t, p: float, N: int) -> np.ndarray:
    """``L(t) = exp(A_p t) L(0)`` (state-space form (94)); shape (N, len(t))."""
    t = np.atleast_1d(np.asarray(t, float))
    A, L0 = laguerre_matrix(p, N), laguerre_initial(p, N)
    return np.stack([sla.expm(A * tk) @ L0 for tk in t], axis=1)


def laguerre_rodrigues(t, p: float, N: int) -> np.ndarray:
    """The analytic formula (83), shape (N, len(t)).

    ``l_i(t) = sqrt(2p) e^{pt} / (i-1)! d^{i-1}/dt^{i-1} [t^{i-1} e^{-2pt}]``, with the derivative
    of the product expanded by Leibniz' rule:
    ``d^n/dt^n [t^n e^{-2pt}] = sum_k C(n,k) n!/(n-k)! t^(n-k) (-2p)^(n-k) e^{-2pt}``.
    Written independently of :func:`laguerre_functions` so that one checks the other.
    """
    t = np.atleast_1d(np.asarray(t, float))
    out = np.empty((N, t.size))
    for i in range(1, N + 1):
        n = i - 1
        s = sum(math.comb(n, k) * math.factorial(n) / math.factorial(n - k)
                * (-2.0 * p) ** (n - k) * t ** (n - k) for k in range(n + 1))
        out[i - 1] = math.sqrt(2.0 * p) * np.exp(-p * t) * s / math.factorial(n)
    return out


def laguerre_gram(p: float, N: int) -> np.ndarray:
    """``int_0^inf L(t) L(t)^T dt``: the solution of ``A_p X + X A_p^T = -L(0) L(0)^T``.

    Equals the identity (orthonormality) up to rounding.
    """
    A, L0 = laguerre_matrix(p, N), laguerre_initial(p, N)
    return sla.solve_continuous_lyapunov(A, -np.outer(L0, L0))


class LaguerreBasis:
    """Laguerre functions of eq. (82) for ``m`` input channels.

    Channel ``j`` has ``N[j]`` functions of scale ``p[j]``; its coefficients are the slice
    ``slices[j]`` of the stacked ``eta`` (length ``n_coef = sum(N)``).

    Attributes
    ----------
    A_L : (n_coef, n_coef) array
        ``blkdiag(A_p1, ..., A_pm)``.
    C_L : (m, n_coef) array
        ``blkdiag(L_1(0)^T, ..., L_m(0)^T)``: the matrix of eqs. (99)-(100).
    """

    def __init__(self, p, N):
        self.p = tuple(float(v) for v in p)
        self.N = tuple(int(v) for v in N)
        if len(self.p) != len(self.N):
            raise ValueError(f"p has {len(self.p)} entries but N has {len(self.N)}")
        self.m = len(self.N)
        self.n_coef = int(sum(self.N))
        edges = np.concatenate([[0], np.cumsum(self.N)])
        self.slices = tuple(slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True))
        self.A_L = sla.block_diag(*[laguerre_matrix(pj, Nj) for pj, Nj in zip(self.p, self.N, strict=True)])
        self.C_L = np.zeros((self.m, self.n_coef))
        for j, (pj, Nj) in enumerate(zip(self.p, self.N, strict=True)):
            self.C_L[j, self.slices[j]] = laguerre_initial(pj, Nj)

    def block(self, tau: float) -> np.ndarray:
        """``blkdiag(L_1(tau)^T, ..., L_m(tau)^T)`` (m, n_coef): ``u(tau) = block(tau) @ eta``."""
        out = np.zeros((self.m, self.n_coef))
        for j, (pj, Nj) in enumerate(zip(self.p, self.N, strict=True)):
            out[j, self.slices[j]] = laguerre_functions(tau, pj, Nj)[:, 0]
        return out

    def integral(self, tau: float, alpha: float = 0.0) -> np.ndarray:
        """``int_0^tau e^{alpha s} block(s) ds`` (m, n_coef), in closed form.

        ``int_0^tau e^{(A_p + alpha I) s} ds L(0)`` per channel, from the block exponential of
        ``[[A_p + alpha I, L(0)], [0, 0]]``.
        """
        out = np.zeros((self.m, self.n_coef))
        for j, (pj, Nj) in enumerate(zip(self.p, self.N, strict=True)):
            F = np.zeros((Nj + 1, Nj + 1))
            F[:Nj, :Nj] = laguerre_matrix(pj, Nj) + alpha * np.eye(Nj)
            F[:Nj, Nj] = laguerre_initial(pj, Nj)
            out[j, self.slices[j]] = sla.expm(F * tau)[:Nj, Nj]
        return out


def phi_sylvester(A_a: np.ndarray, B: np.ndarray, basis: LaguerreBasis, tau: float) -> np.ndarray:
    """``phi(tau)^T`` (n, n_coef) of eq. (92) from the Sylvester equation (93).

    Per channel ``j``: ``A_a X - X A_pj^T = -B_j L_j(tau)^T + exp(A_a tau) B_j L_j(0)^T``, solved
    by :func:`scipy.linalg.solve_sylvester` (Bartels-Stewart). It has a unique solution iff
    ``A_a`` and ``A_pj`` share no eigenvalue, i.e. ``alpha != p_j`` for ``A_a = A - alpha I``
    with nilpotent ``A``; :class:`ValueError` otherwise. Accuracy: the right-hand side is a
    difference of O(1) terms for small ``tau``, amplified by the inverse separation of ``A_a``
    and ``A_pj``; against adaptive quadrature of (92) we measured relative errors <= 1e-12 for
    ``alpha = 0`` and 1.5e-9 at ``tau = 0.7 s``, ``alpha = 0.03``, ``p = 0.05``
    (:func:`phi_block_exponential`: ~1e-15).
    """
    n = A_a.shape[0]
    E = sla.expm(A_a * tau)
    out = np.zeros((n, basis.n_coef))
    eig_a = np.linalg.eigvals(A_a)
    for j, (pj, Nj) in enumerate(zip(basis.p, basis.N, strict=True)):
        sep = np.min(np.abs(eig_a + pj))         # eigenvalues of A_pj are all -p_j
        if sep <= 1e-9 * (1.0 + pj):
            raise ValueError(f"the Sylvester equation (93) is singular for channel {j}: "
                             f"A_alpha has the eigenvalue -p_{j} = {-pj:g}; choose alpha != p_j")
        Ap = laguerre_matrix(pj, Nj)
        Lt = laguerre_functions(tau, pj, Nj)[:, 0]
        L0 = laguerre_initial(pj, Nj)
        Bj = B[:, j]
        rhs = -np.outer(Bj, Lt) + np.outer(E @ Bj, L0)
        out[:, basis.slices[j]] = sla.solve_sylvester(A_a, -Ap.T, rhs)
    return out


def prediction_generator(A_a: np.ndarray, B: np.ndarray, basis: LaguerreBasis) -> np.ndarray:
    """``F = [[A_a, B C_L], [0, A_L^T]]``: ``exp(F tau) = [[exp(A_a tau), phi(tau)^T], [0, .]]``.

    With ``zeta(tau) = exp(A_L^T tau) eta`` the input of eq. (82) is ``C_L zeta`` and the
    prediction (91) is the first block row of ``exp(F tau) [x(0); eta]``.
    """
    n, nc = A_a.shape[0], basis.n_coef
    F = np.zeros((n + nc, n + nc))
    F[:n, :n] = A_a
    F[:n, n:] = B @ basis.C_L
    F[n:, n:] = basis.A_L.T
    return F


def phi_block_exponential(A_a, B, basis: LaguerreBasis, tau: float) -> np.ndarray:
    """``phi(tau)^T`` as the upper-right block of ``exp(F tau)`` (see :func:`prediction_generator`)."""
    n = A_a.shape[0]
    return sla.expm(prediction_generator(A_a, B, basis) * tau)[:n, n:]


def prediction_gramian(A_a, B, Q, basis: LaguerreBasis, T_p: float) -> np.ndarray:
    """``H = int_0^Tp G(tau)^T Q G(tau) dtau`` with ``G(tau) = [exp(A_a tau), phi(tau)^T]``.

    ``H[n:, n:] = int phi Q phi^T`` (Omega of eq. (96) without ``W_L``) and
    ``H[n:, :n] = int phi Q exp(A_a tau)`` (Psi). Closed form: on ``h = T_p / 2^k`` (``k`` chosen
    so that ``h ||F|| <= 1/2``) Van Loan's formula ``H(h) = E22^T E12`` with
    ``exp([[-F^T, Qbar], [0, F]] h) = [[., E12], [0, E22]]``; then ``k`` exact doublings
    ``H(2h) = H(h) + exp(F h)^T H(h) exp(F h)``. Computing Van Loan's exponential over the whole
    horizon directly would form ``exp(-F^T T_p)`` (``e^{p T_p}`` large) and lose digits.
    """
    n = A_a.shape[0]
    F = prediction_generator(A_a, B, basis)
    d = F.shape[0]
    Qbar = np.zeros((d, d))
    Qbar[:n, :n] = Q
    norm = max(np.linalg.norm(F, 1), 1e-12)
    k = max(0, math.ceil(math.log2(max(T_p * norm / 0.5, 1.0))))
    h = T_p / 2**k
    C = np.zeros((2 * d, 2 * d))
    C[:d, :d] = -F.T
    C[:d, d:] = Qbar
    C[d:, d:] = F
    E = sla.expm(C * h)
    Phi = E[d:, d:]
    H = Phi.T @ E[:d, d:]
    for _ in range(k):
        H = H + Phi.T @ H @ Phi
        Phi = Phi @ Phi
    return 0.5 * (H + H.T)
