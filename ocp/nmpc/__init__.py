"""The constrained NMPC: thrust and angle-rate bounds inside the optimisation, generated to C.

* :mod:`~ocp.nmpc.config` -- :class:`NMPCConfig`, its settings (value checks in
  :mod:`~ocp.nmpc.fields`);
* :mod:`~ocp.nmpc.target` -- the power-optimal steady-state target;
* :mod:`~ocp.nmpc.problem` -- :class:`NMPCProblem`, the OCP, its solvers and warm start;
* :mod:`~ocp.nmpc.multiple_shooting`, :mod:`~ocp.nmpc.stagewise` -- the transcription machinery
  (stage layout, bounds, status indicators, stage-wise derivatives), which the benchmark OCP
  shares;
* :mod:`~ocp.nmpc.rti` -- the real-time iteration on hpipm's structured QP;
* :mod:`~ocp.nmpc.observer` -- the disturbance EKF;
* :mod:`~ocp.nmpc.codegen` -- generated solvers, built or loaded through :mod:`codegen`;
* :mod:`~ocp.nmpc.controller` -- :class:`NMPC`, the controller;
* :mod:`~ocp.nmpc.factory` -- :func:`make_nmpc` (the registry's factory), :func:`build_nmpc`,
  :func:`unbuilt_nmpc`: the OCP, its generated solvers and the controller.
"""

from .config import NMPCConfig
from .controller import NMPC, STATE_RANGE
from .factory import build_nmpc, make_nmpc, unbuilt_nmpc
from .problem import NMPCProblem

__all__ = ["NMPC", "NMPCConfig", "NMPCProblem", "STATE_RANGE", "build_nmpc", "make_nmpc",
           "unbuilt_nmpc"]
