"""Control allocation: desired wrench -> jet thrusts and angles.

* :class:`PseudoInverseAllocator` — eqs. (7)-(10): the minimum-norm ``f_c,des = B^+ tau_des``,
  resolved per jet into thrust and angle (eq. 9, angle in [0, 2 pi)), with the optional
  parasitic-thrust reduction of eq. (11): ``J_des,i <- c_i J_des,i``,
  ``c_i = exp(-a |phi_des,i - phi_i|)``, the angle difference wrapped to [0, pi].

An allocator has ``reset()`` and ``allocate(tau_des, measurement) -> (command, info)``.
"""

from __future__ import annotations

import numpy as np

from model import Platform
from model.validation import check_nonnegative


def parasitic_factor(phi_des, phi, a: float) -> np.ndarray:
    """Eq. (11): ``exp(-a |phi_des - phi|)`` with the difference wrapped to [0, pi]."""
    d = np.abs(np.arctan2(np.sin(np.asarray(phi_des) - phi), np.cos(np.asarray(phi_des) - phi)))
    return np.exp(-a * d)


def resolve_jets(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (9): ``[J sin phi, J cos phi]`` pairs -> thrusts [N] and angles in [0, 2 pi)."""
    f = np.asarray(f, dtype=float).reshape(3, 2)
    J = np.hypot(f[:, 0], f[:, 1])
    phi = np.mod(np.arctan2(f[:, 0], f[:, 1]), 2.0 * np.pi)
    return J, phi


class PseudoInverseAllocator:
    """Pseudo-inverse allocation with optional parasitic-thrust reduction (Sec. II-C, III).

    Parameters
    ----------
    platform : model.Platform
        Supplies the allocation matrix B of eq. (8) and the jet limits.
    parasitic : bool
        Apply the factor of eq. (11).
    a : float, optional
        Exponent of eq. (11) [1/rad], default the platform's ``a_parasitic`` (0.735).

    Notes
    -----
    Where a jet's allocated thrust is below ``J_min`` its angle is held at the jet's present
    angle: eq. (9) gives no direction for a zero vector, and turning a jet that barely pushes
    only wastes its slew time. The commanded thrust is not capped at ``J_max``: the plant clips
    it, as in the paper; ``info["saturated"]`` says where the command exceeded the limit.
    """

    name = "pinv"

    def __init__(self, platform: Platform, parasitic: bool = True, a: float | None = None):
        self.platform = platform
        self.params = platform.params
        self.B = platform.B
        self.B_pinv = np.linalg.pinv(self.B)
        self.parasitic = bool(parasitic)
        self.a = check_nonnegative("a", self.params.a_parasitic if a is None else a, " 1/rad")

    def reset(self) -> None:
        """Stateless; present for the allocator interface."""

    def allocate(self, tau_des, measurement) -> tuple[np.ndarray, dict]:
        tau_des = np.asarray(tau_des, dtype=float).reshape(3)
        J, phi = resolve_jets(self.B_pinv @ tau_des)
        phi_now = np.mod(measurement.phi, 2.0 * np.pi)
        phi = np.where(J < self.params.J_min, phi_now, phi)
        c = parasitic_factor(phi, phi_now, self.a) if self.parasitic else np.ones(3)
        J_cmd = np.maximum(c * J, self.params.J_min)
        info = {"tau_des": tau_des, "J_alloc": J, "parasitic_factor": c,
                "saturated": J_cmd > self.params.J_max}
        return np.concatenate([J_cmd, phi]), info


def make_allocator(kind: str, platform: Platform, parasitic: bool = True):
    """Allocator by name (``"pinv"``); later kinds plug in here."""
    if kind == "pinv":
        return PseudoInverseAllocator(platform, parasitic=parasitic)
    raise ValueError(f"allocation={kind!r} is not known; choose one of pinv")
