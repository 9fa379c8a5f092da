"""The studies: many independent closed-loop runs, scheduled in parallel, persisted as they
finish, aggregated into the paper's studies (Sec. V).

* :mod:`~sim.study.spec`: :class:`RunSpec` (everything that decides one run, its content hash
  names the run's files) and :func:`execute` (one run -> a JSON-ready record; never raises for a
  failing controller);
* :mod:`~sim.study.store`: :class:`RunStore`, the finished runs on disk (atomic writes);
* :mod:`~sim.study.executors`: where runs execute (in this process, a process pool, or Dask),
  all through :mod:`concurrent.futures`;
* :mod:`~sim.study.schedule`: :class:`RunQueue`, each run once, longest first, saved as it
  finishes, Ctrl-C keeps what finished;
* :mod:`~sim.study.dmax`: :class:`DmaxSearch`, the Task B same-``d_max`` tuning;
* :mod:`~sim.study.plan`: :class:`CampaignConfig` and :func:`run_campaign`;
* :mod:`~sim.study.aggregate`: mean and std over seeds into ``metrics.json``'s studies;
* :mod:`~sim.study.presets`: the full and ``--quick`` campaign sizes.

The layers and their import arrows are described in ``docs/architecture.md``.
"""

from .aggregate import aggregate, aggregate_records, deterministic_view, mass_key, unavailable_entry
from .dmax import DmaxSearch
from .executors import DaskTimeouts, InProcessExecutor, Workers, make_workers
from .plan import (
    DEFAULT_ENVIRONMENT,
    DEFAULT_SENSOR,
    MASS_INCREASES,
    PAPER_CONTROLLERS,
    PAPER_DMAX_B,
    STUDIES,
    CampaignConfig,
    CampaignResult,
    Scenario,
    run_campaign,
)
from .presets import FULL, QUICK, Preset
from .schedule import RunQueue
from .spec import RUN_FORMAT, TIMING_KEYS, RunSpec, execute
from .store import RunStore

__all__ = ["DEFAULT_ENVIRONMENT", "DEFAULT_SENSOR", "FULL", "MASS_INCREASES",
           "PAPER_CONTROLLERS", "PAPER_DMAX_B", "QUICK", "RUN_FORMAT", "STUDIES", "TIMING_KEYS",
           "CampaignConfig", "CampaignResult", "DaskTimeouts", "DmaxSearch", "InProcessExecutor", "Preset",
           "RunQueue", "RunSpec", "RunStore", "Scenario", "Workers", "aggregate",
           "aggregate_records", "deterministic_view", "execute",
           "make_workers", "mass_key", "run_campaign", "unavailable_entry"]
