"""Fixed-step explicit integration of CasADi expressions, shared by the simulator's plant, the
NMPC's prediction and the observer (each builds its own Function from it)."""

from __future__ import annotations


def rk4(f, x, h: float, n_steps: int = 1):
    """``n_steps`` classical Runge-Kutta steps of size ``h / n_steps`` of ``x_dot = f(x)``.

    ``f`` maps a CasADi (or NumPy) state to its derivative; the result is an expression of the
    same kind as ``x``.
    """
    hs = h / n_steps
    xk = x
    for _ in range(n_steps):
        k1 = f(xk)
        k2 = f(xk + hs / 2 * k1)
        k3 = f(xk + hs / 2 * k2)
        k4 = f(xk + hs * k3)
        xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return xk
