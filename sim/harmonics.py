"""Sums of harmonics in time: the cosines and sines of ``omega_i t + eps_i`` for many times at
once, shared by the sea's waves and gusts (:mod:`sim.sea`).

On the closed loop's sub-step grid (``t[k, j] = t[0, 0] + k D + j h``, announced to
:meth:`sim.environment.SeaEnvironment.plan`) :func:`phasors` builds them by angle addition
from the phasors of a few times, so that a block of periods costs a few thousand sines and
cosines instead of two per harmonic and time.
"""

from __future__ import annotations

import numpy as np

#: Times evaluated at once by the harmonic sums (bounds the (points, times, harmonics) arrays).
CHUNK = 1024
#: Periods per coarse step of :func:`phasors`' angle addition.
FINE = 32
#: Largest deviation of the times from a regular grid, in units of the spacing (ulp) of the
#: largest time, for which :func:`phasors` adds angles (the grid's own rounding is ~1 ulp).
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
    """``True`` when :func:`phasors` adds angles for ``times`` (n, m): a regular grid
    (:func:`regular_grid`) of at least ``2 FINE`` rows."""
    return times.shape[0] >= 2 * FINE and regular_grid(times) is not None


def phasors(omega: np.ndarray, eps: np.ndarray, times) -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` of ``omega_i t + eps_i`` at ``times`` (n, m): two arrays (n, m, N).

    On a regular grid (:func:`regular_grid`) of at least ``2 FINE`` rows, by angle addition:
    the phasors at ``t[0, 0] + FINE a D`` (directly), of ``omega b D`` (``b < FINE``) and of
    ``omega j h``, combined as ``cos(x + y) = cos x cos y - sin x sin y``,
    ``sin(x + y) = sin x cos y + cos x sin y``: ``2 N (n / FINE + FINE + m)`` sines and cosines
    instead of ``2 N n m``. Each addition rounds to about an ulp of 1; the direct evaluation
    rounds the phase itself, by about an ulp of ``omega t`` (5e-13 rad at 4000 rad), so both
    agree to ~1e-12 (``tests/sim/test_fast_paths.py``). Otherwise (irregular or few times)
    directly, as ``cos(omega * t + eps)``.
    """
    times = np.asarray(times, float)
    n, m = times.shape
    if not on_grid(times):
        A = omega[None, None, :] * times[:, :, None] + eps[None, None, :]
        return np.cos(A), np.sin(A)
    D, h = regular_grid(times)
    n_coarse = -(-n // FINE)
    coarse = omega[None, :] * (times[0, 0] + FINE * D * np.arange(n_coarse)[:, None]) + eps
    fine = omega[None, :] * (D * np.arange(FINE)[:, None])
    sub = omega[None, :] * (h * np.arange(m)[:, None])
    cc, sc = np.cos(coarse)[:, None, :], np.sin(coarse)[:, None, :]
    cf, sf = np.cos(fine)[None], np.sin(fine)[None]
    N = omega.size
    ck = (cc * cf - sc * sf).reshape(-1, N)[:n, None, :]            # (n, 1, N): period starts
    sk = (sc * cf + cc * sf).reshape(-1, N)[:n, None, :]
    cs, ss = np.cos(sub)[None], np.sin(sub)[None]                   # (1, m, N): sub-steps
    return ck * cs - sk * ss, sk * cs + ck * ss
