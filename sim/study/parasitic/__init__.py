"""The parasitic-thrust study: in which regimes does the reduction of eq. (11) save energy, and
what does it cost?

* :mod:`~sim.study.parasitic.study` -- the regimes, :class:`ParasiticStudyConfig`, the on/off run
  pairs and their analysis on records alone;
* :mod:`~sim.study.parasitic.report` -- its tables, scatter plot and report section;
* :mod:`~sim.study.parasitic.plugin` -- :class:`ParasiticStudy`, the study as the campaign engine
  runs it (registered by :mod:`sim.study`).
"""

from .plugin import ParasiticOptions, ParasiticStudy
from .study import QUICK_STUDY, REGIMES, ParasiticStudyConfig

__all__ = ["QUICK_STUDY", "REGIMES", "ParasiticOptions", "ParasiticStudy",
           "ParasiticStudyConfig"]
