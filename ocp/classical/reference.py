"""Reference trajectories of Sec. V for the tracking controllers (backstepping).

A reference gives, at time ``t``, its *jet*: the pose ``eta_R = [x_R, y_R, psi_R]`` and its time
derivatives, as a (3, n) array whose column ``j`` is ``d^j eta_R / dt^j``. A controller whose
virtual controls depend on the reference's derivatives (the backstepping of Sec. IV-A needs up to
the fourth) takes the columns it needs and differentiates along ``d/dt col_j = col_{j+1}``.

* :class:`QuinticReference` — Task A: a fifth-order time polynomial from the start pose to the
  target with zero velocity and acceleration at both ends (Sec. V: "a fifth-order time
  polynomial with an initial value of -20 and a final value of 0"); x_R = y_R, so the path is
  the straight line from (-20, -20) to (0, 0). After the duration the reference holds the target.
* :class:`ConstantReference` — Task B: the target pose. The paper's "psi_R = 5 deg" for Task B
  reads as a typo for the *start* heading (its text asks twice for 0 deg +- 10 deg at the end,
  and :mod:`sim.tasks` starts Task B at 5 deg), so psi_R = psi_target.

Body-frame reference velocities ``nu_R = [u_R, v_R, r_R] = R(psi_R)^T eta_R_dot`` follow from the
kinematics (4) inverted (:func:`body_velocity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model import wrap_to_pi
from model.validation import check_choice, check_finite, check_positive, check_vector

#: Number of columns of a reference jet: pose and derivatives 1..5.
JET_COLUMNS = 6

#: Default quintic duration [s]. Task A moves L = 28.3 m: the quintic peaks at 1.875 L / T =
#: 0.35 m/s. Against the paper's strongest current (1 kn = 0.514 m/s, flowing against the motion)
#: it asks by itself for at most 27.6 kN (:func:`quintic_peak_demand`), 46 % of the 60 kN the
#: three jets give together, which leaves the other half for the feedback, the heading and the
#: jets' rotations; 100 s would ask for 41 kN (69 %), 80 s for 53 kN (89 %).
DEFAULT_DURATION = 150.0


def _quintic_shape(s: float) -> np.ndarray:
    """``sigma(s) = 10 s^3 - 15 s^4 + 6 s^5`` and its derivatives 1..5 in ``s`` (s in [0, 1])."""
    return np.array([
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
        60 - 360 * s + 360 * s**2,
        -360 + 720 * s,
        720.0,
    ])


@dataclass(frozen=True)
class QuinticReference:
    """Fifth-order polynomial from ``eta_start`` to ``eta_target`` over ``duration`` (Sec. V).

    ``eta_R(t) = eta_start + (eta_end - eta_start) sigma((t - t0) / T)`` with
    ``sigma(s) = 10 s^3 - 15 s^4 + 6 s^5``: zero velocity and acceleration at both ends; before
    ``t0`` it holds the start, after ``t0 + T`` the target. The heading goes the shortest way
    (``psi_end = psi_start + wrap(psi_target - psi_start)``).

    Attributes
    ----------
    eta_start, eta_target : array of 3 float
        Start and target pose [m, m, rad].
    duration : float
        T [s], > 0. Peak speed ``1.875 L / T`` and peak acceleration ``5.774 L / T^2`` for a
        distance L.
    t0 : float
        Start time [s].
    """

    eta_start: np.ndarray
    eta_target: np.ndarray
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "eta_start", check_vector("eta_start", self.eta_start, 3))
        object.__setattr__(self, "eta_target", check_vector("eta_target", self.eta_target, 3))
        check_positive("reference_duration", self.duration, " s")
        check_finite("t0", self.t0)

    @property
    def delta(self) -> np.ndarray:
        """``eta_end - eta_start`` with the heading's shortest way [m, m, rad]."""
        d = self.eta_target - self.eta_start
        d[2] = wrap_to_pi(d[2])
        return d

    def jet(self, t: float) -> np.ndarray:
        """(3, 6) array: ``eta_R`` and its derivatives 1..5 at time ``t`` [s]."""
        T = self.duration
        s = (float(t) - self.t0) / T
        out = np.zeros((3, JET_COLUMNS))
        # on the closed interval the polynomial (so that at t0 the jerk of the motion is seen)
        if s < 0.0:
            out[:, 0] = self.eta_start
        elif s > 1.0:
            out[:, 0] = self.eta_start + self.delta
        else:
            sig = _quintic_shape(s) / T ** np.arange(JET_COLUMNS)
            out = self.eta_start[:, None] * np.eye(1, JET_COLUMNS) + np.outer(self.delta, sig)
        return out

    def peak_speed(self) -> float:
        """Peak speed along the path [m/s]: 1.875 L / T."""
        return 1.875 * float(np.hypot(*self.delta[0:2])) / self.duration

    def peak_acceleration(self) -> float:
        """Peak acceleration along the path [m/s^2]: (10 / sqrt 3) L / T^2."""
        return 10.0 / math.sqrt(3.0) * float(np.hypot(*self.delta[0:2])) / self.duration**2

    def describe(self) -> dict:
        return {"kind": "quintic", "eta_start": self.eta_start.tolist(),
                "eta_target": self.eta_target.tolist(), "duration_s": self.duration,
                "t0_s": self.t0}


@dataclass(frozen=True)
class ConstantReference:
    """The constant pose ``eta`` [m, m, rad]: all derivatives zero (Task B)."""

    eta: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "eta", check_vector("eta", self.eta, 3))

    def jet(self, t: float) -> np.ndarray:
        out = np.zeros((3, JET_COLUMNS))
        out[:, 0] = self.eta
        return out

    def describe(self) -> dict:
        return {"kind": "constant", "eta": self.eta.tolist()}


def body_velocity(jet: np.ndarray) -> np.ndarray:
    """``nu_R = R(psi_R)^T eta_R_dot`` (eq. 4 inverted) from a jet's first two columns."""
    jet = np.asarray(jet, float)
    c, s = math.cos(jet[2, 0]), math.sin(jet[2, 0])
    xd, yd, psid = jet[:, 1]
    return np.array([c * xd + s * yd, -s * xd + c * yd, psid])


def make_reference(problem, kind: str = "auto", duration: float = DEFAULT_DURATION, t0: float = 0.0):
    """The reference for a :class:`ocp.interface.ControlProblem`.

    Parameters
    ----------
    problem : ControlProblem
        Supplies ``eta_start`` and ``eta_target`` (never hard-coded here).
    kind : {"auto", "quintic", "constant"}
        ``"auto"``: the quintic when the start differs from the target in position, else the
        constant target (Task B starts on the target).
    duration : float
        Quintic duration [s].
    t0 : float
        Quintic start time [s].
    """
    check_choice("reference", kind, ("auto", "quintic", "constant"))
    if kind == "auto":
        moved = float(np.hypot(*(problem.eta_target[0:2] - problem.eta_start[0:2])))
        kind = "quintic" if moved > 1e-9 else "constant"
    if kind == "constant":
        return ConstantReference(problem.eta_target)
    return QuinticReference(problem.eta_start, problem.eta_target, duration, t0)


def quintic_peak_demand(platform, reference: QuinticReference, current_speed: float = 0.0,
                        samples: int = 601) -> float:
    """Peak force [N] the quintic asks of the jets by itself, against a uniform current.

    ``max_t |m11 a_R(t) - q(v_R(t) - v_c)|`` with ``q`` the model's Morison drag (eq. 3,
    :attr:`model.Platform.q`) at the platform's speed relative to a current of ``current_speed``
    [m/s] flowing against the motion (from the target towards the start), heading and yaw
    terms left out. Used to justify the default duration (:data:`DEFAULT_DURATION`).
    """
    d = reference.delta[0:2]
    dist = float(np.hypot(*d))
    v_c = -current_speed * d / dist if dist > 0 else np.zeros(2)
    m11 = float(platform.M[0, 0])
    peak = 0.0
    for t in reference.t0 + np.linspace(0.0, reference.duration, samples):
        jet = reference.jet(t)
        rel = jet[0:2, 1] - v_c
        q = np.asarray(platform.q(np.r_[rel, 0.0])).reshape(3)[0:2]   # heading 0: {B} = {I}
        peak = max(peak, float(np.hypot(*(m11 * jet[0:2, 2] - q))))
    return peak
