"""Model-based PID (MB-PID) of Sec. IV-B-1: eq. (77) with a PID on the inertial errors.

``f_fb = -K_p e - K_d e_dot - K_i int(e) dt`` with ``e = eta - eta_target`` (heading error
wrapped to (-pi, pi]); ``tau_des`` from eq. (77) (:mod:`ocp.model_based`), then the allocation
of Sec. II-C with or without the parasitic-thrust reduction of eq. (11).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from model import Platform, wrap_to_pi
from model.validation import check_choice, check_vector

from ..allocation import ALLOCATIONS, make_allocator
from ..interface import ControlProblem, Measurement, Status, check_dt, config_from_settings
from ..model_based import ModelBasedWrench


@dataclass(frozen=True)
class MBPIDConfig:
    """Settings of the MB-PID.

    Attributes
    ----------
    kp : tuple of 3 float
        Proportional gains on (x, y, psi) errors [1/s^2].
    kd : tuple of 3 float
        Derivative gains [1/s].
    ki : tuple of 3 float
        Integral gains [1/s^3].
    integral_zone : tuple of 3 float
        The integrator only runs while ``|e_k|`` is below this [m, m, rad] (conditional
        integration against wind-up during the approach).
    integral_limit : tuple of 3 float
        Clamp of each integral [m s, m s, rad s].
    dt : float
        Control period [s].
    parasitic : bool
        Parasitic-thrust reduction of eq. (11) on or off.
    allocation : str
        Allocation scheme: ``"pinv"`` (pseudo-inverse, eqs. 9-11) or ``"qp"`` (OSQP on the
        linearised eq. (8), :class:`ocp.allocation.QPAllocator`; ``parasitic`` then only
        applies to its pseudo-inverse fallback).

    Notes
    -----
    Tuning (both tasks). With eq. (77) each axis is a double integrator ``e_ddot = f_fb``, so
    the PID places the closed-loop poles of ``s^3 + k_d s^2 + k_p s + k_i``. We place a triple
    pole at ``-omega`` (``k_d = 3 omega``, ``k_p = 3 omega^2``, ``k_i = omega^3``):

    * x, y: ``omega = 0.035 rad/s``, set by disturbance rejection in the realistic sea of
      :class:`sim.environment.SeaEnvironment`. Its mean push is up to ~11 kN (a current near
      0.5 m/s, 6-8 m/s of wind), ``d = 0.017 m/s^2`` on the platform's 658 730 kg; for a step
      ``d`` the triple pole's error is ``d t^2 exp(-omega t) / 2``, peaking at ``t = 2/omega``
      at ``2 exp(-2) d / omega^2``: 7.2 m at ``omega = 0.025`` (Task B left the
      5 m circle for 2 of 5 seeds, d_max up to 6.6 m), 3.7 m at 0.035 (d_max 2.4-3.6 m over
      5 seeds with the GPS/compass sensor). The price: at Task A's 20 m start error the
      controller asks for 3 omega^2 * 20 m * M = 48 kN per axis: up to 26-31 kN commanded per
      jet, though the parasitic-thrust factor and the jets' lags keep the actual thrust off the
      20 kN bound but for a few seconds. The approach enters the circle once and stays (time to
      target 46 s calm, 86 s against a constant 0.5 m/s current, 70-90 s against the sea).
    * psi: ``omega = 0.04 rad/s``, 5.8e5 N m at the 20 deg start error, about 40 % of the jets'
      yaw capacity, so that yaw does not starve the translation.
    * The integrator removes the steady push of the sea (about 9-11 kN); it runs only
      within 10 m / 15 deg of the target so that the approach does not wind it up.
    """

    kp: tuple = (3.675e-3, 3.675e-3, 4.8e-3)
    kd: tuple = (0.105, 0.105, 0.12)
    ki: tuple = (4.2875e-5, 4.2875e-5, 6.4e-5)
    integral_zone: tuple = (10.0, 10.0, np.radians(15.0))
    integral_limit: tuple = (2000.0, 2000.0, 50.0)
    dt: float = 0.1
    parasitic: bool = True
    allocation: str = "pinv"

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "integral_zone", "integral_limit"):
            v = check_vector(name, getattr(self, name), 3, nonnegative=True)
            if np.any(v <= 0):
                raise ValueError(f"{name}={v.tolist()} is not allowed; every gain must be > 0")
            object.__setattr__(self, name, tuple(v))
        object.__setattr__(self, "ki", tuple(check_vector("ki", self.ki, 3, nonnegative=True)))
        check_dt(self.dt)
        check_choice("allocation", self.allocation, ALLOCATIONS)

    def scaled(self, scale: float) -> MBPIDConfig:
        """Copy with the closed-loop bandwidth scaled (poles at ``scale * omega``)."""
        s = float(scale)
        return dataclasses.replace(
            self, kp=tuple(np.multiply(self.kp, s**2)), kd=tuple(np.multiply(self.kd, s)),
            ki=tuple(np.multiply(self.ki, s**3)))


class MBPID:
    """The MB-PID controller (see :class:`MBPIDConfig`)."""

    name = "mbpid"

    def __init__(self, platform: Platform, problem: ControlProblem, config: MBPIDConfig):
        self.platform = platform
        self.problem = problem
        self.config = config
        self.dt = config.dt
        self.wrench = ModelBasedWrench(platform)
        self.allocator = make_allocator(config.allocation, platform, parasitic=config.parasitic,
                                        dt=config.dt)
        # the law runs on its three axes as floats: the same IEEE operations as on arrays
        self._gains = [tuple(float(g[i]) for g in (config.kp, config.kd, config.ki,
                                                   config.integral_zone, config.integral_limit))
                       for i in range(3)]
        self._target = [float(v) for v in problem.eta_target]
        self.reset(0.0, None)

    def reset(self, t0: float, measurement: Measurement | None) -> None:
        self._integral_values = [0.0, 0.0, 0.0]
        self._t_last = None
        self.allocator.reset()

    @property
    def _integral(self) -> np.ndarray:
        """The PID's integral of the error [m s, m s, rad s]."""
        return np.array(self._integral_values)

    def error(self, eta) -> np.ndarray:
        e = np.asarray(eta, float) - self.problem.eta_target
        e[2] = wrap_to_pi(e[2])
        return e

    def step(self, t: float, m: Measurement) -> tuple[np.ndarray, dict]:
        t0 = time.perf_counter()
        eta = m.eta.tolist()
        e = [eta[0] - self._target[0], eta[1] - self._target[1],
             float(wrap_to_pi(eta[2] - self._target[2]))]            # self.error(m.eta)
        dt = self.dt if self._t_last is None else max(t - self._t_last, 0.0)
        self._t_last = t
        f_fb, integral = [], []
        for e_k, eta_dot_k, i_k, (kp, kd, ki, zone, lim) in zip(
                e, m.eta_dot.tolist(), self._integral_values, self._gains, strict=True):
            # conditional integration, clamped (np.clip's numbers)
            i_k = min(max(i_k + (e_k * dt if abs(e_k) < zone else 0.0), -lim), lim)
            integral.append(i_k)
            f_fb.append(-kp * e_k - kd * eta_dot_k - ki * i_k)
        self._integral_values = integral
        f_fb = np.array(f_fb)
        u, info = self.wrench.command(m.eta, m.eta_dot, f_fb, self.allocator, m)   # eq. (77)
        # an allocator may report its own status (the QP's fallback); "ok" otherwise
        info.update(f_fb=f_fb, solve_time_s=time.perf_counter() - t0,
                    status=info.get("status", Status.OK))
        return u, info


def make_mbpid(platform: Platform, problem: ControlProblem, **settings) -> MBPID:
    """Registry factory: the shipped tuning with ``settings`` overriding its fields."""
    return MBPID(platform, problem, config_from_settings(MBPIDConfig, settings))
