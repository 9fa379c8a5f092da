"""The paper's classical controllers: the model-based PID of eq. (77) and the backstepping
controller of Sec. IV-A, with the reference trajectories of Sec. V that the backstepping tracks.

* :mod:`~ocp.classical.mbpid` -- :class:`MBPID` and :func:`make_mbpid`;
* :mod:`~ocp.classical.reference` -- the quintic (Task A) and constant (Task B) references;
* :mod:`~ocp.classical.backstepping_law` -- the control law, its derivatives by AD;
* :mod:`~ocp.classical.backstepping` -- :class:`Backstepping` and :func:`make_backstepping`.
"""

from .backstepping import Backstepping, BacksteppingConfig, make_backstepping
from .mbpid import MBPID, MBPIDConfig, make_mbpid

__all__ = ["MBPID", "Backstepping", "BacksteppingConfig", "MBPIDConfig", "make_backstepping",
           "make_mbpid"]
