"""The random processes of the realistic sea (Sec. II-A, after Fossen 2011, ch. 8) and their
settings :class:`SeaConfig`: spectra, the Gauss-Markov current, the irregular waves and the
gusty wind. :class:`sim.environment.SeaEnvironment` puts them together as the plant's ``w``
(see :mod:`sim.environment` for the model and its conventions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model import VerenikiParams
from model.validation import check_choice, check_finite, check_int, check_range

from .harmonics import Phasors, chunks, on_grid
from .spectra import WAVE_SPECTRA, WIND_SPECTRA, bin_integrals, jonswap_spectrum

CURRENT_MAX = 0.514  # m/s, 1 kn (Sec. II-A)
CURRENT_MAX_LIMIT = 1.0  # m/s, the largest ``SeaConfig.current_max`` (DNV-ST-0111's 0.75 m/s and more)
WIND_MAX = 7.9       # m/s, 15 kn (Sec. II-A)
HS_MAX = 25.0        # m, above the fully developed sea of Beaufort 11 (22.8 m): capability studies
WIND_MAX_LIMIT = 60.0  # m/s, the largest ``SeaConfig.wind_max`` (above Beaufort 12)
GRAVITY = 9.81       # m/s^2


# --- configuration ---------------------------------------------------------------------------
def _optional_angle(name: str, value):
    return None if value is None else check_finite(name, value)


@dataclass(frozen=True)
class SeaConfig:
    """Settings of :class:`SeaEnvironment` (defaults: the paper's conditions, pushing hard).

    Attributes
    ----------
    current_speed : float
        Mean current speed [m/s], in [0, ``current_max``].
    current_std : float
        Stationary standard deviation of the Gauss-Markov current speed [m/s], in
        [0, ``current_max``].
    current_max : float
        Largest current speed [m/s], in (0, 1]: the current is held in [0, ``current_max``];
        default 0.514 (1 kn, the paper's bound; capability studies raise it).
    current_time_constant : float
        Correlation time ``1/mu`` of the current process [s], in (0, 1e5].
    current_direction_std : float
        Stationary standard deviation of a slowly wandering current direction [rad], in
        [0, pi]; 0 (default) keeps the direction constant. Same time constant as the speed.
    current_dt : float
        Grid step of the current process [s], in (0, 60]; linear interpolation in between.
    hs : float
        Significant wave height ``H_s = 4 sqrt(m0)`` [m], in [0, 25]; 0 switches the waves off.
        Douglas sea states 0-2 (the paper's) mean ``H_s`` <= 0.5 m.
    tp : float
        Peak period ``T_p`` [s], in (0, 25]; the sea must not break: the steepness
        ``2 pi H_s / (g T_p^2)`` must be <= 1/15 (DNV-RP-C205).
    spectrum : str
        ``"jonswap"`` or ``"pm"`` (modified Pierson-Moskowitz, i.e. ``gamma = 1``).
    gamma : float
        JONSWAP peak-enhancement factor [-], in [1, 7].
    n_waves : int
        Number of wave harmonics, in [1, 5000].
    wave_band : tuple of 2 float
        Synthesised band of ``omega / omega_p``, ``0 < low < 1 < high <= 10``. The band's share
        of the spectrum's ``m0`` is reported by ``describe()`` (99.3 % for the defaults).
    wind_speed : float
        Mean (one-hour) wind speed at 10 m [m/s], in [0, ``wind_max``].
    wind_max : float
        Largest wind speed [m/s], in (0, 60]: the gusty wind is held in [0, ``wind_max``].
        Default 7.9 (15 kn, the paper's bound); the capability study raises it for storms.
    wind_spectrum : str
        ``"norsok"`` or ``"harris"``.
    n_wind : int
        Number of gust harmonics, in [1, 5000].
    wind_band_hz : tuple of 2 float
        Synthesised gust band [Hz], ``0 < low < high <= 5``. Slower variations than the lowest
        frequency (default 1/2000 Hz) are part of the mean over a 600 s task.
    direction : float or None
        Common direction every process pushes towards, in {I} [rad]; ``None`` (default) takes
        the task's :attr:`sim.tasks.Task.disturbance_direction`.
    current_direction, wave_direction, wind_direction : float or None
        Per-process overrides of ``direction`` [rad].
    frozen : bool
        ``True``: current and wind are held at their mean speeds and directions (no
        Gauss-Markov process, no gusts); the waves are as configured (``hs = 0`` for none).

    Notes
    -----
    Defaults. *Current*: 0.4 m/s mean, 0.05 m/s standard deviation, 300 s correlation time:
    a strong current near the paper's 0.514 m/s bound that visibly wanders over a task; about
    5.7 kN of drag. *Wind*: 6 m/s mean with NORSOK gusts (standard deviation 0.51 m/s, 0.46 m/s
    of it in the synthesised band), held <= 7.9 m/s; about 3 kN. *Waves*: ``H_s = 0.5 m`` (the
    top of Douglas 2) and ``T_p = 3.4 s`` with the JONSWAP ``gamma = 3.3``: the JONSWAP fetch
    laws (``g H_s/U^2 = 0.0016 (g F/U^2)^0.5``, ``omega_p = 22 (g^2/(U F))^(1/3)``) give
    ``H_s = 0.50 m`` and ``T_p = 3.40 s`` for the default 6 m/s wind over a 27 km fetch, so wind
    and sea are consistent.
    """

    current_speed: float = 0.4
    current_std: float = 0.05
    current_max: float = CURRENT_MAX
    current_time_constant: float = 300.0
    current_direction_std: float = 0.0
    current_dt: float = 1.0
    hs: float = 0.5
    tp: float = 3.4
    spectrum: str = "jonswap"
    gamma: float = 3.3
    n_waves: int = 200
    wave_band: tuple = (0.5, 3.5)
    wind_speed: float = 6.0
    wind_max: float = WIND_MAX
    wind_spectrum: str = "norsok"
    n_wind: int = 150
    wind_band_hz: tuple = (5e-4, 0.5)
    direction: float | None = None
    current_direction: float | None = None
    wave_direction: float | None = None
    wind_direction: float | None = None
    frozen: bool = False

    def __post_init__(self) -> None:
        check_range("current_max", self.current_max, 0.0, CURRENT_MAX_LIMIT, " m/s",
                    low_open=True)
        check_range("current_speed", self.current_speed, 0.0, self.current_max, " m/s")
        check_range("current_std", self.current_std, 0.0, self.current_max, " m/s")
        check_range("current_time_constant", self.current_time_constant, 0.0, 1e5, " s",
                    low_open=True)
        check_range("current_direction_std", self.current_direction_std, 0.0, math.pi, " rad")
        check_range("current_dt", self.current_dt, 0.0, 60.0, " s", low_open=True)
        check_range("hs", self.hs, 0.0, HS_MAX, " m")
        check_range("tp", self.tp, 0.0, 25.0, " s", low_open=True)
        steep = 2.0 * math.pi * self.hs / (GRAVITY * self.tp**2)
        if steep > 1.0 / 15.0:
            raise ValueError(f"tp={self.tp:g} s is too short for hs={self.hs:g} m: the sea would "
                             f"break (steepness 2 pi hs/(g tp^2) = {steep:.3f} must be <= 1/15); "
                             f"use tp >= {math.sqrt(15 * 2 * math.pi * self.hs / GRAVITY):.2f} s")
        check_choice("spectrum", self.spectrum, WAVE_SPECTRA)
        check_range("gamma", self.gamma, 1.0, 7.0)
        object.__setattr__(self, "n_waves", check_int("n_waves", self.n_waves, 1, 5000))
        band = _pair("wave_band", self.wave_band)
        if not (0.0 < band[0] < 1.0 < band[1] <= 10.0):
            raise ValueError(f"wave_band={band} is not allowed; it must satisfy "
                             "0 < low < 1 < high <= 10 (multiples of the peak frequency)")
        object.__setattr__(self, "wave_band", band)
        check_range("wind_max", self.wind_max, 0.0, WIND_MAX_LIMIT, " m/s", low_open=True)
        check_range("wind_speed", self.wind_speed, 0.0, self.wind_max, " m/s")
        check_choice("wind_spectrum", self.wind_spectrum, WIND_SPECTRA)
        object.__setattr__(self, "n_wind", check_int("n_wind", self.n_wind, 1, 5000))
        wb = _pair("wind_band_hz", self.wind_band_hz)
        if not (0.0 < wb[0] < wb[1] <= 5.0):
            raise ValueError(f"wind_band_hz={wb} is not allowed; it must satisfy "
                             "0 < low < high <= 5 Hz")
        object.__setattr__(self, "wind_band_hz", wb)
        for name in ("direction", "current_direction", "wave_direction", "wind_direction"):
            object.__setattr__(self, name, _optional_angle(name, getattr(self, name)))
        if not isinstance(self.frozen, (bool, np.bool_)):
            raise ValueError(f"frozen={self.frozen!r} is not allowed; it must be true or false")


def _pair(name: str, value) -> tuple:
    try:
        a = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a pair of numbers") from None
    if len(a) != 2 or not all(math.isfinite(v) for v in a):
        raise ValueError(f"{name}={value!r} must be two finite numbers (low, high)")
    return a


# --- the three processes ---------------------------------------------------------------------
class GaussMarkovCurrent:
    """Current speed and direction, first-order Gauss-Markov, sampled on a grid.

    Exact discretisation of ``V_c_dot = -mu (V_c - V_mean) + w`` on the grid ``dt``:
    ``V[k+1] - V_mean = a (V[k] - V_mean) + s sqrt(1 - a^2) n[k]``, ``a = exp(-mu dt)``, ``s`` the
    stationary standard deviation, the state held in [0, ``vmax``] m/s after each step (Fossen's
    saturating integrator). Drawn from its own stream in fixed chunks as time advances, so that
    the series does not depend on how it is queried.
    """

    CHUNK = 1024

    def __init__(self, mean: float, std: float, time_constant: float, direction: float,
                 direction_std: float, dt: float, frozen: bool, vmax: float = CURRENT_MAX):
        self.mean, self.std, self.tc, self.vmax = mean, std, time_constant, vmax
        self.direction, self.direction_std = direction, direction_std
        self.dt, self.frozen = dt, frozen
        self._a = math.exp(-dt / time_constant)
        self._rng = None
        self._V = self._B = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        n0 = rng.standard_normal(2)
        v0 = min(max(self.mean + self.std * n0[0], 0.0), self.vmax)
        self._V = [np.array([v0])]
        self._B = [np.array([self.direction + self.direction_std * n0[1]])]
        self._n = 1

    def _extend(self, n_needed: int) -> None:
        a, q = self._a, math.sqrt(1.0 - self._a**2)
        while self._n < n_needed:
            noise = self._rng.standard_normal((2, self.CHUNK))
            V = np.empty(self.CHUNK)
            v = self._V[-1][-1]
            for k in range(self.CHUNK):     # the clamp makes this a (cheap, 1 Hz) loop
                v = self.mean + a * (v - self.mean) + self.std * q * noise[0, k]
                v = min(max(v, 0.0), self.vmax)
                V[k] = v
            b0 = self._B[-1][-1] - self.direction
            B = np.empty(self.CHUNK)
            for k in range(self.CHUNK):
                b0 = a * b0 + self.direction_std * q * noise[1, k]
                B[k] = b0
            self._V.append(V)
            self._B.append(self.direction + B)
            self._n += self.CHUNK
        if len(self._V) > 1:
            self._V = [np.concatenate(self._V)]
            self._B = [np.concatenate(self._B)]

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Speed [m/s] and direction [rad] at times ``t`` [s] (arrays like ``t``)."""
        t = np.asarray(t, dtype=float)
        if self.frozen:
            return np.full(t.shape, self.mean), np.full(t.shape, self.direction)
        if self._rng is None:
            raise RuntimeError("call reset(seed) before sampling the environment")
        tmax = float(np.max(t)) if t.size else 0.0
        self._extend(int(math.ceil(max(tmax, 0.0) / self.dt)) + 2)
        V, B = self._V[0], self._B[0]
        grid = self.dt * np.arange(V.size)
        return np.interp(t, grid, V), np.interp(t, grid, B)


class IrregularWaves:
    """Long-crested irregular sea: harmonics with random phases and in-bin random frequencies.

    Elevation ``zeta(p, t) = sum_i a_i cos(omega_i t - k_i e.p + eps_i)`` with ``k_i =
    omega_i^2 / g`` (deep water), ``e`` the direction of travel, ``a_i = sqrt(2 int_bin S)`` so
    that ``sum a_i^2 / 2`` is the band's ``m0`` (``S`` is normalised numerically to ``H_s^2/16``
    over the whole spectrum). Airy kinematics: horizontal velocity ``a omega e^{kz} cos(.)`` and
    acceleration ``-a omega^2 e^{kz} sin(.)`` along ``e``, averaged over the draft
    ``H_lc + (H_uc - h)`` with the weights of the Morison terms of eq. (2): the projected width
    ``R(z)`` for the velocity (drag) and the section ``R(z)^2`` for the acceleration (inertia).

    Doppler shift by the current and second-order (drift) forces are not modelled; at
    ``T_p = 3.4 s`` (wavelength 18 m) the cylinders' diameters (4.4 m, 6.8 m) are a quarter to a
    third of a wavelength, where diffraction would reduce the inertia force: we keep Morison's
    equation as the paper does (conservative).
    """

    def __init__(self, cfg: SeaConfig, direction: float, params: VerenikiParams):
        self.cfg = cfg
        self.direction = direction
        self.e = np.array([math.cos(direction), math.sin(direction)])
        self.enabled = cfg.hs > 0
        gamma = 1.0 if cfg.spectrum == "pm" else cfg.gamma
        self.omega_p = 2.0 * math.pi / cfg.tp
        raw = lambda w: jonswap_spectrum(w, cfg.hs, cfg.tp, gamma)  # noqa: E731
        # normalise the shape numerically: m0 = H_s^2/16 over (0.1, 12) omega_p
        edges = self.omega_p * np.linspace(0.1, 12.0, 2001)
        m0_raw = float(np.sum(bin_integrals(raw, edges))) if self.enabled else 1.0
        self._scale = (cfg.hs**2 / 16.0) / m0_raw if self.enabled else 0.0
        self.spectrum = lambda w: self._scale * raw(w)  # noqa: E731
        lo, hi = cfg.wave_band
        self.edges = self.omega_p * np.linspace(lo, hi, cfg.n_waves + 1)
        self.band_m0 = float(np.sum(bin_integrals(self.spectrum, self.edges)))
        self.m0 = cfg.hs**2 / 16.0
        # draft sections of eq. (2): upper cylinder (R_uc, H_uc - h), lower (R_lc, H_lc)
        self._sections = ((params.R_uc, 0.0, params.H_uc - params.h),
                          (params.R_lc, params.H_uc - params.h, params.H_uc - params.h + params.H_lc))
        self.omega = self.k = self.amp = self.eps = None

    def depth_factors(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Draft averages of ``e^{kz}`` weighted by ``R(z)`` (drag) and ``R(z)^2`` (inertia)."""
        k = np.asarray(k, dtype=float)
        num_v = np.zeros_like(k)
        num_a = np.zeros_like(k)
        den_v = den_a = 0.0
        for R, top, bottom in self._sections:   # depths below the surface [m]
            integral = (np.exp(-k * top) - np.exp(-k * bottom)) / k
            num_v += R * integral
            num_a += R**2 * integral
            den_v += R * (bottom - top)
            den_a += R**2 * (bottom - top)
        return num_v / den_v, num_a / den_a

    def reset(self, rng: np.random.Generator) -> None:
        n = self.cfg.n_waves
        u = rng.random(n)
        self.eps = 2.0 * math.pi * rng.random(n)
        self.omega = self.edges[:-1] + u * np.diff(self.edges)
        self.k = self.omega**2 / GRAVITY
        self.amp = np.sqrt(2.0 * bin_integrals(self.spectrum, self.edges))
        fv, fa = self.depth_factors(self.k)
        self._av = self.amp * self.omega * fv
        self._aa = self.amp * self.omega**2 * fa

    def _phase(self, t, xy) -> np.ndarray:
        """Phases (n_points, n_waves, n_t) at positions ``xy`` (n_points, 2) and times ``t``."""
        if self.omega is None:
            raise RuntimeError("call reset(seed) before sampling the environment")
        proj = np.asarray(xy, float).reshape(-1, 2) @ self.e                    # (P,)
        return (self.omega[None, :, None] * np.asarray(t, float)[None, None, :]
                - (self.k[None, :] * proj[:, None])[:, :, None] + self.eps[None, :, None])

    def elevation(self, t, xy=(0.0, 0.0)) -> np.ndarray:
        """Surface elevation [m] at times ``t`` (n_t,) for positions ``xy`` (P, 2): (P, n_t)."""
        t = np.atleast_1d(np.asarray(t, float))
        if not self.enabled:
            return np.zeros((np.asarray(xy).reshape(-1, 2).shape[0], t.size))
        out = []
        for s in chunks(t.size):
            out.append(np.cos(self._phase(t[s], xy).transpose(0, 2, 1)) @ self.amp)
        return np.concatenate(out, axis=1)

    def time_factors(self, t) -> np.ndarray:
        """The time-only half of the kinematics at times ``t`` (n_t,): (2 n_waves, 2 n_t).

        With ``A_i = omega_i t + eps_i`` and ``B_i = k_i e.p`` the phase is ``A_i - B_i`` and
        ``cos(A - B) = cos A cos B + sin A sin B``, ``sin(A - B) = sin A cos B - cos A sin B``,
        so the draft-averaged velocity and acceleration at positions ``p`` are
        ``[cos B, sin B] @ time_factors(t)``: rows ``(cos B | sin B)``, columns
        ``(velocity | acceleration)`` of each time.
        """
        return np.ascontiguousarray(
            self.time_factors_periods(np.asarray(t, float).reshape(1, -1))[0].T)

    def time_factors_periods(self, times) -> TimeFactors:
        """:meth:`time_factors` of each row of ``times`` (n, m), from one :class:`Phasors` of
        all rows: ``[i]`` is the transposed (2 m, 2 n_waves) array, the numbers of
        ``time_factors(times[i]).T``, computed when asked for (:class:`TimeFactors`)."""
        if self.omega is None:
            raise RuntimeError("call reset(seed) before sampling the environment")
        return TimeFactors(Phasors(self.omega, self.eps, times), self._av, self._aa)

    def space_factors(self, xy) -> np.ndarray:
        """``[cos B, sin B]`` (P, 2 n_waves), ``B = k e.p``, at positions ``xy`` (P, 2) in {I}."""
        proj = np.asarray(xy, float).reshape(-1, 2) @ self.e                    # (P,)
        B = proj[:, None] * self.k[None, :]
        return np.concatenate([np.cos(B), np.sin(B)], axis=1)

    def kinematics(self, t, xy, factors=None) -> tuple[np.ndarray, np.ndarray]:
        """Draft-averaged velocity [m/s] and acceleration [m/s^2] along the direction of travel.

        Returns two arrays (P, n_t) for positions ``xy`` (P, 2) in {I} and times ``t`` (n_t,).
        The harmonics' phase is split into its time and space parts (:meth:`time_factors`):
        ``2 P N + 2 n_t N`` sines and cosines instead of ``2 P n_t N``. ``factors``: the
        ``time_factors(t)`` of a plan (``time_factors_periods(...)[i].T``), used as given.
        """
        if factors is not None and self.enabled:          # the closed loop's planned period
            # one layout (C order) for a planned and an unplanned period: BLAS sums them alike
            out = self.space_factors(xy) @ np.ascontiguousarray(factors)
            n_t = out.shape[1] // 2
            return out[:, :n_t], out[:, n_t:]
        t = np.atleast_1d(np.asarray(t, float))
        P = np.asarray(xy).reshape(-1, 2).shape[0]
        if not self.enabled:
            z = np.zeros((P, t.size))
            return z, z.copy()
        space = self.space_factors(xy)
        vs, accs = [], []
        for s in chunks(t.size):
            out = space @ self.time_factors(t[s])
            vs.append(out[:, :s.stop - s.start])
            accs.append(out[:, s.stop - s.start:])
        if len(vs) == 1:
            return vs[0], accs[0]
        return np.concatenate(vs, axis=1), np.concatenate(accs, axis=1)


class TimeFactors:
    """The waves' time factors (:meth:`IrregularWaves.time_factors`) of a plan's periods, one
    period at a time: ``[i]`` (2 m, 2 n_waves) from row ``i`` of ``phasors`` and the
    velocity and acceleration amplitudes ``av``, ``aa`` (n_waves,). This layout (rows
    velocity | acceleration per time, columns cos B | sin B) is written contiguously."""

    def __init__(self, phasors: Phasors, av: np.ndarray, aa: np.ndarray):
        self.phasors, self.av, self.aa = phasors, av, aa

    def __len__(self) -> int:
        return len(self.phasors)

    def __getitem__(self, i: int) -> np.ndarray:
        return combine_time_factors(*self.phasors.row(i), self.av, self.aa)


def combine_time_factors(cA: np.ndarray, sA: np.ndarray, av: np.ndarray,
                         aa: np.ndarray) -> np.ndarray:
    """The waves' time factors in :class:`TimeFactors`' layout from the phasors ``cos A``,
    ``sin A`` (..., m, N) and the amplitudes ``av``, ``aa`` (N,): (..., 2 m, 2 N), the same
    products for one period or for many at once."""
    m, N = cA.shape[-2:]
    out = np.empty(cA.shape[:-2] + (2 * m, 2 * N))
    np.multiply(cA, av, out=out[..., :m, :N])          # velocity: times cos B
    np.multiply(sA, av, out=out[..., :m, N:])          # velocity: times sin B
    np.multiply(sA, -aa, out=out[..., m:, :N])         # acceleration: times cos B
    np.multiply(cA, aa, out=out[..., m:, N:])          # acceleration: times sin B
    return out


class GustyWind:
    """Mean wind plus gusts: harmonics of a gust spectrum, random phases, in-bin frequencies.

    ``V(t) = clip(U + sum_i a_i cos(2 pi f_i t + eps_i), 0, 7.9)`` with ``a_i = sqrt(2 int_bin
    S)`` over logarithmic bins of ``wind_band_hz``; the direction is constant (towards).
    """

    def __init__(self, cfg: SeaConfig, direction: float):
        self.cfg = cfg
        self.mean = cfg.wind_speed
        self.direction = direction
        self.frozen = cfg.frozen or cfg.wind_speed == 0.0
        spec = WIND_SPECTRA[cfg.wind_spectrum]
        self.spectrum = lambda f: spec(f, cfg.wind_speed)  # noqa: E731
        lo, hi = cfg.wind_band_hz
        self.edges = np.geomspace(lo, hi, cfg.n_wind + 1)
        self.band_variance = float(np.sum(bin_integrals(self.spectrum, self.edges)))
        # the spectrum's total gust variance, for the record (integrated on a wide log grid)
        wide = np.geomspace(1e-7, 50.0, 4001)
        self.total_variance = float(np.sum(bin_integrals(self.spectrum, wide)))
        self.freq = self.amp = self.eps = None

    def reset(self, rng: np.random.Generator) -> None:
        n = self.cfg.n_wind
        u = rng.random(n)
        self.eps = 2.0 * math.pi * rng.random(n)
        self.freq = self.edges[:-1] + u * np.diff(self.edges)
        self.amp = np.sqrt(2.0 * bin_integrals(self.spectrum, self.edges))

    def gust(self, t) -> np.ndarray:
        """The gust (speed minus mean, unclipped) [m/s] at times ``t``."""
        t = np.atleast_1d(np.asarray(t, float))
        if self.frozen:
            return np.zeros(t.size)
        if self.freq is None:
            raise RuntimeError("call reset(seed) before sampling the environment")
        out = np.empty(t.size)
        for s in chunks(t.size, 4096):
            out[s] = self.amp @ np.cos(2.0 * math.pi * self.freq[:, None] * t[None, s]
                                       + self.eps[:, None])
        return out

    def speed(self, t) -> np.ndarray:
        """Wind speed [m/s] at times ``t``, held in [0, ``wind_max``]."""
        return np.clip(self.mean + self.gust(t), 0.0, self.cfg.wind_max)

    def speed_periods(self, times) -> np.ndarray:
        """:meth:`speed` of each row of ``times`` (n, m), with the harmonics' cosines computed
        for all rows at once: (n, m). On the closed loop's grid (:func:`sim.harmonics.on_grid`)
        by angle addition, equal to ``speed(times[i])`` to ~1e-12; otherwise each row the very
        numbers of ``speed(times[i])``."""
        times = np.asarray(times, float)
        if self.frozen:
            return np.clip(self.mean + np.zeros(times.shape), 0.0, self.cfg.wind_max)
        if self.freq is None:
            raise RuntimeError("call reset(seed) before sampling the environment")
        if on_grid(times):                  # row by row: no (n, m, n_wind) array is held
            rows = Phasors(2.0 * math.pi * self.freq, self.eps, times)
            gust = np.array([rows.cos_row(i) @ self.amp for i in range(len(rows))])
            return np.clip(self.mean + gust, 0.0, self.cfg.wind_max)
        n, m = times.shape
        cos = np.cos(2.0 * math.pi * self.freq[:, None] * times.reshape(1, -1)
                     + self.eps[:, None])
        # one period's columns as their own contiguous matrix: the product speed() computes
        gust = np.array([self.amp @ np.ascontiguousarray(cos[:, i * m:(i + 1) * m])
                         for i in range(n)])
        return np.clip(self.mean + gust, 0.0, self.cfg.wind_max)
