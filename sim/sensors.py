"""Sensors: what the controller is told about the plant.

A sensor has ``reset(t0, x0, xdot0)``, ``measure(t, x, xdot) -> Measurement`` and ``describe()``,
where ``x`` is the true 12-state and ``xdot`` its true derivative. A sensor with noise also has
``reseed(seed)`` (the simulator calls it with the run's seed); one whose ``measure`` ignores
``xdot`` says so with ``uses_xdot = False`` (the loop then passes ``None``).

* :class:`IdealSensor` — the true state, exact velocities and accelerations.
* :class:`GPSCompassSensor` — the paper's measurement chain (Sec. II and IV-B): position by GPS
  and heading by compass with white noise, a causal low-pass Butterworth filter stepped sample by
  sample, velocities and accelerations by differencing consecutive filtered samples (divided by
  the GPS time step), ``nu = R(psi)^T eta_dot``. The jets report their thrust and angle
  (passed through).

:func:`make_sensor` builds either by name (``"ideal"``, ``"gps"``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from model import wrap_to_pi
from model.numeric import NumericFunction
from model.validation import check_choice, check_int, check_range
from ocp.interface import Measurement, config_from_settings

from .streams import STREAM_SENSOR, random_stream, seed_entropy


class IdealSensor:
    """The true state, with exact inertial velocity and acceleration.

    Parameters
    ----------
    platform : model.Platform
        Supplies the kinematics d/dt (R nu) for the acceleration.
    """

    name = "ideal"
    #: :meth:`measure` reads ``xdot`` (the loop computes it before each measurement).
    uses_xdot = True

    def __init__(self, platform):
        self._eta_ddot = NumericFunction(platform.eta_ddot)   # bit-identical, no DM round trip

    def reset(self, t0: float, x0, xdot0) -> None:
        """Stateless."""

    def measure(self, t: float, x, xdot) -> Measurement:
        x = np.asarray(x, float)
        eta_ddot = self._eta_ddot(x, xdot).reshape(3)
        return Measurement(t=t, eta=x[0:3], nu=x[3:6], eta_dot=np.asarray(xdot)[0:3],
                           eta_ddot=eta_ddot, J=x[6:9], phi=x[9:12])

    def describe(self) -> dict:
        return {"kind": self.name}


class ButterworthFilter:
    """Causal low-pass Butterworth filter on several channels, stepped one sample at a time.

    Designed by :func:`scipy.signal.butter` (bilinear transform with pre-warping, so the -3 dB
    point is exactly at ``cutoff_hz``) as second-order sections; each :meth:`step` advances the
    sections' transposed direct form II by one sample per channel, the recursion of
    :func:`scipy.signal.sosfilt` written out on Python floats: the same operations in the same
    order, so bit-identical to it (``tests/sim/test_sensors.py`` checks), without its ~100 us of
    array handling per call.

    Parameters
    ----------
    order : int
        Filter order, in [1, 8].
    cutoff_hz : float
        -3 dB frequency [Hz], below the Nyquist frequency ``0.5 / sample_time``.
    sample_time : float
        Sample interval [s].
    n_channels : int
        Number of channels filtered side by side.
    """

    def __init__(self, order: int, cutoff_hz: float, sample_time: float, n_channels: int = 1):
        self.order = check_int("filter_order", order, 1, 8)
        self.sample_time = check_range("sample_time", sample_time, 0.0, 10.0, " s", low_open=True)
        nyq = 0.5 / self.sample_time
        self.cutoff_hz = check_range("cutoff_hz", cutoff_hz, 0.0, nyq, " Hz", low_open=True,
                                     high_open=True)
        self.n_channels = check_int("n_channels", n_channels, 1)
        self.sos = scipy.signal.butter(self.order, self.cutoff_hz, btype="low", output="sos",
                                       fs=1.0 / self.sample_time)
        self._zi_unit = scipy.signal.sosfilt_zi(self.sos)                 # (n_sections, 2)
        # (b0, b1, b2, a1, a2) per section as floats (a0 = 1 in butter's sections)
        self._coef = [tuple(float(c) for c in (row[0], row[1], row[2], row[4], row[5]))
                      for row in self.sos]
        self._z = None                                   # per channel, per section: [z0, z1]

    @property
    def zi(self) -> np.ndarray | None:
        """The sections' state (n_sections, n_channels, 2), as :func:`scipy.signal.sosfilt`
        takes it; ``None`` before :meth:`reset`."""
        if self._z is None:
            return None
        return np.array(self._z).transpose(1, 0, 2)

    def reset(self, y0) -> None:
        """Start in the steady state of a constant input ``y0`` (one value per channel)."""
        y0 = np.broadcast_to(np.asarray(y0, float), (self.n_channels,))
        zi = self._zi_unit[:, None, :] * y0[None, :, None]               # (n_sections, C, 2)
        self._z = [[[float(v) for v in zi[s, c]] for s in range(zi.shape[0])]
                   for c in range(self.n_channels)]

    def step(self, x) -> np.ndarray:
        """Filter one sample per channel; returns the filtered values (n_channels,)."""
        return np.array(self.step_values(np.asarray(x, float).reshape(self.n_channels).tolist()))

    def step_values(self, x: list) -> list:
        """:meth:`step` on a list of floats (one per channel), returning a list of floats."""
        if self._z is None:
            raise RuntimeError("call reset(y0) before step()")
        y = []
        for xc, sections in zip(x, self._z, strict=True):
            for (b0, b1, b2, a1, a2), z in zip(self._coef, sections, strict=True):
                # scipy's _sosfilt, operation for operation
                xn = b0 * xc + z[0]
                z[0] = b1 * xc - a1 * xn + z[1]
                z[1] = b2 * xc - a2 * xn
                xc = xn
            y.append(xc)
        return y

    def response(self, f_hz) -> np.ndarray:
        """Complex frequency response of the digital design at ``f_hz`` [Hz]."""
        _, h = scipy.signal.sosfreqz(self.sos, worN=np.atleast_1d(np.asarray(f_hz, float)),
                                     fs=1.0 / self.sample_time)
        return h

    def analog_gain(self, f_hz) -> np.ndarray:
        """Gain ``1 / sqrt(1 + (f/f_c)^(2n))`` of the analog Butterworth prototype."""
        f = np.asarray(f_hz, float)
        return 1.0 / np.sqrt(1.0 + (f / self.cutoff_hz) ** (2 * self.order))

    def group_delay(self, f_hz: float = 0.0) -> float:
        """Group delay [s] at ``f_hz`` (the lag the filter adds to slow motion at f -> 0)."""
        f = max(float(f_hz), 1e-4 * self.cutoff_hz)
        df = 1e-3 * f
        ph = np.unwrap(np.angle(self.response([f - df, f + df])))
        return float(-(ph[1] - ph[0]) / (2.0 * math.pi * 2.0 * df))


class FiniteDifference:
    """Backward difference ``(y[k] - y[k-1]) / dt`` of a stepped signal (several channels).

    For a smooth signal the estimate is the derivative half a step back, ``y'(t - dt/2)``, with
    error ``|y'''| dt^2 / 24``; against ``y'(t)`` the error is ``|y''| dt / 2 + O(dt^2)``. For a
    sinusoid ``A sin(omega t)`` the estimate is ``A omega sinc(omega dt / 2)
    cos(omega (t - dt/2))`` exactly (``sinc(z) = sin(z)/z``).
    """

    def __init__(self, n_channels: int = 1):
        self.n_channels = n_channels
        self._y = None          # lists of floats: the sensor steps it on floats
        self._d = None

    def reset(self, y0, d0=None) -> None:
        """Start at ``y0`` with the derivative ``d0`` (default 0) until the first step."""
        self._y = np.broadcast_to(np.asarray(y0, float), (self.n_channels,)).tolist()
        self._d = ([0.0] * self.n_channels if d0 is None
                   else np.broadcast_to(np.asarray(d0, float), (self.n_channels,)).tolist())

    @property
    def value(self) -> np.ndarray:
        """The latest derivative estimate."""
        return np.array(self._d)

    @property
    def values(self) -> list:
        """The latest derivative estimate as the list of floats it is kept in (do not modify)."""
        return self._d

    def step(self, y, dt: float) -> np.ndarray:
        return np.array(self.step_values(np.asarray(y, float).reshape(self.n_channels).tolist(),
                                         dt))

    def step_values(self, y: list, dt: float) -> list:
        """:meth:`step` on a list of floats, returning the estimate as a list of floats."""
        self._d = [(a - b) / dt for a, b in zip(y, self._y, strict=True)]
        self._y = list(y)
        return self._d


@dataclass(frozen=True)
class GPSCompassConfig:
    """Settings of :class:`GPSCompassSensor`.

    Attributes
    ----------
    position_std : float
        Standard deviation of the white GPS noise on x and y [m], in [0, 10]; 0.1 m.
    heading_std : float
        Standard deviation of the white compass noise [rad], in [0, 0.5]; 0.2 deg.
    filter_order : int
        Order of the Butterworth low-pass, in [1, 8]; 4.
    cutoff_hz : float
        Its -3 dB frequency [Hz], in (0, Nyquist); 0.1 Hz.
    sample_time : float or None
        GPS/compass sample interval [s]; ``None`` (default) takes the interval of the calls
        (the simulator measures once per control period, 0.1 s = 10 Hz for the shipped
        controllers, and the paper differences "by the time step of the GPS").

    Notes
    -----
    Noise. GPS: 0.1 m per axis is the sample-to-sample (white) noise of a differential GNSS
    receiver with carrier smoothing; its slowly varying bias (multipath, atmosphere, ~1 m) would
    be a coloured error, not modelled: a DP controller cannot tell it from a real offset.
    Compass: 0.2 deg, a gyro or satellite compass of DP class.

    Filter. The platform's closed loops have bandwidths of 0.025-0.08 rad/s (0.004-0.013 Hz,
    time scales ~100 s); the waves' first-order motion sits at 0.15-1 Hz (``T_p = 3.4 s``,
    peak 0.29 Hz, position amplitude ~1 cm but velocity ~2 cm/s and acceleration ~5 cm/s^2) and
    the noise is white up to the 5 Hz Nyquist frequency. A 4th-order Butterworth at 0.1 Hz
    passes the control band with a lag of 4.2 s (group delay at f -> 0; 12 deg of phase at
    0.05 rad/s), and attenuates the wave peak 80 times (gain 0.012 at 0.3 Hz). Differencing at
    10 Hz then gives, for 0.1 m of position noise, about 6 mm/s of velocity noise and
    4 mm/s^2 of acceleration noise. A 2nd-order filter at the same cut-off would give 9 mm/s and
    23 mm/s^2 (its roll-off is too slow for a double difference) and pass 11 % of the wave
    motion; a 0.2-0.5 Hz cut-off would pass the waves (gain 0.2-1 at the peak).
    """

    position_std: float = 0.1
    heading_std: float = math.radians(0.2)
    filter_order: int = 4
    cutoff_hz: float = 0.1
    sample_time: float | None = None

    def __post_init__(self) -> None:
        check_range("position_std", self.position_std, 0.0, 10.0, " m")
        check_range("heading_std", self.heading_std, 0.0, 0.5, " rad")
        object.__setattr__(self, "filter_order", check_int("filter_order", self.filter_order, 1, 8))
        check_range("cutoff_hz", self.cutoff_hz, 0.0, 50.0, " Hz", low_open=True)
        if self.sample_time is not None:
            check_range("sample_time", self.sample_time, 0.0, 10.0, " s", low_open=True)
            if self.cutoff_hz >= 0.5 / self.sample_time:
                raise ValueError(f"cutoff_hz={self.cutoff_hz:g} Hz is not allowed; it must be "
                                 f"below the Nyquist frequency {0.5 / self.sample_time:g} Hz")


class GPSCompassSensor:
    """GPS position and compass heading, white noise, Butterworth low-pass, differenced rates.

    Parameters
    ----------
    platform : model.Platform
        Supplies the true initial acceleration (the sensor starts settled).
    config : GPSCompassConfig, optional
    seed : int, optional
        Seed of the noise (stream ``STREAM_SENSOR`` of the seed, independent of the
        environment's); :meth:`reseed` changes it, :meth:`reset` restarts the same noise.

    Notes
    -----
    At ``reset`` the filter is in the steady state of the true initial pose, and the velocity and
    acceleration estimates start at their true values (as if the sensor had been running on a
    platform in that state). The heading is unwrapped from the compass readings (continuous
    through +-pi, anchored at the true initial heading) before filtering. The sample interval is
    fixed by the first two calls (or ``config.sample_time``); a later call at another interval
    raises ``ValueError``; a call at the same time as the last returns the last measurement.
    """

    name = "gps"
    #: :meth:`measure` ignores ``xdot`` (it differences the filtered pose): the loop need not
    #: compute it (only :meth:`reset` reads it).
    uses_xdot = False

    def __init__(self, platform, config: GPSCompassConfig | None = None, seed: int | None = 0):
        self.config = config if config is not None else GPSCompassConfig()
        self._eta_ddot = platform.eta_ddot
        self.filter = None
        self._entropy = seed_entropy(seed)
        self._rng = None
        self._last = None

    def reseed(self, seed: int | None) -> None:
        """Use the noise stream of ``seed`` from the next :meth:`reset` on."""
        self._entropy = seed_entropy(seed)

    def reset(self, t0: float, x0, xdot0) -> None:
        x0 = np.asarray(x0, float)
        xdot0 = np.asarray(xdot0, float)
        self._rng = random_stream(self._entropy, STREAM_SENSOR)
        eta0 = x0[0:3].copy()
        self._psi_raw = float(eta0[2])                 # unwrapped compass reading
        self._eta0 = eta0
        self._t = float(t0)
        self._dt = self.config.sample_time
        self.filter = None
        if self._dt is not None:
            self._design(self._dt)
        self._vel = FiniteDifference(3)
        self._acc = FiniteDifference(3)
        eta_dot0 = xdot0[0:3]
        self._vel.reset(eta0, eta_dot0)
        self._acc.reset(eta_dot0, np.asarray(self._eta_ddot(x0, xdot0)).reshape(3))
        self._last = self._measurement(t0, eta0.tolist(), x0)

    def _design(self, dt: float) -> None:
        cfg = self.config
        if cfg.cutoff_hz >= 0.5 / dt:
            raise ValueError(f"cutoff_hz={cfg.cutoff_hz:g} Hz is not below the Nyquist frequency "
                             f"{0.5 / dt:g} Hz of the {dt:g} s sample interval")
        self.filter = ButterworthFilter(cfg.filter_order, cfg.cutoff_hz, dt, 3)
        self.filter.reset(self._eta0)

    def _measurement(self, t, eta: list, x) -> Measurement:
        """The measurement of the filtered pose ``eta`` (floats) and the estimates (floats, as
        the filter and the differences are stepped: the numbers of the array arithmetic)."""
        eta_dot = self._vel.values
        c, s = math.cos(eta[2]), math.sin(eta[2])
        nu = [c * eta_dot[0] + s * eta_dot[1], -s * eta_dot[0] + c * eta_dot[1],
              eta_dot[2]]                            # R(psi)^T eta_dot (eq. 4), filtered psi
        return Measurement.from_values(t, [*eta, *nu, *eta_dot, *self._acc.values,
                                           *np.asarray(x, float)[6:12].tolist()])

    def measure(self, t: float, x, xdot) -> Measurement:
        if self._last is None:
            raise RuntimeError("call reset(t0, x0, xdot0) before measure()")
        x = np.asarray(x, float)
        dt = float(t) - self._t
        if dt <= 1e-12:
            return self._last
        if self._dt is None:
            self._dt = dt
        elif abs(dt - self._dt) > 1e-6 * self._dt:
            raise ValueError(f"the sensor is sampled every {self._dt:g} s; a call {dt:g} s after "
                             "the last one breaks its filter and differencing")
        if self.filter is None:
            self._design(self._dt)
        cfg = self.config
        n0, n1, n2 = self._rng.standard_normal(3).tolist()
        x0, x1, psi = x[0:3].tolist()
        # on floats: the same IEEE operations as on the arrays, without their overhead
        pos = (x0 + cfg.position_std * n0, x1 + cfg.position_std * n1)
        compass = wrap_to_pi(psi + cfg.heading_std * n2)               # what a compass shows
        self._psi_raw += float(wrap_to_pi(compass - self._psi_raw))   # unwrap
        eta_f = self.filter.step_values([pos[0], pos[1], self._psi_raw])
        v = self._vel.step_values(eta_f, self._dt)
        self._acc.step_values(v, self._dt)
        self._t = float(t)
        self._last = self._measurement(t, eta_f, x)
        return self._last

    def describe(self) -> dict:
        d = {"kind": self.name, "config": dataclasses.asdict(self.config),
             "seed_entropy": self._entropy, "sample_time_s": self._dt}
        if self.filter is not None:
            d["filter_group_delay_s"] = self.filter.group_delay(0.0)
        return d


#: Every sensor kind :func:`make_sensor` builds.
SENSORS = ("ideal", "gps")
#: The kind a study uses unless told otherwise: GPS and compass.
DEFAULT_SENSOR = "gps"


def available_sensors() -> tuple[str, ...]:
    """The kinds :func:`make_sensor` builds (:data:`SENSORS`)."""
    return SENSORS


def default_sensor() -> str:
    """The default kind, the GPS/compass sensor (its default settings: :class:`GPSCompassConfig`)."""
    return DEFAULT_SENSOR


def make_sensor(kind: str, platform, **settings):
    """The one factory of sensors.

    Parameters
    ----------
    kind : str
        ``"ideal"`` (no settings) or ``"gps"`` (settings: fields of :class:`GPSCompassConfig`).
    platform : model.Platform
        The controller's (nominal) platform (the measured accelerations use its model).
    **settings
        The kind's settings.

    Notes
    -----
    There is no seed here: the run's seed is given once, to :func:`sim.simulate.simulate` (or
    :func:`sim.simulate.closed_loop`), which reseeds a noisy sensor before the first step.

    Raises
    ------
    ValueError
        For an unknown kind or setting.
    """
    check_choice("sensor", kind, SENSORS)
    if kind == "ideal":
        if settings:
            raise ValueError(f"setting {sorted(settings)[0]!r} is not known to the ideal sensor")
        return IdealSensor(platform)
    return GPSCompassSensor(platform, config_from_settings(GPSCompassConfig, settings))


__all__ = ["DEFAULT_SENSOR", "SENSORS", "ButterworthFilter", "FiniteDifference",
           "GPSCompassConfig", "GPSCompassSensor", "IdealSensor", "available_sensors",
           "default_sensor", "make_sensor"]
