"""Environmental disturbances as the plant's ``w`` input (layout in :mod:`model.platform`).

An environment has ``reset(seed)``, ``sample(t, x) -> W`` and ``describe() -> dict``, where ``t``
is an array of the plant's sub-step times within one control period and ``W`` has shape
(15, len(t)); ``x`` is the plant state at the start of the period (for the cylinders' positions
and the heading).

Environments here
-----------------
* :class:`CalmWater` — nothing.
* :class:`ConstantCurrent` — a uniform current of constant speed and direction.
* :class:`SeaEnvironment` — the paper's "realistic environmental disturbances" (Sec. II-A,
  Fig. 3) built after Fossen (*Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011,
  ch. 8), configured by :class:`SeaConfig`:

  - **current**: speed from a first-order Gauss-Markov process (Fossen eq. 8.80,
    ``V_c_dot + mu V_c = w``, applied to the deviation from the mean speed) with the state held
    in [0, ``current_max``] m/s (default 0.514 m/s = 1 kn, the paper's bound), direction constant
    or slowly wandering (same process). It enters the Morison drag of eq. (2) as the water's
    velocity, not as a force;
  - **waves**: a long-crested irregular sea, JONSWAP or modified Pierson-Moskowitz spectrum
    (``H_s``, ``T_p``), as a sum of harmonics with random phases and random frequencies within
    equal bins (no periodic repetition); deep-water linear (Airy) kinematics at each cylinder's
    own position (so the phase differs between cylinders), averaged over the submerged depth, fed
    to eq. (2) as the water's velocity and acceleration. No vertical forces (the paper);
  - **wind**: mean speed plus gusts from the NORSOK (or Harris) spectrum, harmonics with random
    phases and frequencies within logarithmic bins, the total held in [0, 7.9] m/s (15 kn, the
    paper's bound); the wind wrench from :class:`model.wind.WindLoad` (Fossen eq. 8.22).

  By default every process pushes towards ``Task.disturbance_direction`` (against the task:
  for Task A from the target towards the start). All random numbers are drawn at ``reset(seed)``
  (or, for the current, in fixed-size chunks of one stream as the simulation advances), from
  independent streams of one :class:`numpy.random.SeedSequence`: the same seed gives
  bit-identical disturbances whatever the query pattern.

Directions are the directions the water flows, the waves travel and the wind blows *towards*, in
{I}, in radians.
"""


from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from model import NW, VerenikiParams
from model.validation import check_choice, check_finite, check_range
from model.wind import WindageParams, WindLoad
from ocp.interface import config_from_settings

from .sea import CURRENT_MAX, WIND_MAX, GaussMarkovCurrent, GustyWind, IrregularWaves, SeaConfig, TimeFactors
from .streams import STREAM_CURRENT, STREAM_WAVES, STREAM_WIND, random_stream, seed_entropy
from .tasks import get_task

#: Periods whose time-only disturbances a planned :class:`SeaEnvironment` computes at once.
PLAN_BLOCK = 512


@dataclass
class _Plan:
    """Sub-step times announced to :meth:`SeaEnvironment.plan`: rows, their index by start
    time, and the computed block(s)."""

    times: np.ndarray
    rows: dict
    blocks: dict = field(default_factory=dict)


# --- environments ----------------------------------------------------------------------------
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


class SeaEnvironment:
    """Current, waves and wind together (see the module docstring and :class:`SeaConfig`).

    Parameters
    ----------
    config : SeaConfig, optional
        Settings (default: the paper's conditions).
    task : sim.tasks.Task or str, optional
        Supplies the default direction (``Task.disturbance_direction``) when
        ``config.direction`` is ``None``; one of the two is required.
    params : model.VerenikiParams, optional
        Geometry for the wave kinematics (draft, cylinder positions) and the wind load.
    windage : model.wind.WindageParams, optional
        Aerodynamic assumptions of the wind load.

    Attributes
    ----------
    current : GaussMarkovCurrent
    waves : IrregularWaves
    wind : GustyWind
    wind_load : model.wind.WindLoad
    """

    name = "sea"

    def __init__(self, config: SeaConfig | None = None, task=None,
                 params: VerenikiParams | None = None, windage: WindageParams | None = None):
        self.config = cfg = config if config is not None else SeaConfig()
        if cfg.direction is not None:
            base = cfg.direction
        elif task is not None:
            task = get_task(task) if isinstance(task, str) else task
            base = task.disturbance_direction
        else:
            raise ValueError("direction=None: give SeaConfig.direction or a task whose "
                             "disturbance_direction the sea pushes towards")
        self.params = params if params is not None else VerenikiParams()
        self.directions = {
            "current": base if cfg.current_direction is None else cfg.current_direction,
            "waves": base if cfg.wave_direction is None else cfg.wave_direction,
            "wind": base if cfg.wind_direction is None else cfg.wind_direction,
        }
        self.current = GaussMarkovCurrent(cfg.current_speed, cfg.current_std,
                                          cfg.current_time_constant, self.directions["current"],
                                          cfg.current_direction_std, cfg.current_dt, cfg.frozen,
                                          cfg.current_max)
        self.waves = IrregularWaves(cfg, self.directions["waves"], self.params)
        self.wind = GustyWind(cfg, self.directions["wind"])
        self.wind_load = WindLoad(self.params, windage)
        self._corners = self.params.jet_positions            # cylinder axes in {B} (3, 2)
        self.entropy = None
        self._plan = None

    def reset(self, seed: int | None = None) -> None:
        """Draw every random quantity from the independent streams of ``seed``."""
        self.entropy = seed_entropy(seed)
        self.current.reset(random_stream(self.entropy, STREAM_CURRENT))
        self.waves.reset(random_stream(self.entropy, STREAM_WAVES))
        self.wind.reset(random_stream(self.entropy, STREAM_WIND))
        self._plan = None

    def plan(self, times) -> None:
        """Announce the sub-step times (n_periods, n_sub) that :meth:`sample` will be asked for,
        one row per call, after :meth:`reset`.

        What depends on time alone (the current's part of ``w``, the wind speed and the waves'
        time factors, :meth:`IrregularWaves.time_factors`) is then computed for blocks of
        :data:`PLAN_BLOCK` periods at once, the same numbers as one period at a time
        (``tests/sim/test_environment.py`` checks them bit for bit); a call at other times is
        computed as without a plan. The waves' space factors depend on the platform's position
        and stay per call.
        """
        times = np.asarray(times, float)
        if times.ndim != 2 or times.shape[1] < 1:
            raise ValueError(f"times has shape {times.shape}; plan takes (n_periods, n_sub)")
        self._plan = _Plan(times, {float(t0): i for i, t0 in enumerate(times[:, 0])})

    def _planned(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
        """The current's rows of ``w`` (6, n_sub), the wind speed (n_sub,) and the waves' time
        factors (:meth:`IrregularWaves.time_factors`, ``None`` without waves) at the planned
        times ``t``, or ``None`` when ``t`` is not a planned row."""
        plan = self._plan
        if plan is None or t.size != plan.times.shape[1]:
            return None
        times = t.tolist()                          # a few floats: cheaper than array tests
        row = plan.rows.get(times[0])
        if row is None or plan.times[row].tolist() != times:
            return None
        b, i = divmod(row, PLAN_BLOCK)
        block = plan.blocks.get(b)
        if block is None:
            plan.blocks.clear()                     # the loop moves forward: keep one block
            block = plan.blocks[b] = self._block(plan.times[b * PLAN_BLOCK:(b + 1) * PLAN_BLOCK])
        return block[0][i], block[1][i], None if block[2] is None else block[2][i].T

    def _block(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, TimeFactors | None]:
        """Current rows (n, 6, n_sub), wind speeds (n, n_sub) and the waves' time factors
        (:class:`sim.sea.TimeFactors`: ``[i]`` transposed, 2 n_sub x 2 n_waves, computed per
        period when asked for) of the periods ``times``."""
        n, n_sub = times.shape
        Vc, bc = self.current.at(times.reshape(-1))
        cur = np.zeros((6, n * n_sub))
        cur[0:6:2, :] = Vc * np.cos(bc)
        cur[1:6:2, :] = Vc * np.sin(bc)
        return (np.ascontiguousarray(cur.reshape(6, n, n_sub).transpose(1, 0, 2)),
                self.wind.speed_periods(times),
                self.waves.time_factors_periods(times) if self.waves.enabled else None)

    def cylinder_positions(self, x) -> np.ndarray:
        """Inertial positions (3, 2) of the cylinders A, B, C for the state ``x``."""
        x = np.asarray(x, float)
        c, s = math.cos(x[2]), math.sin(x[2])          # R(psi) of eq. (4), plane part
        return x[0:2][None, :] + self._corners @ np.array([[c, s], [-s, c]])

    def sample(self, t, x) -> np.ndarray:
        """The plant's ``w`` (15, len(t)) at times ``t`` for the state ``x`` at the period's start."""
        t = np.atleast_1d(np.asarray(t, float))
        x = np.asarray(x, float).reshape(-1)
        W = np.zeros((NW, t.size))
        planned = self._planned(t)
        factors = None
        if planned is not None:
            W[0:6, :], Vw, factors = planned
        else:
            Vc, bc = self.current.at(t)
            W[0:6:2, :] = Vc * np.cos(bc)
            W[1:6:2, :] = Vc * np.sin(bc)
            Vw = self.wind.speed(t)
        if self.waves.enabled:
            v, a = self.waves.kinematics(t, self.cylinder_positions(x), factors)   # (3, n_t)
            # rows (cylinder, x|y, time): the velocity adds to the current, the acceleration
            ve = self.waves.e[None, :, None]
            W[0:6].reshape(3, 2, t.size)[...] += v[:, None, :] * ve
            np.multiply(a[:, None, :], ve, out=W[6:12].reshape(3, 2, t.size))
        if (Vw > 0).any():
            W[12:15, :] = self.wind_load.many(x[2], x[3:6], Vw, self.directions["wind"])
        return W

    def current_speed(self, t) -> np.ndarray:
        """Current speed [m/s] at times ``t``."""
        return self.current.at(np.atleast_1d(np.asarray(t, float)))[0]

    def wind_speed(self, t) -> np.ndarray:
        """Wind speed [m/s] at times ``t``."""
        return self.wind.speed(t)

    def describe(self) -> dict:
        cfg = dataclasses.asdict(self.config)
        return {
            "kind": self.name, "config": cfg, "seed_entropy": self.entropy,
            "directions_rad": dict(self.directions),
            "wave_band_m0_fraction": (self.waves.band_m0 / self.waves.m0) if self.waves.enabled
            else None,
            "wind_gust_std_band_m_s": math.sqrt(self.wind.band_variance),
            "wind_gust_std_total_m_s": math.sqrt(self.wind.total_variance),
            "windage": dataclasses.asdict(self.wind_load.windage),
            "windage_areas_m2": dict(self.wind_load.areas),
        }


#: Every environment kind :func:`make_environment` builds.
ENVIRONMENTS = ("calm", "current", "sea")
#: The kind a study uses unless told otherwise: the realistic sea.
DEFAULT_ENVIRONMENT = "sea"


def available_environments() -> tuple[str, ...]:
    """The kinds :func:`make_environment` builds (:data:`ENVIRONMENTS`)."""
    return ENVIRONMENTS


def default_environment() -> str:
    """The default kind, the realistic sea (its default settings: :class:`SeaConfig`)."""
    return DEFAULT_ENVIRONMENT


def make_environment(kind: str, task=None, **settings):
    """The one factory of environments.

    Parameters
    ----------
    kind : str
        ``"calm"`` (no settings), ``"current"`` (settings ``speed`` [m/s], ``direction`` [rad])
        or ``"sea"`` (settings: fields of :class:`SeaConfig`).
    task : sim.tasks.Task or str, optional
        Supplies the default direction (``Task.disturbance_direction``) of ``current`` (0 rad
        without a task) and ``sea``.
    **settings
        The kind's settings.

    Notes
    -----
    There is no seed here: the run's seed is given once, to :func:`sim.simulate.simulate` (or
    :func:`sim.simulate.closed_loop`), which calls ``reset(seed)`` before the first step.

    Raises
    ------
    ValueError
        For an unknown kind or setting.
    """
    check_choice("environment", kind, ENVIRONMENTS)
    if kind == "calm":
        if settings:
            raise ValueError(f"setting {sorted(settings)[0]!r} is not known to the calm sea")
        return CalmWater()
    if kind == "current":
        unknown = sorted(set(settings) - {"speed", "direction"})
        if unknown:
            raise ValueError(f"setting {unknown[0]!r} is not known to ConstantCurrent; "
                             "allowed: speed, direction")
        direction = settings.get("direction")
        if direction is None:
            t = get_task(task) if isinstance(task, str) else task
            direction = t.disturbance_direction if t is not None else 0.0
        return ConstantCurrent(settings.get("speed", SeaConfig.current_speed), direction)
    return SeaEnvironment(config_from_settings(SeaConfig, settings), task=task)


__all__ = ["CURRENT_MAX", "DEFAULT_ENVIRONMENT", "ENVIRONMENTS", "WIND_MAX", "CalmWater",
           "ConstantCurrent", "SeaConfig", "SeaEnvironment", "available_environments",
           "default_environment", "make_environment"]
