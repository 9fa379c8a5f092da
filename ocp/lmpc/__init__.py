"""The Laguerre MPC of Sec. IV-B (eqs. 75-100), the paper's reference MPC, and its OSQP variants.

* :mod:`~ocp.lmpc.laguerre` -- the Laguerre functions and their prediction matrices;
* :mod:`~ocp.lmpc.config` -- :class:`LaguerreMPCConfig`, the tunings and the augmented model;
* :mod:`~ocp.lmpc.design` -- :class:`LaguerreMPCDesign`: K_mpc of eq. (100), stability tables;
* :mod:`~ocp.lmpc.controller` -- :class:`LaguerreMPC` and :func:`make_lmpc`;
* :mod:`~ocp.lmpc.constrained` -- ``lmpc+qp`` and ``lmpc-constrained`` (OSQP).
"""

from .config import LaguerreMPCConfig
from .constrained import make_lmpc_constrained, make_lmpc_qp
from .controller import LaguerreMPC, make_lmpc
from .design import LaguerreMPCDesign

__all__ = ["LaguerreMPC", "LaguerreMPCConfig", "LaguerreMPCDesign", "make_lmpc",
           "make_lmpc_constrained", "make_lmpc_qp"]
