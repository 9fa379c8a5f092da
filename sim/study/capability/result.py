"""The shape of a capability result, shared by the static and the dynamic analyses: the
``capability.json`` contract.

Directions
----------
A direction is where the environment (wind, waves and current, collinear) goes *towards*, as
everywhere in the project (:mod:`sim.environment`), measured in the platform's body frame {B}
from its x-axis towards its y-axis, in degrees: 0 deg pushes the platform along +x (towards
jet A's corner), 180 deg along -x (towards the base BC). With the platform at heading 0 this is
the inertial direction that :class:`sim.sea.SeaConfig` takes (in radians).

Cases
-----
:data:`CASES`: ``intact`` and one single failure per jet, ``jet_<k>_failed``, in which that
jet's thrust bound is J_min (it idles and cannot push). The worst single failure is the
envelope of the three failures (:func:`worst_failure`).

``capability.json`` (schema ``sim/data/capability.schema.json``; keys are added, never renamed)
-------------------------------------------------------------------------------------------------
::

    {"settings": {"relation": {...}, "current_speed_m_s": ..., "utilisation_limit": ...,
                  "footprint": {"radius_m", "heading_tolerance_deg", "settling_time_s",
                                "duration_s"}, ...},
     "static": {"directions_deg": [...],
                "cases": {"intact": ENTRY, "jet_A_failed": ENTRY, ...},
                "worst_failure": ENTRY + {"case": [failure name per direction]}},
     "dynamic": {"<controller>": {"directions_deg": [...],
                                  "cases": {case: ENTRY, ...},        # the cases it ran
                                  "unavailable": {case: "why", ...},  # cases it cannot run
                                  "runs": [...],                      # one record per run
                                  "footprint": {...}}}}

with ENTRY = :meth:`CapabilityCurve.to_dict` (``limit_wind_speed_m_s``, ``dp_number``,
``utilisation``, lists aligned with ``directions_deg``). :func:`curves_entry` builds the
``{"directions_deg", "cases"}`` part for either analysis. ``static`` and each ``dynamic`` entry
also hold ``dnv_numbers`` (:func:`dnv_numbers`).

DNV-ST-0111 capability numbers
------------------------------
``DP capability-L1(A,B,C,D)`` (:func:`dnv_numbers`, :func:`dnv_label`): A the lowest DP number of
the intact platform for an environment coming from within +-30 deg of the bow, B the lowest
over all directions; C and D the same for the worst single failure. Vereniki's bow is its +x axis
(jet A's corner). An environment *coming from* within +-30 deg of the bow goes *towards*
180 +- 30 deg in this module's convention, so A and C are the minima over the directions in
[150, 210] deg (both ends included; :func:`in_bow_sector`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model import JETS
from model.validation import check_finite

#: The cases of every capability analysis, in this order.
CASES = ("intact", *(f"jet_{k}_failed" for k in JETS))
#: The failure cases (each one jet at J_min).
FAILURES = CASES[1:]
#: How the figures draw a direction (:mod:`sim.study.capability.figures`; no number changes):
#: ``"marine"`` (default) bow up, clockwise, where the environment comes from (towards + 180
#: deg); ``"math"`` 0 deg to the right, counter-clockwise, where it goes towards.
PLOT_CONVENTIONS = ("marine", "math")
#: Half-width of DNV-ST-0111's bow sector [deg]: where the environment comes from, about the bow.
BOW_SECTOR_DEG = 30.0
#: Default direction step [deg] and the ``--quick`` one (12 directions).
DEFAULT_STEP_DEG = 10.0
QUICK_STEP_DEG = 30.0


def failed_jet(case: str) -> int | None:
    """Index (0, 1, 2 for A, B, C) of the jet a case has failed; ``None`` for ``intact``.

    Raises
    ------
    ValueError
        For a name not in :data:`CASES`.
    """
    if case not in CASES:
        raise ValueError(f"case={case!r} is not known; choose one of {', '.join(CASES)}")
    return None if case == "intact" else JETS.index(case[4])


def directions_from_step(step_deg: float) -> tuple:
    """``0, step, 2 step, ...`` below 360 deg; ``step`` in (0, 360] and dividing 360 is not
    required (the last direction is the largest multiple below 360)."""
    s = check_finite("direction_step_deg", step_deg)
    if not 0.0 < s <= 360.0:
        raise ValueError(f"direction_step_deg={s:g} deg is outside the allowed range (0, 360] deg")
    n = int(math.ceil(360.0 / s - 1e-9))
    return tuple(round(k * s, 9) for k in range(n))


def check_directions(directions_deg) -> tuple:
    """The directions as a sorted tuple of floats in [0, 360) deg, each once.

    Raises
    ------
    ValueError
        For an empty set, a value that is not finite, outside [0, 360) or repeated.
    """
    try:
        values = [check_finite("directions_deg", d) for d in directions_deg]
    except TypeError:
        raise ValueError(f"directions_deg={directions_deg!r} is not a list of numbers") from None
    if not values:
        raise ValueError("directions_deg=[] is empty; give at least one direction in [0, 360) deg")
    for d in values:
        if not 0.0 <= d < 360.0:
            raise ValueError(f"directions_deg={d:g} deg is outside the allowed range [0, 360) deg")
    if len(set(values)) != len(values):
        dup = next(d for d in values if values.count(d) > 1)
        raise ValueError(f"directions_deg={dup:g} deg is given twice; give each direction once")
    return tuple(sorted(values))


#: The default directions: 0, 10, ..., 350 deg.
DEFAULT_DIRECTIONS = directions_from_step(DEFAULT_STEP_DEG)
#: The ``--quick`` directions: 0, 30, ..., 330 deg.
QUICK_DIRECTIONS = directions_from_step(QUICK_STEP_DEG)


@dataclass(frozen=True)
class CapabilityCurve:
    """One case's capability over the directions (static or one controller's dynamic).

    Attributes
    ----------
    case : str
        One of :data:`CASES` (or ``"worst_failure"`` for the envelope).
    directions_deg : tuple of float
        The directions [deg] (module docstring).
    limit_wind_speed_m_s : tuple of float
        Per direction, the largest wind speed of the intensity scale that is held [m/s]; 0 where
        not even calm with the current is held; the scale's top where all of it is held.
    dp_number : tuple of int
        Per direction, the highest Beaufort number held (-1: none).
    utilisation : tuple of tuple of float
        Per direction, each jet's thrust at the limit as a fraction of J_max [-] (A, B, C).
    """

    case: str
    directions_deg: tuple
    limit_wind_speed_m_s: tuple
    dp_number: tuple
    utilisation: tuple

    def __post_init__(self) -> None:
        n = len(self.directions_deg)
        for name in ("limit_wind_speed_m_s", "dp_number", "utilisation"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} entries for {n} "
                                 "directions; they must be aligned")
        object.__setattr__(self, "directions_deg", tuple(float(d) for d in self.directions_deg))
        object.__setattr__(self, "limit_wind_speed_m_s",
                           tuple(float(v) for v in self.limit_wind_speed_m_s))
        object.__setattr__(self, "dp_number", tuple(int(b) for b in self.dp_number))
        object.__setattr__(self, "utilisation",
                           tuple(tuple(float(u) for u in row) for row in self.utilisation))

    def to_dict(self) -> dict:
        """The contract's entry: ``limit_wind_speed_m_s``, ``dp_number``, ``utilisation``."""
        return {"limit_wind_speed_m_s": list(self.limit_wind_speed_m_s),
                "dp_number": list(self.dp_number),
                "utilisation": [list(row) for row in self.utilisation]}

    @classmethod
    def from_dict(cls, case: str, directions_deg, entry: dict) -> CapabilityCurve:
        """The curve of one ``capability.json`` entry."""
        return cls(case, tuple(directions_deg), tuple(entry["limit_wind_speed_m_s"]),
                   tuple(entry["dp_number"]), tuple(tuple(r) for r in entry["utilisation"]))


def curves_entry(curves: dict) -> dict:
    """``{"directions_deg": [...], "cases": {case: entry}}`` of curves on the same directions
    (cases in :data:`CASES` order)."""
    if not curves:
        raise ValueError("curves={} is empty; give at least one case")
    dirs = {c.directions_deg for c in curves.values()}
    if len(dirs) != 1:
        raise ValueError("the curves are not on the same directions; they must be aligned")
    order = [c for c in CASES if c in curves] + [c for c in curves if c not in CASES]
    return {"directions_deg": list(dirs.pop()), "cases": {c: curves[c].to_dict() for c in order}}


def worst_failure(curves: dict) -> tuple[CapabilityCurve, tuple]:
    """The envelope of the single failures: per direction the failure with the lowest limit.

    Parameters
    ----------
    curves : dict
        Case name -> :class:`CapabilityCurve`, holding at least the failures present.

    Returns
    -------
    (CapabilityCurve, tuple of str)
        The envelope (``case="worst_failure"``) and, per direction, which failure it is.
    """
    names = [c for c in FAILURES if c in curves]
    if not names:
        raise ValueError(f"no failure case among {sorted(curves)}; need one of {', '.join(FAILURES)}")
    first = curves[names[0]]
    limits = np.array([curves[c].limit_wind_speed_m_s for c in names])
    pick = np.argmin(limits, axis=0)
    rows = range(len(first.directions_deg))
    return (CapabilityCurve("worst_failure", first.directions_deg,
                            tuple(limits[pick[i], i] for i in rows),
                            tuple(curves[names[pick[i]]].dp_number[i] for i in rows),
                            tuple(curves[names[pick[i]]].utilisation[i] for i in rows)),
            tuple(names[pick[i]] for i in rows))


def in_bow_sector(direction_deg: float) -> bool:
    """Whether an environment going towards ``direction_deg`` [deg] (relative to the heading)
    comes from within +-:data:`BOW_SECTOR_DEG` of the bow (+x): towards-direction within
    180 +- 30 deg, ends included."""
    d = check_finite("direction_deg", direction_deg)
    off = abs((d - 180.0 + 180.0) % 360.0 - 180.0)      # angle between d and 180 deg, in [0, 180]
    return off <= BOW_SECTOR_DEG + 1e-9


def dnv_numbers(section: dict) -> dict:
    """DNV-ST-0111's ``{A, B, C, D}`` of a ``capability.json`` section (``directions_deg`` and
    ``cases``; module docstring): per direction the worst single failure's number is the lowest
    of the failures' there. A number is ``None`` when its case (intact, or any failure) is not
    in the section, or, for A and C, when no direction lies in the bow sector."""
    dirs = section["directions_deg"]
    cases = section["cases"]
    bow = [i for i, d in enumerate(dirs) if in_bow_sector(d)]
    intact = cases["intact"]["dp_number"] if "intact" in cases else None
    fails = [cases[c]["dp_number"] for c in FAILURES if c in cases]
    worst = [min(f[i] for f in fails) for i in range(len(dirs))] if fails else None

    def lowest(numbers, where):
        return None if numbers is None or not where else int(min(numbers[i] for i in where))

    every = range(len(dirs))
    return {"A": lowest(intact, bow), "B": lowest(intact, every),
            "C": lowest(worst, bow), "D": lowest(worst, every)}


def dnv_label(numbers: dict, level: str | None = "L1") -> str:
    """``DP capability-L1(A,B,C,D)`` of :func:`dnv_numbers` (``-`` for a number not computed);
    ``level=None``: ``(A,B,C,D)`` alone."""
    values = "(" + ",".join("-" if numbers.get(k) is None else str(numbers[k]) for k in "ABCD") + ")"
    return values if level is None else f"DP capability-{level}{values}"


__all__ = ["BOW_SECTOR_DEG",
           "CASES", "DEFAULT_DIRECTIONS", "DEFAULT_STEP_DEG", "FAILURES", "PLOT_CONVENTIONS",
           "QUICK_DIRECTIONS",
           "QUICK_STEP_DEG", "CapabilityCurve", "check_directions", "curves_entry", "directions_from_step",
           "dnv_label", "dnv_numbers", "failed_jet", "in_bow_sector", "worst_failure"]
