"""Settings of a capability analysis, static and dynamic: :class:`CapabilityConfig`.

One frozen dataclass holds every setting of ``vereniki capability`` that changes a result; the
CLI translates its options into it once (:mod:`sim.cli.capability`), the static analysis
(:mod:`sim.study.capability.static`) and the dynamic one read it. Where to write, how many
workers and whether to resume are arguments of :func:`sim.study.capability.run_capability`,
not settings: they never change a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from model.validation import check_choice, check_finite, check_range
from ocp.registry import available_controllers
from sim.spectra import WAVE_SPECTRA

from .relation import CURRENT_LIMIT_M_S, IntensityRelation
from .result import CASES, DEFAULT_DIRECTIONS, PLOT_CONVENTIONS, check_directions
from .seeds import check_seeds

#: Default thrust utilisation limit [-]: a quasi-static balance holds only the mean loads, so DP
#: practice (IMCA M 140, DNV-ST-0111 Level 2; Smogeli's DynCap comparison) keeps a reserve of
#: thrust for the dynamics (gusts, slowly varying wave loads, the controller's own motion).
#: 0.8 leaves 20 % of each jet's 20 kN for them; ``--utilisation`` changes it. It is also
#: DNV-ST-0111 Level 1's dynamic factor 1.25 on the environmental loads: 1/1.25 = 0.8.
DEFAULT_UTILISATION = 0.8
#: Default thrust loss factor [-]: 1.0, none (DNV-ST-0111 Level 1's general losses: 0.9).
DEFAULT_THRUST_LOSS = 1.0
#: The paper's footprint: a 5 m circle at +-10 deg heading (Sec. V, the tasks' target).
DEFAULT_FOOTPRINT_RADIUS_M = 5.0
DEFAULT_HEADING_TOLERANCE_DEG = 10.0
#: When a failure case's jet fails: from the start, or at the settling time (the transient).
FAILURE_MODES = ("from-start", "transient")
#: Where each direction's dynamic search starts: from the direction before it (in turn, per
#: case), or every one at once from its static limit.
SEARCH_STARTS = ("neighbour", "static")
#: Dynamic runs: the platform starts on station; what happens before ``settling_time_s`` is not
#: judged; a run lasts ``duration_s``.
DEFAULT_SETTLING_TIME_S = 300.0
DEFAULT_DURATION_S = 1200.0
#: ``--quick``: shorter dynamic runs.
QUICK_SETTLING_TIME_S = 200.0
QUICK_DURATION_S = 600.0


@dataclass(frozen=True)
class CapabilityConfig:
    """What a capability analysis computes.

    Attributes
    ----------
    directions_deg : tuple of float
        Directions the environment goes towards, relative to the heading [deg], each in
        [0, 360), at least one (:mod:`sim.study.capability.result`); default 0, 10, ..., 350.
    relation_file : str or None
        Wind-wave(-current) relation: a shipped one's short name (``"dnv"``, ``"pm"``:
        :data:`~sim.study.capability.relation.RELATIONS`) or a CSV file
        (:class:`~sim.study.capability.relation.IntensityRelation`); ``None``: ``"dnv"``,
        DNV-ST-0111 Table 2-1.
    current_speed_m_s : float or None
        A constant current [m/s], in [0, 1]; ``None`` (default): the relation's current column
        per wind speed, or 0.514 m/s (1 kn, the paper's bound) for a relation without one.
    utilisation_limit : float
        Largest thrust of a jet as a fraction of its usable thrust [-], in (0, 1]; default 0.8
        (= 1/1.25, DNV-ST-0111 Level 1's dynamic factor).
    thrust_loss : float
        Factor on each jet's thrust [-], in (0, 1]: the usable thrust is ``thrust_loss * J_max``
        (J_max = 20 kN); default 1.0 (none; 0.9 is Level 1's general 10 % loss). Static
        analysis only: the dynamic runs' jets keep J_max.
    wave_spectrum : str
        Spectrum of the sea at each intensity, ``"pm"`` (default: the relation's sea is fully
        developed) or ``"jonswap"`` (gamma 3.3).
    wind_tolerance_m_s : float
        Bracket width at which the static analysis's fallback bisection on the wind speed stops
        [m/s], in (0, 1] (the direct problem is solved to IPOPT's tolerance).
    dynamic : bool
        Also run the time-domain (Level 3 style) analysis.
    controllers : tuple of str
        Controllers of the dynamic analysis (registered names); at least one when ``dynamic``.
    footprint_radius_m : float
        A dynamic case passes while the platform stays within this distance of its station
        after the settling time [m], > 0; default 5 (the paper's circle).
    heading_tolerance_deg : float
        ... and within this heading error [deg], in (0, 180]; default 10.
    settling_time_s : float
        Time not judged at the start of a dynamic run [s], >= 0 and < ``duration_s``.
    duration_s : float
        Length of a dynamic run [s], > 0.
    seed0 : int
        First seed of the dynamic runs' seas, >= 0.
    seeds : int
        Seas run at every probe of the dynamic search [-], in [1, 1000]; default 1 (every
        direction runs ``seed0``; :func:`~sim.study.capability.seeds.probe_seeds`).
    seed_pass_fraction : float
        A probe holds when at least this fraction of its seeds hold [-], in (0, 1]; default 1
        (all of them).
    convention : str
        How the figures draw the directions, a plotting option that changes no number:
        ``"marine"`` (default: bow up, clockwise, where the environment comes from) or
        ``"math"`` (0 deg right, counter-clockwise, where it goes towards).
    failure_mode : str
        When a failure case's jet fails in the dynamic runs: ``"from-start"`` (default: out of
        service from ``t = 0``, the controller configured so) or ``"transient"`` (intact until
        ``settling_time_s``, then it fails and the controller is told after the detection delay
        of :class:`sim.faults.JetFailure`: the run judges the transient; needs a settling time
        > 0).
    cases : tuple of str
        The cases analysed, of :data:`~sim.study.capability.result.CASES` (default all: intact
        and each single jet failure); the worst single failure is the envelope of the failures
        among them (none without a failure).
    search_start : str
        Where each direction's dynamic search starts: ``"neighbour"`` (default) from the
        direction before it, its dynamic limit scaled by the ratio of the two directions'
        static limits (the first direction from its static limit; the directions of a case are
        searched in turn, so a case runs one search at a time), or ``"static"`` from its static
        limit, every search at once (as parallel as the workers allow: for a cluster). A
        neighbour's start is closer: about 40 % fewer runs (:mod:`.dynamic_search`).
    """

    directions_deg: tuple = DEFAULT_DIRECTIONS
    relation_file: str | None = None
    current_speed_m_s: float | None = None
    utilisation_limit: float = DEFAULT_UTILISATION
    thrust_loss: float = DEFAULT_THRUST_LOSS
    wave_spectrum: str = "pm"
    wind_tolerance_m_s: float = 0.01
    dynamic: bool = False
    controllers: tuple = ()
    footprint_radius_m: float = DEFAULT_FOOTPRINT_RADIUS_M
    heading_tolerance_deg: float = DEFAULT_HEADING_TOLERANCE_DEG
    settling_time_s: float = DEFAULT_SETTLING_TIME_S
    duration_s: float = DEFAULT_DURATION_S
    seed0: int = 0
    seeds: int = 1
    seed_pass_fraction: float = 1.0
    convention: str = PLOT_CONVENTIONS[0]
    cases: tuple = CASES
    failure_mode: str = "from-start"
    search_start: str = SEARCH_STARTS[0]

    def __post_init__(self) -> None:
        object.__setattr__(self, "directions_deg", check_directions(self.directions_deg))
        if self.relation_file is not None and not isinstance(self.relation_file, str):
            object.__setattr__(self, "relation_file", str(self.relation_file))
        if self.current_speed_m_s is not None:
            check_range("current_speed_m_s", self.current_speed_m_s, 0.0, CURRENT_LIMIT_M_S, " m/s")
        check_range("utilisation_limit", self.utilisation_limit, 0.0, 1.0, low_open=True)
        check_range("thrust_loss", self.thrust_loss, 0.0, 1.0, low_open=True)
        check_choice("wave_spectrum", self.wave_spectrum, WAVE_SPECTRA)
        check_range("wind_tolerance_m_s", self.wind_tolerance_m_s, 0.0, 1.0, " m/s", low_open=True)
        if not isinstance(self.dynamic, bool):
            raise ValueError(f"dynamic={self.dynamic!r} is not allowed; it must be true or false")
        controllers = (self.controllers,) if isinstance(self.controllers, str) else self.controllers
        controllers = tuple(dict.fromkeys(controllers))
        known = available_controllers()
        for name in controllers:
            check_choice("controller", name, known)
        if self.dynamic and not controllers:
            raise ValueError("controllers=() is empty; the dynamic analysis needs at least one "
                             f"controller, choose from {', '.join(known)}")
        object.__setattr__(self, "controllers", controllers)
        check_range("footprint_radius_m", self.footprint_radius_m, 0.0, math.inf, " m",
                    low_open=True, high_open=True)
        check_range("heading_tolerance_deg", self.heading_tolerance_deg, 0.0, 180.0, " deg",
                    low_open=True)
        check_range("duration_s", self.duration_s, 0.0, 1e6, " s", low_open=True)
        settle = check_finite("settling_time_s", self.settling_time_s)
        if not 0.0 <= settle < self.duration_s:
            raise ValueError(f"settling_time_s={settle:g} s is outside the allowed range "
                             f"[0, duration_s={self.duration_s:g}) s")
        if isinstance(self.seed0, bool) or not isinstance(self.seed0, int) or self.seed0 < 0:
            raise ValueError(f"seed0={self.seed0!r} is not allowed; it must be an integer >= 0")
        seeds, fraction = check_seeds(self.seeds, self.seed_pass_fraction)
        object.__setattr__(self, "seeds", seeds)
        object.__setattr__(self, "seed_pass_fraction", fraction)
        check_choice("convention", self.convention, PLOT_CONVENTIONS)
        check_choice("failure_mode", self.failure_mode, FAILURE_MODES)
        check_choice("search_start", self.search_start, SEARCH_STARTS)
        if self.failure_mode == "transient" and settle <= 0.0:
            raise ValueError("settling_time_s=0 s is not allowed with failure_mode='transient'; "
                             "the jet fails at the settling time, which must be > 0 s")
        cases = (self.cases,) if isinstance(self.cases, str) else tuple(self.cases)
        for case in cases:
            check_choice("cases", case, CASES)
        if not cases:
            raise ValueError(f"cases=() is empty; choose among {', '.join(CASES)}")
        object.__setattr__(self, "cases", tuple(c for c in CASES if c in cases))

    def relation(self) -> IntensityRelation:
        """The intensity relation these settings name (file read and checked)."""
        return IntensityRelation.named(self.relation_file, self.current_speed_m_s)

    def footprint(self) -> dict:
        """The footprint settings for ``capability.json``."""
        return {"radius_m": self.footprint_radius_m,
                "heading_tolerance_deg": self.heading_tolerance_deg,
                "settling_time_s": self.settling_time_s, "duration_s": self.duration_s}


__all__ = ["FAILURE_MODES", "DEFAULT_DURATION_S", "DEFAULT_THRUST_LOSS",
           "DEFAULT_FOOTPRINT_RADIUS_M", "DEFAULT_HEADING_TOLERANCE_DEG",
           "DEFAULT_SETTLING_TIME_S", "DEFAULT_UTILISATION", "QUICK_DURATION_S",
           "QUICK_SETTLING_TIME_S", "SEARCH_STARTS", "CapabilityConfig"]
