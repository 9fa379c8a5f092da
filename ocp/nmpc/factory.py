"""Building an NMPC: its OCP, the generated solvers' C built or loaded, the controller.

:func:`make_nmpc` is the registry's factory (settings by name), :func:`build_nmpc` the same from
an :class:`~ocp.nmpc.config.NMPCConfig`, :func:`unbuilt_nmpc` the controller whose solvers are
not built, for a cache check or a build with other options. The controller itself
(:class:`~ocp.nmpc.controller.NMPC`) never compiles.
"""

from __future__ import annotations

from model import Platform, PowerCurve

from ..interface import ControlProblem, config_from_settings
from . import codegen as nmpc_codegen
from .config import NMPCConfig
from .controller import NMPC
from .problem import NMPCProblem


def make_nmpc(platform: Platform, problem: ControlProblem, **settings) -> NMPC:
    """Registry factory: :class:`NMPCConfig` with ``settings`` overriding its fields.

    ``aggressiveness`` scales its bandwidth (:meth:`NMPCConfig.scaled`); ``parasitic`` is
    accepted and ignored (the NMPC has no allocation step: its power term replaces the
    parasitic-thrust reduction of eq. (11)); ``power_curve`` (a path or a
    :class:`model.PowerCurve`) sets the curve of the energy term.

    This is where the generated solvers come from: with ``config.codegen`` (default on, off
    with ``VERENIKI_NMPC_CODEGEN=0``) it builds the OCP, builds or loads its solvers' C through
    :func:`ocp.nmpc.codegen.generate` (one stderr line before a compile; without a C compiler
    one warning and ``codegen=False``) and hands the loaded Functions to :class:`NMPC`.
    """
    settings = dict(settings)
    settings.pop("parasitic", None)
    pc = settings.pop("power_curve", None)
    if pc is not None and not isinstance(pc, PowerCurve):
        pc = PowerCurve(pc)
    return build_nmpc(platform, problem, config_from_settings(NMPCConfig, settings), pc)


def unbuilt_nmpc(platform: Platform, problem: ControlProblem, **settings) -> NMPC:
    """The NMPC of ``settings`` with ``codegen=True`` and no solver built or loaded: the
    Functions a generated controller loads (:meth:`NMPC.solver_specs`; in memory the real-time
    QP is another plugin), for a cache check or a build with other options. The NMPC never
    compiles by itself; :func:`build_nmpc` does."""
    return NMPC(platform, problem, config_from_settings(NMPCConfig, {**settings, "codegen": True}))


def build_nmpc(platform: Platform, problem: ControlProblem, config: NMPCConfig,
               power_curve: PowerCurve | None = None) -> NMPC:
    """The NMPC of ``config``, with its generated solvers when ``config.codegen`` (see
    :func:`make_nmpc`)."""
    ocp = NMPCProblem(platform, config, power_curve)
    gen = nmpc_codegen.generate(ocp)
    return NMPC(platform, problem, gen.config, ocp=ocp, functions=gen.functions,
                codegen_status=gen.status, codegen_builds=gen.builds)
