"""A wrench in the inertial frame as the model's disturbance input.

The NMPC's prediction (:mod:`ocp.nmpc.problem`) and its EKF (:mod:`ocp.nmpc.observer`) both model what
they cannot see (current, mean wind, wave drift) as one wrench ``d = [X, Y, N]`` fixed in {I}
[N, N, N m]; this module turns it into the model's disturbance vector ``w`` (15).
"""

from __future__ import annotations

import casadi as ca

from .platform import NW

__all__ = ["ND", "disturbance_w"]

#: Size of the disturbance wrench ``[X, Y, N]`` in {I}.
ND = 3


def disturbance_w(x, d):
    """The model's disturbance input (15) for a wrench ``d = [X, Y, N]`` given in {I}.

    The wrench enters through the wind slot ``w[12:15]``, which is in {B}: the force is turned
    into the body frame with the heading of ``x``.

    Parameters
    ----------
    x : casadi.SX or casadi.MX
        Plant state (12); only its heading ``x[2]`` is used.
    d : casadi.SX or casadi.MX
        The wrench in {I} (3).

    Returns
    -------
    casadi.SX
        ``w`` (15): zero but for ``w[12:15]``, the wrench in {B}.
    """
    c, s = ca.cos(x[2]), ca.sin(x[2])
    fx_b = c * d[0] + s * d[1]
    fy_b = -s * d[0] + c * d[1]
    return ca.vertcat(ca.SX.zeros(NW - 3), fx_b, fy_b, d[2])
