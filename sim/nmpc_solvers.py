"""Moved to :mod:`sim.study.nmpc_solvers` (and :mod:`sim.study.nmpc_bench`).

Kept only so that the notebooks and :mod:`sim.notebook_plots` that still import
``sim.nmpc_solvers`` keep working until they are repointed; new code imports the study module.
"""

from sim.study.nmpc_solvers import *  # noqa: F403
from sim.study.nmpc_solvers import __all__  # noqa: F401
