"""Controllers and optimal control problems for Vereniki.

Allocation (pseudo-inverse with parasitic-thrust reduction), the model-based wrench of eq. (77),
the MB-PID, and (in later modules) backstepping, the Laguerre MPC and the constrained NMPC —
every one behind the interface of :mod:`ocp.interface` and picked by name from
:mod:`ocp.registry`. Imports ``model`` (and ``codegen``), never ``sim``.
"""

from .interface import Controller, ControlProblem, Measurement
from .registry import available_controllers, make_controller, register_controller

__all__ = ["ControlProblem", "Controller", "Measurement", "available_controllers",
           "make_controller", "register_controller"]
