"""Controllers and optimal control problems for Vereniki.

Allocation (pseudo-inverse with parasitic-thrust reduction, or the OSQP QP), the model-based
wrench of eq. (77), the MB-PID, backstepping, the Laguerre MPC (unconstrained and constrained)
and the constrained NMPC, every one behind the interface of :mod:`ocp.interface` (measurement,
problem, status vocabulary, the one settings -> config conversion with its ``aggressiveness``)
and picked by name from :mod:`ocp.registry`. Imports ``model`` (and ``codegen`` through the
NMPC factory), never ``sim``.
"""

from .interface import (
    STATUSES,
    Controller,
    ControlProblem,
    Measurement,
    Status,
    config_from_settings,
    is_failure,
    parse_setting_value,
)
from .registry import available_controllers, make_controller, register_controller

__all__ = ["STATUSES", "ControlProblem", "Controller", "Measurement", "Status",
           "available_controllers", "config_from_settings", "is_failure", "make_controller",
           "parse_setting_value", "register_controller"]
