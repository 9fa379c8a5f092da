"""DP capability analysis: in what weather, from which direction, and after which
single jet failure can Vereniki hold station.

* :mod:`~sim.study.capability.relation`: the intensity scale (wind speed -> sea state,
  :class:`IntensityRelation`, :class:`SeaState`) from a relationship file;
* :mod:`~sim.study.capability.result`: the cases, the directions and their convention, and
  :class:`CapabilityCurve`, the shape both analyses produce (``capability.json``'s contract);
* :mod:`~sim.study.capability.config`: :class:`CapabilityConfig`, every setting;
* :mod:`~sim.study.capability.loads`: :class:`MeanLoads`, the mean environmental wrench from
  the model's wind and Morison loads (and what first-order waves add to the mean);
* :mod:`~sim.study.capability.static`: :class:`StaticCapability`, the limit per direction and
  case on the model's jet wrench (eq. 8);
* :mod:`~sim.study.capability.report`, :mod:`~sim.study.capability.figures`:
  ``capability.json`` (schema), ``capability.md``, the polar and utilisation plots;
* :mod:`~sim.study.capability.run`: :func:`run_capability` and :func:`static_capability`.
"""

from .config import (
    DEFAULT_DURATION_S,
    DEFAULT_FOOTPRINT_RADIUS_M,
    DEFAULT_HEADING_TOLERANCE_DEG,
    DEFAULT_SETTLING_TIME_S,
    DEFAULT_UTILISATION,
    CapabilityConfig,
)
from .loads import MeanLoads, wave_kinematics_std
from .relation import DEFAULT_CURRENT_M_S, DEFAULT_RELATION, RELATIONS, IntensityRelation, SeaState
from .result import (
    CASES,
    DEFAULT_DIRECTIONS,
    FAILURES,
    QUICK_DIRECTIONS,
    CapabilityCurve,
    check_directions,
    curves_entry,
    directions_from_step,
    dnv_label,
    dnv_numbers,
    failed_jet,
    in_bow_sector,
    worst_failure,
)
from .run import CapabilityResult, StaticResult, run_capability, static_capability
from .static import StaticCapability

__all__ = [
    "CASES", "DEFAULT_CURRENT_M_S", "DEFAULT_DIRECTIONS", "DEFAULT_DURATION_S",
    "DEFAULT_FOOTPRINT_RADIUS_M", "DEFAULT_HEADING_TOLERANCE_DEG", "DEFAULT_RELATION",
    "DEFAULT_SETTLING_TIME_S", "DEFAULT_UTILISATION", "FAILURES", "QUICK_DIRECTIONS",
    "CapabilityConfig", "CapabilityCurve", "IntensityRelation", "SeaState", "check_directions",
    "curves_entry", "CapabilityResult", "MeanLoads", "StaticCapability", "StaticResult",
    "run_capability", "static_capability", "wave_kinematics_std",
    "directions_from_step", "failed_jet", "worst_failure", "RELATIONS", "dnv_label", "dnv_numbers",
    "in_bow_sector",
]
