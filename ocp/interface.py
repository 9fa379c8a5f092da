"""The one interface every controller implements, and the data it exchanges with the simulator.

A controller is an object with

* ``name`` (str) and ``dt`` (control period [s]);
* ``reset(t0, measurement)`` — clears all internal state (integrators, filters, warm starts);
* ``step(t, measurement) -> (command, info)`` — ``command`` is the 6-vector jet command
  ``[Jdes_A, Jdes_B, Jdes_C, phides_A, phides_B, phides_C]`` [N, rad] and ``info`` a small dict
  (solver status, iterations, solve time, desired wrench ...);
* optionally ``prepare()`` (:class:`Preparable`) — the part of the next step that does not
  depend on its measurement, which the closed loop calls after applying each command.

The simulator knows nothing else about controllers; it picks them by name from
:mod:`ocp.registry`.

Status vocabulary
-----------------
``info["status"]`` is one of :data:`STATUSES` for every controller; the detail (which solver,
which OSQP status, which measurement entry) goes to ``info["reason"]``:

* ``ok`` — the control law (and its solver, if any) produced the command;
* ``fallback`` — the solver or QP failed, or its answer was not accepted; the command is the
  safe one (the shifted last plan where there is one);
* ``solver_failed`` — the solver failed and there was nothing to fall back on but the idle
  command;
* ``nonfinite_measurement`` — a measurement entry was NaN or infinite: it never reached the law;
* ``implausible_measurement`` — a finite measurement outside the plausibility envelope.

Everything but ``ok`` counts as a failed step in a run's metrics.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from model.validation import (
    BOOL_WORDS,
    check_finite,
    check_positive,
    check_settings,
    check_vector,
    setting_fields,
)


class Status:
    """The status vocabulary shared by every controller (see the module docstring)."""

    OK = "ok"
    FALLBACK = "fallback"
    SOLVER_FAILED = "solver_failed"
    NONFINITE_MEASUREMENT = "nonfinite_measurement"
    IMPLAUSIBLE_MEASUREMENT = "implausible_measurement"


#: Every status a controller may report.
STATUSES = (Status.OK, Status.FALLBACK, Status.SOLVER_FAILED, Status.NONFINITE_MEASUREMENT,
            Status.IMPLAUSIBLE_MEASUREMENT)


def is_failure(status: str) -> bool:
    """``True`` for every status but ``ok``: what a run counts as a failed step."""
    return status != Status.OK


#: A measurement's vector entries, in the order of :meth:`Measurement.from_values`.
MEASUREMENT_ENTRIES = ("eta", "nu", "eta_dot", "eta_ddot", "J", "phi")


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float).reshape(-1)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Measurement:
    """What a controller is given at each step.

    Attributes
    ----------
    t : float
        Time [s].
    eta : numpy.ndarray
        Position and heading ``[x, y, psi]`` in {I} [m, m, rad] (true or filtered GPS/compass).
    nu : numpy.ndarray
        Body velocities ``[u, v, r]`` [m/s, m/s, rad/s] (true, or from the differenced estimate).
    eta_dot : numpy.ndarray
        Inertial velocity ``[x_dot, y_dot, psi_dot]`` [m/s, m/s, rad/s] (true or estimated).
    eta_ddot : numpy.ndarray
        Inertial acceleration [m/s^2, m/s^2, rad/s^2] (true or estimated).
    J : numpy.ndarray
        Actual jet thrusts [N], as reported by the jets.
    phi : numpy.ndarray
        Actual jet angles [rad], as reported by the jets.
    """

    t: float
    eta: np.ndarray
    nu: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray
    J: np.ndarray
    phi: np.ndarray

    def __post_init__(self) -> None:
        for name in MEASUREMENT_ENTRIES:
            object.__setattr__(self, name, _ro(getattr(self, name)))
            if getattr(self, name).size != 3:
                raise ValueError(f"Measurement.{name} must have 3 entries")

    @classmethod
    def from_values(cls, t: float, values) -> Measurement:
        """The measurement whose 18 entries are ``values``, in the order eta, nu, eta_dot,
        eta_ddot, J, phi (a sequence of floats).

        The same measurement as ``Measurement(t, eta, nu, ...)``, built with one array instead
        of six copies (a sensor's per-step path): each entry is a read-only view of it, which
        :func:`ocp.guard.check_measurement` tests at once.
        """
        v = np.array(values, dtype=float)
        if v.shape != (18,):
            raise ValueError(f"values has shape {v.shape}; a Measurement has 18 entries")
        v.setflags(write=False)
        m = object.__new__(cls)
        object.__setattr__(m, "t", t)
        for i, name in enumerate(MEASUREMENT_ENTRIES):
            object.__setattr__(m, name, v[3 * i:3 * i + 3])
        object.__setattr__(m, "_stacked", v)
        return m

    def stacked(self) -> np.ndarray:
        """Every entry in one (18,) array, in the order of :meth:`from_values` (read-only)."""
        v = self.__dict__.get("_stacked")
        if v is None:
            v = np.concatenate([getattr(self, name) for name in MEASUREMENT_ENTRIES])
            v.setflags(write=False)
        return v

    @property
    def x(self) -> np.ndarray:
        """The 12-state ``[eta, nu, J, phi]`` this measurement describes."""
        return np.concatenate([self.eta, self.nu, self.J, self.phi])

    @property
    def finite(self) -> bool:
        """``True`` when every entry is finite (a controller must never act on NaN)."""
        return bool(np.isfinite(self.stacked()).all())


@dataclass(frozen=True)
class ControlProblem:
    """What a controller is asked to do: one task of Sec. V, seen from the controller.

    Attributes
    ----------
    name : str
        Task name (``"A"`` or ``"B"``); controllers may keep per-task tuning under it.
    eta_start : numpy.ndarray
        Start pose ``[x, y, psi]`` [m, m, rad].
    eta_target : numpy.ndarray
        Target pose [m, m, rad].
    t_final : float
        Task duration T [s].
    target_radius : float
        Radius of the target circle [m].
    heading_tolerance : float
        Heading tolerance around the target heading [rad].
    """

    name: str
    eta_start: np.ndarray
    eta_target: np.ndarray
    t_final: float = 600.0
    target_radius: float = 5.0
    heading_tolerance: float = math.radians(10.0)
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "eta_start", check_vector("eta_start", self.eta_start, 3))
        object.__setattr__(self, "eta_target", check_vector("eta_target", self.eta_target, 3))
        check_positive("t_final", self.t_final, " s")
        check_positive("target_radius", self.target_radius, " m")
        check_positive("heading_tolerance", self.heading_tolerance, " rad")


@runtime_checkable
class Controller(Protocol):
    """Structural type of a controller (see the module docstring)."""

    name: str
    dt: float

    def reset(self, t0: float, measurement: Measurement) -> None: ...

    def step(self, t: float, measurement: Measurement) -> tuple[np.ndarray, dict[str, Any]]: ...


@runtime_checkable
class Preparable(Protocol):
    """A controller whose step has a preparation phase (the NMPC's real-time step): the closed
    loop calls ``prepare()`` after applying each command, before the next measurement, so that
    the next ``step`` only does what depends on that measurement. Optional: ``step`` alone
    gives the same commands (it prepares itself when nothing was prepared)."""

    def prepare(self) -> None: ...


def check_dt(dt) -> float:
    """A control period in (0, 10] s."""
    v = check_finite("dt", dt)
    if not 0.0 < v <= 10.0:
        raise ValueError(f"dt={v:g} s is outside the allowed range (0, 10] s")
    return v


def parse_setting_value(raw: str):
    """The value of a ``KEY=VALUE`` setting (the CLI's ``--set``) from its text.

    Parameters
    ----------
    raw : str
        The text after ``=``.

    Returns
    -------
    bool, float, tuple of float or str
        ``true/false/yes/no/on/off`` (any case, :data:`model.validation.BOOL_WORDS`) as a bool;
        a number as a float (``1``/``0`` too: a boolean field takes them through
        :func:`model.validation.coerce_setting`); a comma list of numbers as a tuple of floats;
        anything else the text itself.

    Raises
    ------
    TypeError
        If ``raw`` is not a string.
    ValueError
        For a non-finite number (``nan``, ``inf``): no setting takes one.
    """
    if not isinstance(raw, str):
        raise TypeError(f"setting value {raw!r} is not text; give the text after '='")
    low = raw.strip().lower()
    if low in BOOL_WORDS and low not in ("0", "1"):
        return BOOL_WORDS[low]
    try:
        parts = [float(v) for v in raw.split(",")]
    except ValueError:
        return raw
    if not all(math.isfinite(v) for v in parts):
        raise ValueError(f"setting value {raw!r} is not finite; give a finite number")
    return parts[0] if len(parts) == 1 else tuple(parts)


def config_from_settings(cls, settings: dict, base=None):
    """Build the ``*Config`` dataclass ``cls`` from ``settings`` (on top of ``base``).

    The one settings -> config conversion of every controller. ``settings`` may hold
    ``aggressiveness`` (float > 0): the config is then built without it and scaled with its
    ``scaled(aggressiveness)`` method.

    Parameters
    ----------
    cls : type
        A frozen ``*Config`` dataclass.
    settings : dict
        Field overrides (not modified), plus the optional ``aggressiveness``.
    base : cls, optional
        The config the overrides apply to (default ``cls()`` with the overrides).

    Raises
    ------
    ValueError
        For a name that is not a field of ``cls`` (listing the allowed ones), or
        ``aggressiveness`` given to a config that has no ``scaled`` method.
    """
    settings = dict(settings)
    scale = settings.pop("aggressiveness", None)
    if scale is not None and not callable(getattr(cls, "scaled", None)):
        raise ValueError(f"aggressiveness={scale!r} is not allowed: {cls.__name__} has no "
                         "aggressiveness setting")
    names = [f.name for f in setting_fields(cls)]
    unknown = sorted(set(settings) - set(names))
    if unknown:
        raise ValueError(f"setting {unknown[0]!r} is not known to {cls.__name__}; "
                         f"allowed: {', '.join(names)}")
    settings = check_settings(cls, settings)     # strict booleans, no text in number fields
    cfg = dataclasses.replace(base, **settings) if base is not None else cls(**settings)
    return cfg.scaled(scale) if scale is not None else cfg
