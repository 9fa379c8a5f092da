"""The paper's evaluation metrics (Sec. V) from a simulated trajectory.

* ``E = int sum_i P(J_i) dt`` [J], P the jet power curve (linear view);
* ``G = int e dt`` (eq. 101) with ``e = sqrt(x_e^2 + y_e^2 + psi_e^2)`` (eq. 102), psi in rad
  (so G is in "m s" with heading in radians added to metres, as in the paper);
* ``PI = (E/T)(G/T)`` (eq. 103);

plus the time to enter and stay in the target, the maximum distance from the target, the peak
thrust, the share of time the jets sit on their thrust and angle-rate bounds, and the jets' wear
(:func:`wear_metrics`: azimuth travel and reversals, thrust variation, per hour). Integrals use
the trapezoidal rule on the recorded grid (:func:`scipy.integrate.trapezoid`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import trapezoid

from model import PowerCurve, wrap_to_pi

METRIC_KEYS = ("E_J", "G", "PI", "d_max_m", "time_to_target_s", "in_target_at_end",
               "final_position_m", "final_heading_deg", "max_thrust_N", "max_angle_rate_rad_s")


def pose_errors(X: np.ndarray, eta_target) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the distance from the target [m] and the heading error wrapped to
    (-pi, pi] [rad] of the poses in the first three columns of ``X``."""
    d = np.hypot(X[:, 0] - eta_target[0], X[:, 1] - eta_target[1])
    return d, wrap_to_pi(X[:, 2] - eta_target[2])


def inside_target(X: np.ndarray, eta_target, radius: float, heading_tol: float) -> np.ndarray:
    """Boolean per sample: inside the circle and within the heading tolerance."""
    d, psi_e = pose_errors(X, eta_target)
    return (d <= radius) & (np.abs(psi_e) <= heading_tol)


def time_to_target(t: np.ndarray, inside: np.ndarray) -> float | None:
    """First time after which the platform stays inside to the end; ``None`` if out at the end."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    k = 0 if outside.size == 0 else outside[-1] + 1
    return float(t[k])


def energy(t, X, power_curve: PowerCurve) -> float:
    """The jets' energy ``E = int sum_i P(J_i) dt`` [J] over the samples ``t`` of the states
    ``X`` (the trapezoidal rule)."""
    return float(trapezoid(power_curve.power(np.asarray(X, float)[:, 6:9]).sum(axis=1),
                           np.asarray(t, float)))


def energy_by_window(t, X, power_curve: PowerCurve, edges) -> list[float]:
    """:func:`energy` over the windows ``[edges[k], edges[k+1]]`` [s] (each on the samples it
    holds, its ends included; where the edges are sample times, the windows end to end give
    ``E`` of the whole span)."""
    t, X = np.asarray(t, float), np.asarray(X, float)
    edges = np.asarray(edges, float)
    if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
        raise ValueError(f"edges={edges.tolist()} must be at least two increasing times [s]")
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        keep = (t >= lo) & (t <= hi)
        out.append(energy(t[keep], X[keep], power_curve) if keep.sum() > 1 else 0.0)
    return out


def compute_metrics(t, X, U, Xdot, power_curve: PowerCurve, eta_target, radius: float,
                    heading_tol: float, J_max: float, phi_rate_max: float,
                    wear_from_s: float = 0.0) -> dict:
    """All metrics of a run.

    Parameters
    ----------
    t : (N,) array
        Sample times [s].
    X : (N, 12) array
        Plant states at ``t``.
    U : (N, 6) array
        Commands applied from ``t`` on.
    Xdot : (N, 12) array
        True state derivatives at ``t`` (gives the jets' actual angle rates).
    power_curve : model.PowerCurve
    eta_target : sequence of 3 float
    radius, heading_tol : float
        Target circle radius [m] and heading tolerance [rad].
    J_max, phi_rate_max : float
        The jets' bounds [N], [rad/s].
    wear_from_s : float
        Start of the window of the wear metrics [s] (:func:`wear_metrics`; 0: the whole run).
    """
    t = np.asarray(t, float)
    X = np.asarray(X, float)
    U = np.asarray(U, float)
    Xdot = np.asarray(Xdot, float)
    T = float(t[-1] - t[0])
    tgt = np.asarray(eta_target, float)
    E = energy(t, X, power_curve)
    d, psi_e = pose_errors(X, tgt)
    e = np.sqrt(d**2 + psi_e**2)
    G = float(trapezoid(e, t))
    inside = inside_target(X, tgt, radius, heading_tol)
    rate = np.abs(Xdot[:, 9:12])
    on_thrust = U[:, 0:3] >= J_max
    return {
        "E_J": E,
        "G": G,
        "PI": (E / T) * (G / T) if T > 0 else math.nan,
        "d_max_m": float(d.max()),
        "time_to_target_s": time_to_target(t, inside),
        "in_target_at_end": bool(inside[-1]),
        "final_position_m": [float(X[-1, 0]), float(X[-1, 1])],
        "final_heading_deg": float(np.degrees(wrap_to_pi(X[-1, 2]))),
        "max_thrust_N": float(X[:, 6:9].max()),
        "max_commanded_thrust_N": float(U[:, 0:3].max()),
        "max_angle_rate_rad_s": float(rate.max()),
        "thrust_command_on_bound_fraction": on_thrust.mean(axis=0).tolist(),
        "angle_rate_on_bound_fraction": rate_on_bound_fraction(Xdot, phi_rate_max),
        "mean_power_W": E / T if T > 0 else math.nan,
        "final_error_m": float(d[-1]),
        "G_units": "m s (heading error in rad added to metres)",
        **angle_error_metrics(U, X),
        **wear_metrics(t, X, Xdot, phi_rate_max, wear_from_s),
    }


def rate_on_bound_fraction(Xdot, phi_rate_max: float) -> list[float]:
    """Per jet, the share of samples whose actual angle rate sits on its bound ``phi_rate_max``
    [rad/s] (to a relative 1e-6, since the plant clips the rate there exactly)."""
    rate = np.abs(np.asarray(Xdot, float)[:, 9:12])
    return (rate >= phi_rate_max * (1.0 - 1e-6)).mean(axis=0).tolist()


#: Deadband of the azimuth reversals, as a share of the rate bound ``phi_rate_max`` (5 %:
#: 0.042 rad/s = 2.4 deg/s of the paper's 0.84 rad/s). Below the bound a jet turns at its
#: angle error over ``tau_phi`` = 1 s, so a reversal is counted only between two excursions
#: the controller asked for by more than 2.4 deg each way; the slow creep of a jet following the
#: filtered sensor noise stays inside the band. The count depends on this choice (a smaller band
#: counts that creep too); ``benchmarks/wear_table.py`` records it at other deadbands.
REVERSAL_DEADBAND = 0.05


def reversals(rate, deadband: float) -> np.ndarray:
    """Per column, the sign changes of ``rate`` with hysteresis (a Schmitt trigger).

    A column's sign is set when its rate passes ``+deadband`` or ``-deadband`` and kept while
    it stays inside; a reversal is a change of that sign, so a rate going from above
    ``+deadband`` to below ``-deadband`` counts once, however often it crosses zero between.

    Parameters
    ----------
    rate : (N, m) array
        Rates [any unit].
    deadband : float
        Half-width of the band ignored [the unit of ``rate``], >= 0.

    Returns
    -------
    (m,) int array
        Reversals per column.
    """
    rate = np.asarray(rate, float)
    sign = np.where(rate > deadband, 1, np.where(rate < -deadband, -1, 0))
    counts = np.zeros(rate.shape[1], int)
    for j in range(rate.shape[1]):
        s = sign[:, j][sign[:, j] != 0]     # the excursions beyond the band, in order
        counts[j] = int(np.count_nonzero(s[1:] != s[:-1]))
    return counts


#: Per-jet wear metric -> the key of its sum over the three jets (:func:`wear_metrics`).
WEAR_TOTALS = {"azimuth_travel_deg_per_h": "azimuth_travel_total_deg_per_h",
               "azimuth_reversals_per_h": "azimuth_reversals_total_per_h",
               "thrust_variation_kN_per_h": "thrust_variation_total_kN_per_h"}


def wear_metrics(t, X, Xdot, phi_rate_max: float, from_s: float = 0.0,
                 deadband: float = REVERSAL_DEADBAND) -> dict:
    """What wears the jets' azimuth gear and thrust drive, per hour of run.

    On the recorded grid of control steps: within a step the command is held and a jet turns
    monotonically towards its angle (the rate-clipped lag of :func:`model.jet_lag`), so the angle's travel and
    reversals are those of its continuous motion; the thrust's variation is resolved to a step.

    Parameters
    ----------
    t : (N,) array
        Sample times [s].
    X : (N, 12) array
        Plant states (columns 6-8: thrusts J [N]; 9-11: angles phi [rad]).
    Xdot : (N, 12) array
        True state derivatives (columns 9-11: the actual angle rates [rad/s]).
    phi_rate_max : float
        The jets' angle-rate bound [rad/s], > 0.
    from_s : float
        The window starts at the first sample at or after this time [s] (0: the whole run).
    deadband : float
        Deadband of the reversals as a share of ``phi_rate_max`` (:data:`REVERSAL_DEADBAND`).

    Returns
    -------
    dict
        Per jet (lists of 3) and summed over the jets (``*_total_*``), over the window of
        duration ``T_w``: ``azimuth_travel_deg_per_h``, the total variation of phi over
        ``T_w`` [deg/h]; ``azimuth_reversals_per_h``, :func:`reversals` of the actual angle
        rate over ``T_w`` [1/h]; ``thrust_variation_kN_per_h``, the total variation of J over
        ``T_w`` [kN/h]; ``azimuth_range_deg``, max - min of phi [deg] (per jet only);
        ``wear_from_s``, the window's start [s].
    """
    if not phi_rate_max > 0:
        raise ValueError(f"phi_rate_max={phi_rate_max!r} is not allowed; it must be > 0 rad/s")
    if not (deadband >= 0 and math.isfinite(deadband)):
        raise ValueError(f"deadband={deadband!r} is not allowed; it must be a finite share >= 0")
    t = np.asarray(t, float)
    if not (from_s == 0 or (math.isfinite(from_s) and 0 < from_s < t[-1])):
        raise ValueError(f"wear_from_s={from_s!r} is not allowed; it must be in [0, {t[-1]}) s, "
                         "inside the run")
    k = int(np.searchsorted(t, from_s - 1e-9 * max(1.0, abs(from_s))))
    t, X, Xdot = t[k:], np.asarray(X, float)[k:], np.asarray(Xdot, float)[k:]
    hours = float(t[-1] - t[0]) / 3600.0

    def per_h(v) -> list[float]:
        return (np.asarray(v, float) / hours).tolist() if hours > 0 else [math.nan] * 3

    phi = np.unwrap(X[:, 9:12], axis=0)
    travel = np.degrees(np.abs(np.diff(phi, axis=0)).sum(axis=0))
    thrust = np.abs(np.diff(X[:, 6:9], axis=0)).sum(axis=0) / 1e3
    rev = reversals(Xdot[:, 9:12], deadband * phi_rate_max)
    per_jet = {"azimuth_travel_deg_per_h": per_h(travel),
               "azimuth_reversals_per_h": per_h(rev),
               "thrust_variation_kN_per_h": per_h(thrust)}
    out = dict(per_jet)
    for key, total in WEAR_TOTALS.items():
        out[total] = float(sum(per_jet[key]))
    out["azimuth_range_deg"] = np.degrees(phi.max(axis=0) - phi.min(axis=0)).tolist()
    out["wear_from_s"] = float(from_s)
    return out


#: Angle error [rad] above which the share of time is counted (:func:`angle_error_metrics`).
ANGLE_ERROR_THRESHOLD = math.radians(30.0)


def angle_error_metrics(U, X, threshold: float = ANGLE_ERROR_THRESHOLD) -> dict:
    """How far the jets are from the angles commanded: what eq. (11) acts on.

    The factor ``c_i = exp(-a |phi_des,i - phi_i|)`` of eq. (11) lowers a jet's thrust only
    while its angle error is large (c = 0.68 at 30 deg, 0.10 at 180 deg); these measures say
    how much of a run that is.

    Parameters
    ----------
    U : (N, 6) array
        Commands (the last three columns: the desired angles phi_des [rad]).
    X : (N, 12) array
        Plant states (columns 9-11: the jets' angles phi [rad]).
    threshold : float
        Angle error [rad] of ``angle_error_above_30deg_fraction`` (30 deg).

    Returns
    -------
    dict
        ``angle_error_mean_deg``: mean of ``|wrap(phi_des - phi)|`` over the samples and the
        three jets [deg]; ``angle_error_above_30deg_fraction``: share of (sample, jet) pairs
        with an error above ``threshold`` [-].
    """
    err = np.abs(wrap_to_pi(np.asarray(U, float)[:, 3:6] - np.asarray(X, float)[:, 9:12]))
    return {"angle_error_mean_deg": float(np.degrees(err.mean())),
            "angle_error_above_30deg_fraction": float((err > threshold).mean())}
