"""Controllers by name.

A factory has the signature ``factory(platform, problem, **settings) -> Controller`` where
``platform`` is the controller's (nominal) :class:`model.Platform`, ``problem`` an
:class:`ocp.interface.ControlProblem` and ``settings`` overrides of the controller's ``*Config``
fields. Built-in controllers are imported lazily so that asking for one does not build the others.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

# name -> ("module:factory", one-line description)
_BUILTIN: dict[str, tuple[str, str]] = {
    "mbpid": ("ocp.mbpid:make_mbpid", "model-based PID of eq. (77) with pseudo-inverse allocation"),
    "lmpc": ("ocp.laguerre_mpc:make_lmpc", "Laguerre MPC of Sec. IV-B (eqs. 75-100) with pinv allocation"),
    "lmpc+qp": ("ocp.laguerre_mpc_constrained:make_lmpc_qp", "Laguerre MPC with the OSQP thrust allocation"),
    "lmpc-constrained": ("ocp.laguerre_mpc_constrained:make_lmpc_constrained",
                         "Laguerre MPC with eta from an OSQP QP: jets' capacity and wrench-rate constraints"),
    "bs": ("ocp.backstepping:make_backstepping", "backstepping of Sec. IV-A, AD derivatives, allocation"),
    "nmpc": ("ocp.nmpc:make_nmpc", "constrained NMPC: jet bounds in the OCP, power-optimal, EKF offset-free"),
}
_REGISTERED: dict[str, tuple[Callable, str]] = {}


def register_controller(name: str, factory: Callable, description: str = "") -> None:
    """Add (or replace) a controller factory under ``name``."""
    if not name or not isinstance(name, str):
        raise ValueError(f"name={name!r} is not a valid controller name; use a non-empty string")
    _REGISTERED[name] = (factory, description)


def available_controllers() -> dict[str, str]:
    """Names of every known controller and their descriptions."""
    out = {k: d for k, (_, d) in _BUILTIN.items()}
    out.update({k: d for k, (_, d) in _REGISTERED.items()})
    return out


def get_factory(name: str) -> Callable:
    """The factory registered under ``name``; ``ValueError`` naming the known ones otherwise."""
    if name in _REGISTERED:
        return _REGISTERED[name][0]
    if name in _BUILTIN:
        mod, attr = _BUILTIN[name][0].split(":")
        return getattr(importlib.import_module(mod), attr)
    raise ValueError(f"controller={name!r} is not known; choose one of "
                     f"{', '.join(sorted(available_controllers()))}")


def make_controller(name: str, platform, problem, **settings):
    """Build the controller ``name`` for ``problem`` on ``platform`` with ``settings``."""
    return get_factory(name)(platform, problem, **settings)
