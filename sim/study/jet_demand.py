"""What the jets were asked for against what they gave, and the parasitic thrust of Sec. III —
the component of a jet's thrust normal to its commanded direction, ``J_i |sin(phi_i - phi_des,i)|``
(:func:`jet_demand`, :func:`jet_summary`); the wrench the controller demanded against the one the
jets produced, and the jets' power (:func:`wrench_and_power`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import trapezoid

from model import Platform, PowerCurve, VerenikiParams, wrap_to_pi

#: Relative tolerance when deciding that a value is beyond a bound (solver round-off is not).
BOUND_RTOL = 1e-6


@dataclass
class JetDemand:
    """Commanded versus achieved jet thrusts and angles of one run (all arrays (N, 3), per jet
    A, B, C, except ``t``).

    Attributes
    ----------
    t : (N,) array [s]
    thrust_command : commanded thrust ``J_des`` [N], as the controller sent it
    thrust_actual : the jet's thrust ``J`` [N] (first-order lag of the clipped command)
    angle_actual : the jet's angle, unwrapped over time [rad]
    angle_command : the commanded angle, placed within pi of ``angle_actual`` [rad] (the jet
        turns the shortest way, so this is the direction it is asked to turn to)
    rate_demand : ``wrap(phi_des - phi) / tau_phi`` [rad/s] — the angle rate the command asks
        for through the lag of eq. (1), before the jet's rate limit
    rate_actual : the jet's angle rate [rad/s] (saturated at ``phi_rate_max``)
    parasitic : ``J |sin(phi - phi_des)|`` [N] — the thrust normal to the commanded direction
        (Sec. III, Fig. 4a)
    along : ``J cos(phi - phi_des)`` [N] — the thrust along the commanded direction
    J_min, J_max, phi_rate_max, tau_phi : float — the plant's bounds [N], [N], [rad/s], [s]
    """

    t: np.ndarray
    thrust_command: np.ndarray
    thrust_actual: np.ndarray
    angle_command: np.ndarray
    angle_actual: np.ndarray
    rate_demand: np.ndarray
    rate_actual: np.ndarray
    parasitic: np.ndarray
    along: np.ndarray
    J_min: float
    J_max: float
    phi_rate_max: float
    tau_phi: float


def _params_of(result) -> dict:
    p = dict(result.config.get("params") or {})
    d = VerenikiParams()
    for k in ("J_min", "J_max", "phi_rate_max", "tau_phi"):
        p.setdefault(k, getattr(d, k))
    return p


def jet_demand(result) -> JetDemand:
    """Commanded versus achieved thrust, angle and angle rate, and the parasitic thrust of every
    jet of a :class:`sim.SimulationResult` (see :class:`JetDemand`)."""
    p = _params_of(result)
    x = np.asarray(result.x, float)
    u = np.asarray(result.u, float)
    xdot = np.asarray(result.xdot, float)
    phi = x[:, 9:12]
    err = wrap_to_pi(u[:, 3:6] - phi)             # the shortest way to the commanded angle
    phi_unwrapped = np.unwrap(phi, axis=0)
    J = x[:, 6:9]
    return JetDemand(
        t=np.asarray(result.t, float), thrust_command=u[:, 0:3].copy(), thrust_actual=J.copy(),
        angle_command=phi_unwrapped + err, angle_actual=phi_unwrapped,
        rate_demand=err / p["tau_phi"], rate_actual=xdot[:, 9:12].copy(),
        parasitic=J * np.abs(np.sin(err)), along=J * np.cos(err),
        J_min=float(p["J_min"]), J_max=float(p["J_max"]),
        phi_rate_max=float(p["phi_rate_max"]), tau_phi=float(p["tau_phi"]))


def _integral(y: np.ndarray, t: np.ndarray) -> float:
    return float(trapezoid(np.asarray(y, float), t)) if t.size > 1 else 0.0


def jet_summary(result) -> dict:
    """Numbers of :func:`jet_demand` for tables and sentences.

    Shares are of the control steps (a command is held over its period, so a share of steps is
    a share of time for one controller).

    Returns
    -------
    dict
        ``thrust_over_bound_pct`` (steps with any jet commanded above ``J_max``, %),
        ``thrust_over_bound_pct_per_jet`` (3), ``peak_thrust_command_N``, ``peak_thrust_N``,
        ``thrust_excess_impulse_Ns`` (``int sum max(J_des - J_max, 0) dt``: thrust asked for
        and not given), ``rate_over_bound_pct`` (steps with any jet asked for more than
        ``phi_rate_max``, %), ``rate_over_bound_pct_per_jet``, ``peak_rate_demand_rad_s``,
        ``rate_at_bound_pct`` (steps with any jet turning at its bound, %),
        ``peak_rate_rad_s``, ``parasitic_impulse_Ns`` (``int sum parasitic dt``),
        ``thrust_impulse_Ns`` (``int sum J dt``), ``parasitic_share_pct`` (their ratio, %),
        ``parasitic_peak_N``, ``parasitic_mean_N`` (time mean of the sum over the jets),
        ``parasitic_impulse_Ns_per_jet`` (3).
    """
    d = jet_demand(result)
    t = d.t
    over_J = d.thrust_command > d.J_max * (1.0 + BOUND_RTOL)
    over_r = np.abs(d.rate_demand) > d.phi_rate_max * (1.0 + BOUND_RTOL)
    at_r = np.abs(d.rate_actual) >= d.phi_rate_max * (1.0 - BOUND_RTOL)
    par_sum = d.parasitic.sum(axis=1)
    T = float(t[-1] - t[0]) if t.size > 1 else 0.0
    par_imp = _integral(par_sum, t)
    thr_imp = _integral(d.thrust_actual.sum(axis=1), t)
    return {
        "thrust_over_bound_pct": 100.0 * float(np.mean(over_J.any(axis=1))),
        "thrust_over_bound_pct_per_jet": (100.0 * over_J.mean(axis=0)).tolist(),
        "peak_thrust_command_N": float(d.thrust_command.max()),
        "peak_thrust_N": float(d.thrust_actual.max()),
        "thrust_excess_impulse_Ns": _integral(np.clip(d.thrust_command - d.J_max, 0.0, None)
                                           .sum(axis=1), t),
        "rate_over_bound_pct": 100.0 * float(np.mean(over_r.any(axis=1))),
        "rate_over_bound_pct_per_jet": (100.0 * over_r.mean(axis=0)).tolist(),
        "peak_rate_demand_rad_s": float(np.abs(d.rate_demand).max()),
        "rate_at_bound_pct": 100.0 * float(np.mean(at_r.any(axis=1))),
        "peak_rate_rad_s": float(np.abs(d.rate_actual).max()),
        "parasitic_impulse_Ns": par_imp,
        "thrust_impulse_Ns": thr_imp,
        "parasitic_share_pct": 100.0 * par_imp / thr_imp if thr_imp > 0 else math.nan,
        "parasitic_peak_N": float(par_sum.max()),
        "parasitic_mean_N": par_imp / T if T > 0 else math.nan,
        "parasitic_impulse_Ns_per_jet": [_integral(d.parasitic[:, i], t) for i in range(3)],
        "J_max": d.J_max, "phi_rate_max": d.phi_rate_max,
    }


@dataclass
class WrenchPower:
    """The generalized force demanded against the one produced, and the jets' power, of one run.

    Attributes
    ----------
    t : (N,) array [s]
    demanded : (N, 3) array — the controller's demanded wrench ``tau_des`` in {B} [N, N, N m]
        (what it handed its allocation; the NMPC's: the wrench of its command), NaN where the
        controller reports none
    achieved : (N, 3) array — eq. (8), the model's ``jet_wrench`` at the jets' actual thrusts and
        angles [N, N, N m]
    power : (N, 3) array — each jet's shaft power at its actual thrust [W] (the power curve,
        as the energy E takes it)
    power_curve : str — where the power curve was read from
    """

    t: np.ndarray
    demanded: np.ndarray
    achieved: np.ndarray
    power: np.ndarray
    power_curve: str


def _platform_of(result) -> Platform:
    given = result.config.get("params") or {}
    known = set(VerenikiParams.__dataclass_fields__)
    return Platform.shared(VerenikiParams(**{k: v for k, v in given.items() if k in known}))


def _power_curve_of(result) -> PowerCurve:
    """The run's power curve; the shipped one where the run names none or its file is gone."""
    where = result.config.get("power_curve")
    try:
        return PowerCurve(where) if where else PowerCurve()
    except ValueError:
        return PowerCurve()


def wrench_and_power(result) -> WrenchPower:
    """Demanded against achieved wrench and the jets' power of a run (:class:`WrenchPower`),
    both evaluated with the model (``Platform.jet_wrench``, :class:`model.PowerCurve`)."""
    x = np.asarray(result.x, float)
    n = x.shape[0]
    J, phi = x[:, 6:9], x[:, 9:12]
    achieved = np.asarray(_platform_of(result).jet_wrench.map(n)(J.T, phi.T)).T.reshape(n, 3)
    tau = getattr(result, "tau_des", None)
    demanded = (np.asarray(tau, float).reshape(n, 3) if tau is not None and np.size(tau) == 3 * n
                else np.full((n, 3), np.nan))
    curve = _power_curve_of(result)
    return WrenchPower(t=np.asarray(result.t, float), demanded=demanded, achieved=achieved,
                       power=curve.power(J), power_curve=curve.path)


__all__ = ["BOUND_RTOL", "JetDemand", "WrenchPower", "jet_demand", "jet_summary",
           "wrench_and_power"]
