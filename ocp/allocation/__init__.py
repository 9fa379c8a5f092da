"""Control allocation: desired wrench -> jet thrusts and angles.

* :mod:`~ocp.allocation.pseudo_inverse` -- :class:`PseudoInverseAllocator`, eqs. (7)-(11) with
  the parasitic-thrust reduction;
* :mod:`~ocp.allocation.qp_allocation` -- :class:`QPAllocator`, the OSQP allocation of the
  linearised eq. (8) with thrust and angle-rate bounds.

An allocator has ``reset()`` and ``allocate(tau_des, measurement) -> (command, info)``;
:func:`make_allocator` builds one by name (:data:`ALLOCATIONS`).
"""

from __future__ import annotations

from model import Platform
from model.validation import check_choice

from ..interface import config_from_settings
from .pseudo_inverse import PseudoInverseAllocator, mod_2pi, parasitic_factor, resolve_jets
from .qp_allocation import QPAllocationConfig, QPAllocator

__all__ = ["ALLOCATIONS", "PseudoInverseAllocator", "QPAllocationConfig", "QPAllocator",
           "make_allocator", "mod_2pi", "parasitic_factor", "resolve_jets"]

ALLOCATIONS = ("pinv", "qp")


def make_allocator(kind: str, platform: Platform, parasitic: bool = True, dt: float | None = None,
                   **options):
    """Allocator by name: ``"pinv"`` or ``"qp"`` (:data:`ALLOCATIONS`).

    Parameters
    ----------
    kind : str
    platform : model.Platform
    parasitic : bool
        Parasitic-thrust reduction of eq. (11) for ``pinv`` (and for the ``qp`` fallback).
    dt : float, optional
        Control period [s]; required by ``qp`` (its angle bound is one period's reach).
    **options
        Fields of :class:`QPAllocationConfig` (``qp`` only).
    """
    check_choice("allocation", kind, ALLOCATIONS)
    if kind == "pinv":
        if options:
            raise ValueError(f"allocation option {sorted(options)[0]!r} is not known to pinv")
        return PseudoInverseAllocator(platform, parasitic=parasitic)
    if dt is None:
        raise ValueError("allocation='qp' needs the control period dt (pass dt=... to "
                         "make_allocator)")
    cfg = config_from_settings(QPAllocationConfig, options)
    return QPAllocator(platform, dt, parasitic=parasitic, config=cfg)
