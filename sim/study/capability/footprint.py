"""Pass or fail of a dynamic capability run: does the platform stay inside its footprint?

A run passes when, after the settling time, the platform stays within ``radius_m`` of its
station and within ``heading_tolerance_deg`` of its heading (default the paper's 5 m circle at
+-10 deg, :data:`~sim.study.capability.config.DEFAULT_FOOTPRINT_RADIUS_M`). The judgement keeps
the largest radius and heading error and their ratio to the footprint (the *excursion ratio*:
``<= 1`` passes), so that figures and the search can use how close a case came.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model import VerenikiParams
from model.validation import check_finite, check_range

from ...metrics import pose_errors
from .config import CapabilityConfig
from .seeds import percentiles


@dataclass(frozen=True)
class Footprint:
    """Where the platform must stay after the settling time.

    Attributes
    ----------
    radius_m : float
        Largest distance from the station [m], > 0.
    heading_tolerance_deg : float
        Largest heading error [deg], in (0, 180].
    settling_time_s : float
        Time not judged at the start of a run [s], >= 0: the sea starts at full strength at
        ``t = 0`` and the controller has to build up the mean thrust (its integrators,
        observers and the jets' lags) before the run says anything about the weather.
    """

    radius_m: float = 5.0
    heading_tolerance_deg: float = 10.0
    settling_time_s: float = 300.0

    def __post_init__(self) -> None:
        check_range("radius_m", self.radius_m, 0.0, math.inf, " m", low_open=True,
                    high_open=True)
        check_range("heading_tolerance_deg", self.heading_tolerance_deg, 0.0, 180.0, " deg",
                    low_open=True)
        if check_finite("settling_time_s", self.settling_time_s) < 0:
            raise ValueError(f"settling_time_s={self.settling_time_s:g} s is not allowed; it "
                             "must be >= 0")

    @classmethod
    def from_config(cls, config: CapabilityConfig) -> Footprint:
        """The footprint of a capability analysis's settings."""
        return cls(config.footprint_radius_m, config.heading_tolerance_deg,
                   config.settling_time_s)


def excursions(t, x, eta_target, footprint: Footprint) -> tuple:
    """The radius [m] and heading error [deg] of every sample after the settling time, and the
    judged states (see :func:`judge` for the arguments)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    window = t >= footprint.settling_time_s
    if not np.any(window):
        raise ValueError(f"settling_time_s={footprint.settling_time_s:g} s leaves nothing to "
                         f"judge in a run of {t[-1]:g} s; it must be shorter than the run")
    xs = x[window]
    target = np.asarray(eta_target, float)
    radius, psi_e = pose_errors(xs, target)
    heading = np.degrees(np.abs(psi_e))
    return radius, heading, xs


def judge(t, x, eta_target, footprint: Footprint) -> dict:
    """Judge one run's true trajectory against ``footprint``.

    Parameters
    ----------
    t : (N,) array
        Sample times [s].
    x : (N, >= 9) array
        Plant states (:data:`model.STATE_NAMES`: x, y, psi first, thrusts in columns 6-8).
    eta_target : sequence of 3 float
        The station (x [m], y [m], psi [rad]).
    footprint : Footprint

    Returns
    -------
    dict
        ``passed``, ``max_radius_m``, ``max_heading_error_deg``, ``excursion_ratio`` (the larger
        of radius / radius_m and heading error / tolerance), ``mean_utilisation`` and
        ``max_utilisation`` (per jet, thrust / J_max over the judged window),
        ``judged_from_s`` and the P50, P90 and P99 of the radius and heading error over the
        judged window (:data:`~.seeds.PERCENTILE_KEYS`).
    """
    r, h, xs = excursions(t, x, eta_target, footprint)
    radius, heading = float(np.max(r)), float(np.max(h))
    ratio = max(radius / footprint.radius_m, heading / footprint.heading_tolerance_deg)
    J_max = VerenikiParams().J_max
    return {"passed": bool(ratio <= 1.0 and np.all(np.isfinite(xs[:, :3]))),
            "max_radius_m": radius, "max_heading_error_deg": heading,
            "excursion_ratio": float(ratio),
            "mean_utilisation": (np.mean(xs[:, 6:9], axis=0) / J_max).tolist(),
            "max_utilisation": (np.max(xs[:, 6:9], axis=0) / J_max).tolist(),
            "judged_from_s": float(footprint.settling_time_s), **percentiles(r, h)}
