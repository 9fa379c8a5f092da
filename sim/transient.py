"""How a run answers a jet failure during it: the transient after the failure time.

The platform holds station intact, a jet fails at ``t_f`` (:class:`sim.faults.JetFailure` with
``at = t_f``) and the controller is told after a detection delay. What is judged from ``t_f`` on,
against a footprint (a circle of ``radius`` about the target and a heading tolerance):

* the peak distance from the target and the peak heading error after ``t_f``;
* the time to recover, from ``t_f``: the platform is *recovered* from the first sample after
  which it stays inside the footprint to the end of the run (``0`` when it never left it,
  ``None`` when it is outside at the end); a run that ends shortly after a re-entry judges
  "stays inside" only over what is left of it, so the run should outlast the transient;
* whether the footprint held: inside at every sample from ``t_f`` on.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import inside_target, pose_errors, time_to_target

TRANSIENT_KEYS = ("failure_at_s", "failure_detected_at_s", "inside_at_failure",
                  "peak_radius_after_failure_m", "peak_heading_error_after_failure_deg",
                  "time_to_recover_s", "footprint_held_after_failure")


def transient_metrics(t, X, eta_target, radius: float, heading_tol: float, t_fail: float,
                      t_detect: float | None = None) -> dict:
    """The failure transient of one run (see the module docstring).

    Parameters
    ----------
    t : (N,) array
        Sample times [s].
    X : (N, >=3) array
        States; the first three columns the pose (x, y, psi) [m, m, rad].
    eta_target : array-like (3,)
        Target pose [m, m, rad].
    radius, heading_tol : float
        The footprint: circle radius [m] and heading tolerance [rad].
    t_fail : float
        Failure time [s], inside the run.
    t_detect : float, optional
        When the controller was told [s] (recorded only).

    Returns
    -------
    dict
        The keys of :data:`TRANSIENT_KEYS`.
    """
    t = np.asarray(t, float)
    X = np.asarray(X, float)
    if not (t.size and t[0] - 5e-7 <= t_fail <= t[-1]):
        raise ValueError(f"t_fail={t_fail} s is not allowed; it must lie inside the run "
                         f"[{t[0] if t.size else 0}, {t[-1] if t.size else 0}] s")
    tgt = np.asarray(eta_target, float)
    after = t >= t_fail - 5e-7
    ta, Xa = t[after], X[after]
    inside = inside_target(Xa, tgt, radius, heading_tol)
    d, psi_e = pose_errors(Xa, tgt)
    psi_e = np.abs(psi_e)
    back = time_to_target(ta, inside)
    return {
        "failure_at_s": float(t_fail),
        "failure_detected_at_s": None if t_detect is None else float(t_detect),
        "inside_at_failure": bool(inside[0]),
        "peak_radius_after_failure_m": float(np.max(d)),
        "peak_heading_error_after_failure_deg": math.degrees(float(np.max(psi_e))),
        "time_to_recover_s": None if back is None else max(0.0, float(back - t_fail)),
        "footprint_held_after_failure": bool(np.all(inside)),
    }
