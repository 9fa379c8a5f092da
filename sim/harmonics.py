"""Sums of harmonics in time: the cosines and sines of ``omega_i t + eps_i`` for many times at
once, shared by the sea's waves and gusts (:mod:`sim.sea`).

On the closed loop's sub-step grid (``t[k, j] = t[0, 0] + k D + j h``, announced to
:meth:`sim.environment.SeaEnvironment.plan`) :class:`Phasors` builds them by angle addition
from the phasors of a few times, so that a block of periods costs a few thousand sines and
cosines instead of two per harmonic and time.
"""

from __future__ import annotations

import numpy as np

#: Times evaluated at once by the harmonic sums (bounds the (points, times, harmonics) arrays).
CHUNK = 1024
#: Periods per coarse step of :class:`Phasors`' angle addition.
FINE = 32
#: Largest deviation of the times from a regular grid, in units of the spacing (ulp) of the
#: largest time, for which :class:`Phasors` adds angles (the grid's own rounding is ~1 ulp).
GRID_ULPS = 8


def chunks(n: int, size: int = CHUNK):
    """Slices of ``range(n)`` of at most ``size``."""
    for i in range(0, n, size):
        yield slice(i, min(i + size, n))


def regular_grid(times: np.ndarray) -> tuple[float, float] | None:
    """``(D, h)`` when ``times`` (n, m) is ``t[0, 0] + k D + j h`` to :data:`GRID_ULPS` ulp,
    else ``None``."""
    n, m = times.shape
    t00 = times[0, 0]
    D = (times[-1, 0] - t00) / (n - 1) if n > 1 else 0.0
    h = (times[0, -1] - t00) / (m - 1) if m > 1 else 0.0
    ideal = t00 + np.arange(n)[:, None] * D + np.arange(m)[None, :] * h
    tol = GRID_ULPS * np.spacing(np.abs(times).max())
    return (float(D), float(h)) if np.abs(times - ideal).max() <= tol else None


def on_grid(times: np.ndarray) -> bool:
    """``True`` when :class:`Phasors` adds angles for ``times`` (n, m): a regular grid
    (:func:`regular_grid`) of at least ``2 FINE`` rows."""
    return times.shape[0] >= 2 * FINE and regular_grid(times) is not None


class Phasors:
    """``cos`` and ``sin`` of ``omega_i t + eps_i`` at ``times`` (n, m), one row at a time.

    On a regular grid (:func:`regular_grid`) of at least ``2 FINE`` rows, by angle addition:
    the phasors at ``t[0, 0] + FINE a D`` (directly), of ``omega b D`` (``b < FINE``) and of
    ``omega j h``, combined as ``cos(x + y) = cos x cos y - sin x sin y``,
    ``sin(x + y) = sin x cos y + cos x sin y``: ``2 N (n / FINE + FINE + m)`` sines and cosines
    instead of ``2 N n m``. Each addition rounds to about an ulp of 1; the direct evaluation
    rounds the phase itself, by about an ulp of ``omega t`` (5e-13 rad at 4000 rad), so both
    agree to ~1e-12 (``tests/sim/test_fast_paths.py``). Otherwise (irregular or few times)
    directly, as ``cos(omega * t + eps)``.

    The rows are combined when asked for (:meth:`row`): a block of periods then holds
    ``(n + m) N`` numbers instead of ``2 n m N`` (65 MB for 512 periods of 20 sub-steps and 200
    waves), whose first touch costs more than the sums. Each number is the same product as in
    :meth:`all`, so a row is the very numbers of that row of :meth:`all`.
    """

    def __init__(self, omega: np.ndarray, eps: np.ndarray, times):
        times = np.asarray(times, float)
        n, m = times.shape
        self.shape = (n, m, omega.size)
        self._direct = None
        if not on_grid(times):
            A = omega[None, None, :] * times[:, :, None] + eps[None, None, :]
            self._direct = np.cos(A), np.sin(A)
            return
        D, h = regular_grid(times)
        n_coarse = -(-n // FINE)
        coarse = omega[None, :] * (times[0, 0] + FINE * D * np.arange(n_coarse)[:, None]) + eps
        fine = omega[None, :] * (D * np.arange(FINE)[:, None])
        sub = omega[None, :] * (h * np.arange(m)[:, None])
        cc, sc = np.cos(coarse)[:, None, :], np.sin(coarse)[:, None, :]
        cf, sf = np.cos(fine)[None], np.sin(fine)[None]
        N = omega.size
        self._ck = (cc * cf - sc * sf).reshape(-1, N)[:n]              # (n, N): period starts
        self._sk = (sc * cf + cc * sf).reshape(-1, N)[:n]
        self._cs, self._ss = np.cos(sub), np.sin(sub)                  # (m, N): sub-steps

    def __len__(self) -> int:
        return self.shape[0]

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``cos`` and ``sin`` at the times of row ``i``: two arrays (m, N)."""
        if self._direct is not None:
            return self._direct[0][i], self._direct[1][i]
        ck, sk, cs, ss = self._ck[i], self._sk[i], self._cs, self._ss
        return ck * cs - sk * ss, sk * cs + ck * ss

    def cos_row(self, i: int) -> np.ndarray:
        """``cos`` at the times of row ``i`` (m, N), without the sines."""
        if self._direct is not None:
            return self._direct[0][i]
        return self._ck[i] * self._cs - self._sk[i] * self._ss

    def all(self) -> tuple[np.ndarray, np.ndarray]:
        """``cos`` and ``sin`` of every row: two arrays (n, m, N)."""
        if self._direct is not None:
            return self._direct
        ck, sk = self._ck[:, None, :], self._sk[:, None, :]
        cs, ss = self._cs[None], self._ss[None]
        return ck * cs - sk * ss, sk * cs + ck * ss


def phasors(omega: np.ndarray, eps: np.ndarray, times) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of ``omega_i t + eps_i`` at ``times`` (n, m): two arrays (n, m, N),
    :meth:`Phasors.all` (by angle addition on the closed loop's grid)."""
    return Phasors(omega, eps, times).all()
