"""Environmental disturbances as the plant's ``w`` input (layout in :mod:`model.platform`).

An environment has ``reset(seed)`` and ``sample(t, x) -> W`` where ``t`` is an array of the
plant's sub-step times within one control period and ``W`` has shape (15, len(t)); ``x`` is the
plant state at the start of the period (for the cylinders' positions and the heading).

Here: calm water and a constant (frozen) current. Realistic wind, waves and a Gauss-Markov
current plug in behind the same interface.
"""

from __future__ import annotations

import math

import numpy as np

from model import NW
from model.validation import check_finite, check_range

CURRENT_MAX = 0.514  # m/s, 1 kn (Sec. II-A)


class CalmWater:
    """No current, waves or wind."""

    name = "calm"

    def reset(self, seed: int | None = None) -> None:
        """Stateless."""

    def sample(self, t, x) -> np.ndarray:
        return np.zeros((NW, np.size(t)))

    def describe(self) -> dict:
        return {"kind": self.name}


class ConstantCurrent:
    """A uniform current of constant speed and direction.

    Parameters
    ----------
    speed : float
        Current speed [m/s], in [0, 0.514] (the paper's 1 kn bound).
    direction : float
        Direction the water flows towards, in {I} [rad].
    """

    name = "current"

    def __init__(self, speed: float, direction: float):
        self.speed = check_range("current", speed, 0.0, CURRENT_MAX, " m/s")
        self.direction = check_finite("direction", direction)

    def reset(self, seed: int | None = None) -> None:
        """Stateless."""

    def sample(self, t, x) -> np.ndarray:
        W = np.zeros((NW, np.size(t)))
        vx = self.speed * math.cos(self.direction)
        vy = self.speed * math.sin(self.direction)
        W[0:6:2, :] = vx
        W[1:6:2, :] = vy
        return W

    def describe(self) -> dict:
        return {"kind": self.name, "speed_m_s": self.speed, "direction_rad": self.direction}
