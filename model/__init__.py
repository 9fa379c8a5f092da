"""CasADi model of the floating platform Vereniki: parameters, platform, jets and power curve.

The single source of truth for the physics (Tsopelakos & Papadopoulos, TCST 2016, Sec. II).
Imports nothing else from this project.
"""

from .disturbance import ND, disturbance_w
from .jets import PowerCurve, jet_lag, wrap_angle, wrap_to_pi
from .params import VerenikiParams
from .platform import (
    COMMAND_NAMES,
    DISTURBANCE_NAMES,
    JETS,
    NU,
    NW,
    NX,
    STATE_NAMES,
    Platform,
    rotation,
)

__all__ = [
    "COMMAND_NAMES", "DISTURBANCE_NAMES", "JETS", "ND", "NU", "NW", "NX", "STATE_NAMES",
    "Platform", "PowerCurve", "VerenikiParams", "disturbance_w", "jet_lag", "rotation",
    "wrap_angle", "wrap_to_pi",
]
