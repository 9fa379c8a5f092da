"""The command guard: what leaves a controller's ``step`` is safe, whatever it was given or did.

Every controller the project builds goes through it: :func:`ocp.registry.make_controller`
returns its controller wrapped in a :class:`GuardedController`, and
:func:`sim.simulate.closed_loop` wraps any controller object that is not yet guarded (a user's
own too). The wrapper keeps ``name``, ``dt``, ``config`` and every other attribute of the
controller it wraps (read and written through), so nothing else changes for the rest of the
code.

Per step the guard

1. checks the measurement: a NaN or infinite entry gives ``nonfinite_measurement``, a finite
   entry outside the :class:`PlausibilityEnvelope` ``implausible_measurement``; either way the
   measurement never reaches the control law and the step returns the safe command, with the
   entry named in ``info["reason"]``;
2. runs the controller's ``step``; if it raises, returns something that is not a 6-vector, a
   non-finite entry, a thrust beyond the request limit (``request_limit_factor`` ``J_max``,
   default :data:`REQUEST_LIMIT_FACTOR`) or a status outside the vocabulary, the step returns
   the safe command with ``fallback`` (when the safe command is the controller's own shifted
   plan) or ``solver_failed`` and the reason;
3. bounds the command that leaves: thrust clipped to ``[J_min, J_max]`` (the plant clips it to
   the same interval, so a normal run is unchanged), angles finite and, beyond
   :data:`ANGLE_WRAP_RAD`, wrapped into (-pi, pi]. The controller's own (finite) request stays
   in ``info["command_requested"]``: it is what a run's "commanded thrust" metrics judge.
   A request above ``J_max`` but within the limit is saturated, with the controller's own
   status (a saturated request is not a failure: the plant saturates it the same way).

The request limit is a per-controller setting
(:attr:`ocp.registry.ControllerInfo.request_limit_factor`, read by
:func:`ocp.registry.make_controller`). The shipped controllers keep
:data:`REQUEST_LIMIT_FACTOR`: a request a hundred times their rating is a broken law, and
refusing it holds the jets. A variant that reproduces the paper's simulation (``bs-paper``, the
unit-weight backstepping that asks for up to 1.4e8 N) sets it to infinity: every finite request
is saturated to the bounds, as the paper's jets did; a non-finite one is still refused.

The safe command is the controller's shifted last valid plan where it has one — asked through
the optional :class:`SafeCommandSource` protocol, ``safe_command(measurement)`` (the NMPC) —
and otherwise the jets held at their present state: J_min on every jet, each at its last valid
measured angle.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from model import VerenikiParams, wrap_angle
from model.validation import check_positive

from .interface import MEASUREMENT_ENTRIES, STATUSES, Measurement, Status

#: Angles [rad] up to this magnitude leave the guard as the controller gave them: the plant
#: turns the shortest way, and a continuous set-point (QP allocation, NMPC) keeps its
#: representation; beyond it (about 1600 turns, hours at the jets' 0.84 rad/s) they are wrapped
#: into (-pi, pi], where double precision still resolves 1e-12 rad.
ANGLE_WRAP_RAD = 1e4
#: A finite thrust request above this many J_max [-] is not a control law's answer but a broken
#: one (the shipped controllers ask for at most about 1.5 J_max at their hardest tuning). The
#: default of every controller's ``request_limit_factor``.
REQUEST_LIMIT_FACTOR = 100.0
_ENTRIES = MEASUREMENT_ENTRIES


@dataclass(frozen=True)
class PlausibilityEnvelope:
    """What a measurement of the platform can be; anything outside it is a sensor fault.

    The bounds are generous multiples of what the platform can physically do, so that no real
    run (sea state, GPS/compass noise and its differenced velocities, a 30 % heavier plant) ever
    touches them, while a fault (a fix kilometres away, a velocity spike) does.

    Attributes
    ----------
    position_radius : float
        Largest distance [m] of the measured ``(x, y)`` from the task's target. The tasks start
        within 30 m of it and the platform keeps station within metres; a fix a kilometre away
        is a GPS fault, not a position.
    speed_max : float
        Largest ``|u|, |v|, |x_dot|, |y_dot|`` [m/s]. At full thrust (3 x 20 kN) the drag of the
        four corners balances at about 1.1 m/s through the water, plus the sea's current (under
        1 m/s): 5 m/s is out of reach.
    yaw_rate_max : float
        Largest ``|r|, |psi_dot|`` [rad/s]. The jets' yaw moment (about 1.2e6 N m) accelerates
        m33 = 3.2e8 kg m^2 by 4e-3 rad/s^2; the platform turns at hundredths of a rad/s.
    acceleration_max : float
        Largest ``|x_ddot|, |y_ddot|`` [m/s^2]. Full thrust gives 0.09 m/s^2 on 658 730 kg;
        wave forces and a differenced GPS estimate stay far below 5.
    yaw_acceleration_max : float
        Largest ``|psi_ddot|`` [rad/s^2] (the jets give 4e-3).
    angle_max : float
        Largest ``|psi|, |phi_i|`` [rad]: a continuous angle that has turned more than this
        (:data:`ANGLE_WRAP_RAD`, hours of turning) is a counter fault.
    thrust_margin : float
        A measured jet thrust must lie in ``[0, (1 + thrust_margin) J_max]`` [-]: a jet never
        pushes backwards nor beyond its rating by more than a sensor's error.
    """

    position_radius: float = 1000.0
    speed_max: float = 5.0
    yaw_rate_max: float = 0.5
    acceleration_max: float = 5.0
    yaw_acceleration_max: float = 1.0
    angle_max: float = ANGLE_WRAP_RAD
    thrust_margin: float = 0.25

    def __post_init__(self) -> None:
        check_positive("position_radius", self.position_radius, " m")
        check_positive("speed_max", self.speed_max, " m/s")
        check_positive("yaw_rate_max", self.yaw_rate_max, " rad/s")
        check_positive("acceleration_max", self.acceleration_max, " m/s^2")
        check_positive("yaw_acceleration_max", self.yaw_acceleration_max, " rad/s^2")
        check_positive("angle_max", self.angle_max, " rad")
        check_positive("thrust_margin", self.thrust_margin)

    def limits(self, J_max: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per measurement entry, the lowest and highest plausible values (position excluded:
        it is a distance from the target)."""
        inf, a, s, r = np.inf, self.angle_max, self.speed_max, self.yaw_rate_max
        ac, ay = self.acceleration_max, self.yaw_acceleration_max
        sym = lambda v: (-np.asarray(v, float), np.asarray(v, float))
        return {"eta": sym([inf, inf, a]), "nu": sym([s, s, r]), "eta_dot": sym([s, s, r]),
                "eta_ddot": sym([ac, ac, ay]), "phi": sym([a, a, a]),
                "J": (np.zeros(3), np.full(3, (1.0 + self.thrust_margin) * J_max))}


def check_measurement(m: Measurement, J_max: float, target=None,
                      envelope: PlausibilityEnvelope | None = None) -> tuple[str, str] | None:
    """``None`` for a usable measurement, else ``(status, reason)`` naming the first bad entry.

    Parameters
    ----------
    m : Measurement
    J_max : float
        The jets' rating [N].
    target : array-like, optional
        The task's target pose [m, m, rad] (default the origin): the position bound is a
        distance from it.
    envelope : PlausibilityEnvelope, optional
        Default the shipped one.
    """
    env = envelope if envelope is not None else PlausibilityEnvelope()
    tgt = np.zeros(2) if target is None else np.asarray(target, float).reshape(-1)[:2]
    return _checked(m, env, float(J_max), *_stacked_limits(env, float(J_max)), tgt)


def _checked(m: Measurement, env: PlausibilityEnvelope, J_max: float, lo: np.ndarray,
             hi: np.ndarray, tgt: np.ndarray) -> tuple[str, str] | None:
    """:func:`check_measurement` with the envelope's stacked bounds and the target's (x, y)
    given (a guard computes them once)."""
    v = m.stacked()                                                     # _ENTRIES
    # one vector test for the usual, plausible measurement (its finite bounds fail NaN and
    # infinity too); the entry-wise search names a bad entry
    if not (math.isfinite(m.t) and np.logical_and(v >= lo, v <= hi).all()):
        bad = _first_bad_entry(m, env.limits(J_max))
        if bad is not None:
            return bad
    dist = float(np.hypot(m.eta[0] - tgt[0], m.eta[1] - tgt[1]))
    if not dist <= env.position_radius:
        return (Status.IMPLAUSIBLE_MEASUREMENT,
                f"eta[0:2]=({m.eta[0]:.6g}, {m.eta[1]:.6g}) m is {dist:.6g} m from the target, "
                f"beyond the plausible {env.position_radius:g} m")
    return None


@functools.lru_cache(maxsize=64)
def _stacked_limits(env: PlausibilityEnvelope, J_max: float) -> tuple[np.ndarray, np.ndarray]:
    """The envelope's bounds of every entry of :data:`_ENTRIES`, stacked (read-only), an
    unbounded one as the largest finite float (so that an infinite entry is outside)."""
    limits = env.limits(J_max)
    big = np.finfo(float).max
    lo = np.maximum(np.concatenate([limits[name][0] for name in _ENTRIES]), -big)
    hi = np.minimum(np.concatenate([limits[name][1] for name in _ENTRIES]), big)
    lo.setflags(write=False)
    hi.setflags(write=False)
    return lo, hi


def _first_bad_entry(m: Measurement, limits: dict) -> tuple[str, str] | None:
    """The status and reason of the first non-finite, then the first implausible entry."""
    if not np.isfinite(m.t):
        return Status.NONFINITE_MEASUREMENT, f"t={float(m.t)} is not finite"
    for name in _ENTRIES:
        v = getattr(m, name)
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            return Status.NONFINITE_MEASUREMENT, f"{name}[{bad[0]}]={float(v[bad[0]])} is not finite"
    for name in _ENTRIES:
        v = getattr(m, name)
        lo, hi = limits[name]
        bad = np.flatnonzero((v < lo) | (v > hi))
        if bad.size:
            i = bad[0]
            return (Status.IMPLAUSIBLE_MEASUREMENT,
                    f"{name}[{i}]={v[i]:.6g} is outside the plausible [{lo[i]:.6g}, {hi[i]:.6g}]")
    return None


@runtime_checkable
class SafeCommandSource(Protocol):
    """Optional protocol of a controller that keeps a plan (the NMPC).

    ``safe_command(measurement)`` returns the 6-vector its last valid plan commands now (the
    plan shifted by the time since it was made), or ``None`` when it has none. The measurement
    is the rejected one: it may be used only for what of it is finite (typically nothing). It
    is called once per rejected step, in place of ``step``: it may advance the plan's clock by
    the period that passes, and must change nothing else. The guard bounds the answer as any
    other command.
    """

    def safe_command(self, measurement: Measurement) -> np.ndarray | None: ...


class GuardedController:
    """A controller behind the command guard (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The controller to guard (not itself guarded).
    params : model.VerenikiParams, optional
        The jets' limits (default the paper's).
    target : array-like, optional
        The task's target pose; the position plausibility is a distance from it.
    envelope : PlausibilityEnvelope, optional
    request_limit_factor : float, optional
        A finite thrust request above this many ``J_max`` [-] is refused as a broken command
        (default :data:`REQUEST_LIMIT_FACTOR`); ``math.inf`` saturates every finite request to
        the bounds (the paper's simulation, ``bs-paper``). Must be >= 1.
    """

    _OWN = frozenset({"_inner", "_params", "_target", "_envelope", "_phi_hold",
                      "_request_limit_factor", "_fixed"})

    def __init__(self, inner, params: VerenikiParams | None = None, target=None,
                 envelope: PlausibilityEnvelope | None = None,
                 request_limit_factor: float = REQUEST_LIMIT_FACTOR):
        if isinstance(inner, GuardedController):
            raise TypeError("inner is already guarded; guard it once (use guard())")
        for name in ("step", "reset"):
            if not callable(getattr(inner, name, None)):
                raise TypeError(f"controller={inner!r} has no {name}() method; a controller "
                                "needs name, dt, reset(t0, measurement) and step(t, measurement)")
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_params", params if params is not None else VerenikiParams())
        object.__setattr__(self, "_target", None if target is None else
                           np.asarray(target, float).reshape(-1).copy())
        object.__setattr__(self, "_envelope",
                           envelope if envelope is not None else PlausibilityEnvelope())
        object.__setattr__(self, "_phi_hold", np.zeros(3))
        object.__setattr__(self, "_request_limit_factor",
                           check_request_limit_factor(request_limit_factor))
        # what the per-step checks need and a run cannot change, computed once: J_min, J_max,
        # the request limit, the envelope's stacked bounds, the target's (x, y)
        p, J_max = self._params, float(self._params.J_max)
        object.__setattr__(self, "_fixed", (
            float(p.J_min), J_max, self._request_limit_factor * J_max,
            *_stacked_limits(self._envelope, J_max),
            np.zeros(2) if self._target is None else self._target[:2].copy()))

    # --- attribute access goes through to the controller --------------------------------------
    def __getattr__(self, name: str):
        try:
            inner = object.__getattribute__(self, "_inner")
        except AttributeError:          # during unpickling, before __init__ state exists
            raise AttributeError(name) from None
        return getattr(inner, name)

    def __setattr__(self, name: str, value) -> None:
        if name in self._OWN:
            object.__setattr__(self, name, value)
        else:
            setattr(self._inner, name, value)

    def __repr__(self) -> str:
        return f"GuardedController({self._inner!r})"

    @property
    def inner(self):
        """The guarded controller itself."""
        return self._inner

    @property
    def envelope(self) -> PlausibilityEnvelope:
        """The plausibility envelope of the measurements."""
        return self._envelope

    @property
    def request_limit_factor(self) -> float:
        """Thrust requests above this many ``J_max`` are refused (``inf``: saturated)."""
        return self._request_limit_factor

    # --- the interface ------------------------------------------------------------------------
    def reset(self, t0: float, measurement: Measurement | None) -> None:
        """Reset the controller; a measurement the guard rejects is not passed on (``None``)."""
        self._phi_hold = np.zeros(3)
        if measurement is not None and self._check(measurement) is None:
            self._phi_hold = np.array(measurement.phi, float)
        else:
            measurement = None
        self._inner.reset(t0, measurement)

    def prepare(self) -> None:
        """The controller's ``prepare()`` where it has one (:class:`ocp.interface.Preparable`);
        a preparation that raises is dropped (the step then prepares itself or fails there,
        behind the guard)."""
        prepare = getattr(self._inner, "prepare", None)
        if callable(prepare):
            try:
                prepare()
            except Exception:   # noqa: BLE001 - a controller's bug must not stop the loop
                pass

    def step(self, t: float, measurement: Measurement) -> tuple[np.ndarray, dict[str, Any]]:
        """The controller's step behind the guard: a bounded command and an honest status."""
        t0 = time.perf_counter()
        bad = self._check(measurement)
        if bad is not None:
            u, _ = self._safe_command(measurement)
            return u, {"status": bad[0], "reason": bad[1],
                       "solve_time_s": time.perf_counter() - t0}
        self._phi_hold = measurement.phi          # read-only: kept, not copied
        try:
            out = self._inner.step(t, measurement)
        except Exception as exc:    # a controller's bug must not stop the platform's loop
            return self._refuse(measurement, f"the controller raised {type(exc).__name__}: {exc}",
                                t0)
        u, info, why = self._accept(out)
        if why is not None:
            return self._refuse(measurement, why, t0, info)
        info["command_requested"] = u.copy()
        return self.bound(u), info

    # --- pieces -------------------------------------------------------------------------------
    def _check(self, m) -> tuple[str, str] | None:
        if not isinstance(m, Measurement):
            raise TypeError(f"measurement={type(m).__name__} is not allowed; pass an "
                            "ocp.interface.Measurement")
        _, J_max, _, lo, hi, tgt = self._fixed
        return _checked(m, self._envelope, J_max, lo, hi, tgt)

    def _accept(self, out) -> tuple[np.ndarray | None, dict, str | None]:
        """``(command, info, None)`` for a usable answer of ``step``, else a reason."""
        if not (isinstance(out, tuple) and len(out) == 2):
            return None, {}, f"the controller returned {type(out).__name__}, not (command, info)"
        u, info = out
        info = dict(info) if isinstance(info, dict) else {}
        try:
            u = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            return None, info, "the controller's command is not numeric"
        if u.shape not in ((6,), (6, 1), (1, 6)):
            return None, info, f"the controller's command has shape {u.shape}, not (6,)"
        u = u.reshape(6)
        values = u.tolist()                     # six floats: cheaper than array tests
        if not all(map(math.isfinite, values)):
            return None, info, f"the controller's command {values} is not finite"
        factor, limit = self._request_limit_factor, self._fixed[2]
        largest = max(abs(values[0]), abs(values[1]), abs(values[2]))
        if largest > limit:
            return None, info, (f"the controller's thrust command {largest:.6g} N is "
                                f"beyond {limit:g} N ({factor:g} J_max)")
        status = info.setdefault("status", Status.OK)
        if status not in STATUSES:
            return None, info, f"the controller's status {status!r} is not one of {STATUSES}"
        return u, info, None

    def _refuse(self, m, why: str, t0: float, info: dict | None = None):
        u, planned = self._safe_command(m)
        info = dict(info or {})
        info.update(status=Status.FALLBACK if planned else Status.SOLVER_FAILED, reason=why,
                    solve_time_s=time.perf_counter() - t0)
        return u, info

    def _safe_command(self, m) -> tuple[np.ndarray, bool]:
        """The controller's shifted plan if it has one (``True``), else the jets held."""
        source = getattr(self._inner, "safe_command", None)
        if callable(source):
            try:
                u = source(m)
                u = None if u is None else np.asarray(u, float).reshape(6)
            except Exception:   # noqa: BLE001 - a broken plan is no plan: hold the jets instead
                u = None
            if u is not None and np.all(np.isfinite(u)):
                return self.bound(u), True
        phi = self._phi_hold
        if isinstance(m, Measurement):
            lim = self._envelope.angle_max
            ok = np.isfinite(m.phi) & (np.abs(m.phi) <= lim)
            phi = np.where(ok, m.phi, phi)
        return np.concatenate([np.full(3, self._params.J_min), phi]), False

    def bound(self, u) -> np.ndarray:
        """``u`` with thrust clipped to [J_min, J_max] and angles beyond
        :data:`ANGLE_WRAP_RAD` wrapped into (-pi, pi] (a new array)."""
        J_min, J_max = self._fixed[0], self._fixed[1]
        v = np.asarray(u, dtype=float).reshape(6).tolist()
        # np.minimum(np.maximum(.)) on floats: the same numbers (NaN stays NaN)
        u = np.array([min(max(v[0], J_min), J_max), min(max(v[1], J_min), J_max),
                      min(max(v[2], J_min), J_max), v[3], v[4], v[5]])
        for i in (3, 4, 5):     # by the C library's functions, as the exported C's guard
            if abs(v[i]) > ANGLE_WRAP_RAD:
                u[i] = wrap_angle(v[i])
        return u


def check_request_limit_factor(value) -> float:
    """``value`` as a float when it is a valid request limit factor (a number >= 1, ``inf``
    allowed), else ``ValueError`` naming it."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 1.0
    if not ok:      # also NaN
        raise ValueError(f"request_limit_factor={value!r} is not allowed; use a number >= 1 "
                         "(times J_max) or math.inf to saturate every finite request")
    return float(value)


def is_guarded(controller) -> bool:
    """``True`` when ``controller`` is already behind the command guard."""
    return isinstance(controller, GuardedController)


def guard(controller, params: VerenikiParams | None = None, target=None,
          envelope: PlausibilityEnvelope | None = None,
          request_limit_factor: float = REQUEST_LIMIT_FACTOR) -> GuardedController:
    """``controller`` behind the command guard (itself when it already is).

    Parameters
    ----------
    controller : Controller
    params : model.VerenikiParams, optional
        The jets' limits (default the paper's).
    target : array-like, optional
        The task's target pose [m, m, rad]: the position plausibility is a distance from it.
    envelope : PlausibilityEnvelope, optional
        Default the shipped one.
    request_limit_factor : float, optional
        See :class:`GuardedController` (default :data:`REQUEST_LIMIT_FACTOR`).
    """
    if is_guarded(controller):
        return controller
    return GuardedController(controller, params, target, envelope, request_limit_factor)
