"""The paper's evaluation (Sec. V): performance, parasitic-thrust reduction on/off and mass
robustness per task and controller, the Task B same-``d_max`` tuning, and the paper's
conclusions judged on the numbers.

* :mod:`~sim.study.paper.options` -- :class:`PaperOptions` (mass sweep, d_max protocol);
* :mod:`~sim.study.paper.dmax` -- :class:`DmaxSearch`, the Task B same-``d_max`` tuning;
* :mod:`~sim.study.paper.scenarios` -- the cells planned into the campaign's queue;
* :mod:`~sim.study.paper.aggregate` -- mean and std over the seeds into ``metrics.json``;
* :mod:`~sim.study.paper.claims`, :mod:`~sim.study.paper.claim_causes` -- the conclusions and
  the measured cause of each that does not hold;
* :mod:`~sim.study.paper.seeds` -- each conclusion judged seed by seed, with the mean over the
  seeds of the quantity it compares and its bootstrap interval;
* :mod:`~sim.study.paper.report`, :mod:`~sim.study.paper.figures` -- its tables, report section
  and figures;
* :mod:`~sim.study.paper.plugin` -- :class:`PaperStudy`, the study as the campaign engine runs
  it (registered by :mod:`sim.study`).
"""

from .aggregate import aggregate_records, unavailable_entry
from .dmax import DmaxSearch
from .options import (
    MASS_INCREASES,
    PAPER_CONTROLLERS,
    PAPER_DMAX_B,
    SECTIONS,
    PaperOptions,
    check_mass_increase,
    mass_key,
)
from .plugin import PaperStudy
from .scenarios import Scenario

__all__ = ["MASS_INCREASES", "PAPER_CONTROLLERS", "PAPER_DMAX_B", "SECTIONS", "DmaxSearch",
           "PaperOptions", "PaperStudy", "Scenario", "aggregate_records", "check_mass_increase",
           "mass_key", "unavailable_entry"]
