"""The studies: many independent closed-loop runs, scheduled in parallel, persisted as they
finish, aggregated into the studies' sections of ``metrics.json``.

* :mod:`~sim.study.engine` -- the campaign engine (run specs, store, executors, scheduling, the
  :class:`~sim.study.engine.Study` protocol and its registry, :class:`CampaignConfig`,
  :func:`run_campaign`), which knows no particular study;
* :mod:`~sim.study.paper` -- the paper's evaluation (Sec. V), a study;
* :mod:`~sim.study.parasitic` -- the parasitic-thrust study, a study;
* :mod:`~sim.study.capability` -- the DP capability analysis, a study (not run by default;
  ``vereniki capability`` runs it on its own with the same plan);
* :mod:`~sim.study.report`, :mod:`~sim.study.schema` -- ``metrics.json`` and ``report.md`` from a
  campaign's studies;
* :mod:`~sim.study.presets` -- the full and ``--quick`` sizes of ``vereniki reproduce``;
* :mod:`~sim.study.notebooks` -- the notebooks' back-ends.

Importing this package registers the paper's evaluation, the parasitic-thrust study and the
capability analysis, in that order (the order of their sections and report parts); a further
study registers itself with :func:`register_study` and needs no change here or in the engine.
The layers and their import arrows are described in ``docs/architecture.md``.
"""

from .capability.plugin import CapabilityStudy
from .engine import (
    DEFAULT_ENVIRONMENT,
    DEFAULT_SENSOR,
    RUN_FORMAT,
    TIMING_KEYS,
    CampaignConfig,
    CampaignResult,
    DaskTimeouts,
    InProcessExecutor,
    RunQueue,
    RunSpec,
    RunStore,
    Study,
    Workers,
    deterministic_view,
    execute,
    make_workers,
    register_study,
    run_campaign,
    section_names,
)
from .engine.study import default_sections
from .paper import (
    MASS_INCREASES,
    PAPER_CONTROLLERS,
    PAPER_DMAX_B,
    DmaxSearch,
    PaperStudy,
    Scenario,
    aggregate_records,
    mass_key,
    unavailable_entry,
)
from .parasitic import ParasiticStudy
from .presets import FULL, QUICK, SINGLE, Preset

# the composition root: the studies a campaign can select, in the order of their sections
register_study(PaperStudy())
register_study(ParasiticStudy())
register_study(CapabilityStudy())

#: The sections a campaign runs when it names none (``vereniki reproduce``'s).
STUDIES = default_sections()

__all__ = ["DEFAULT_ENVIRONMENT", "DEFAULT_SENSOR", "FULL", "MASS_INCREASES",
           "PAPER_CONTROLLERS", "PAPER_DMAX_B", "QUICK", "RUN_FORMAT", "SINGLE", "STUDIES",
           "TIMING_KEYS",
           "CampaignConfig", "CampaignResult", "CapabilityStudy", "DaskTimeouts", "DmaxSearch",
           "InProcessExecutor", "PaperStudy", "ParasiticStudy", "Preset", "RunQueue", "RunSpec",
           "RunStore", "Scenario", "Study", "Workers", "aggregate_records", "default_sections",
           "deterministic_view", "execute", "make_workers", "mass_key", "register_study",
           "run_campaign", "section_names", "unavailable_entry"]
