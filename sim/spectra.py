"""The sea's spectra: waves (JONSWAP and Pierson-Moskowitz, DNV-RP-C205; Fossen 2011, ch. 8)
and wind gusts (NORSOK N-003, Harris), and the integral of a spectrum over frequency bins, from
which :mod:`sim.sea` draws its harmonic components."""

from __future__ import annotations

import math

import numpy as np


def jonswap_spectrum(omega, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP wave spectrum ``S(omega)`` [m^2 s/rad] (DNV-RP-C205 eq. 3.5.5; Fossen eq. 8.63).

    ``S = A_g S_PM(omega) gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2))`` with the
    modified Pierson-Moskowitz ``S_PM = 5/16 H_s^2 omega_p^4 omega^-5 exp(-5/4 (omega_p/omega)^4)``,
    ``sigma`` 0.07 below and 0.09 above ``omega_p = 2 pi / T_p``, ``A_g = 1 - 0.287 ln gamma``.
    ``gamma = 1`` is the modified Pierson-Moskowitz (ITTC two-parameter) spectrum.
    """
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        pm = 5.0 / 16.0 * hs**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (wp / w) ** 4)
        sigma = np.where(w <= wp, 0.07, 0.09)
        peak = gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))
        s = (1.0 - 0.287 * math.log(gamma)) * pm * peak
    return np.where(w > 0, s, 0.0)


def norsok_wind_spectrum(f, mean_speed: float, z: float = 10.0) -> np.ndarray:
    """NORSOK N-003 (Froya) gust spectrum ``S(f)`` [m^2/s^2 per Hz] (Fossen eq. 8.19).

    ``S = 320 (U/10)^2 (z/10)^0.45 / (1 + x^n)^(5/(3n))``, ``x = 172 f (z/10)^(2/3) (U/10)^-0.75``,
    ``n = 0.468``, ``U`` the one-hour mean speed at 10 m [m/s], ``f`` in Hz.
    """
    f = np.asarray(f, dtype=float)
    u = mean_speed / 10.0
    zr = z / 10.0
    n = 0.468
    x = 172.0 * f * zr ** (2.0 / 3.0) * u**-0.75 if u > 0 else np.zeros_like(f)
    return 320.0 * u**2 * zr**0.45 / (1.0 + x**n) ** (5.0 / (3.0 * n))


def harris_wind_spectrum(f, mean_speed: float, z: float = 10.0) -> np.ndarray:
    """Harris gust spectrum ``S(f) = 4 kappa L U / (2 + (L f / U)^2)^(5/6)`` [m^2/s^2 per Hz].

    ``kappa = 0.0026`` (surface drag coefficient), ``L = 1800 m``, ``U`` the mean speed at 10 m
    (Fossen eq. 8.17; ``z`` is accepted for a common signature and not used).
    """
    f = np.asarray(f, dtype=float)
    if mean_speed <= 0:
        return np.zeros_like(f)
    L, kappa = 1800.0, 0.0026
    return 4.0 * kappa * L * mean_speed / (2.0 + (L * f / mean_speed) ** 2) ** (5.0 / 6.0)


WIND_SPECTRA = {"norsok": norsok_wind_spectrum, "harris": harris_wind_spectrum}
WAVE_SPECTRA = ("jonswap", "pm")


def bin_integrals(spectrum, edges: np.ndarray, n_quad: int = 16) -> np.ndarray:
    """Integral of ``spectrum`` over each bin [edges[i], edges[i+1]] (Gauss-Legendre)."""
    xq, wq = np.polynomial.legendre.leggauss(n_quad)
    lo, hi = edges[:-1, None], edges[1:, None]
    pts = 0.5 * (hi - lo) * xq[None, :] + 0.5 * (hi + lo)
    return 0.5 * (hi - lo)[:, 0] * (spectrum(pts) @ wq)


__all__ = ["WAVE_SPECTRA", "WIND_SPECTRA", "bin_integrals", "harris_wind_spectrum",
           "jonswap_spectrum", "norsok_wind_spectrum"]
