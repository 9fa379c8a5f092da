"""Sensors: what the controller is told about the plant.

A sensor has ``reset(t0, x0, xdot0)`` and ``measure(t, x, xdot) -> Measurement`` where ``x`` is
the true 12-state and ``xdot`` its true derivative (for the ideal sensor's accelerations).
"""

from __future__ import annotations

import numpy as np

from ocp.interface import Measurement


class IdealSensor:
    """The true state, with exact inertial velocity and acceleration.

    Parameters
    ----------
    platform : model.Platform
        Supplies the kinematics d/dt (R nu) for the acceleration.
    """

    name = "ideal"

    def __init__(self, platform):
        self._eta_ddot = platform.eta_ddot

    def reset(self, t0: float, x0, xdot0) -> None:
        """Stateless."""

    def measure(self, t: float, x, xdot) -> Measurement:
        x = np.asarray(x, float)
        eta_ddot = np.asarray(self._eta_ddot(x, xdot)).reshape(3)
        return Measurement(t=t, eta=x[0:3], nu=x[3:6], eta_dot=np.asarray(xdot)[0:3],
                           eta_ddot=eta_ddot, J=x[6:9], phi=x[9:12])

    def describe(self) -> dict:
        return {"kind": self.name}
