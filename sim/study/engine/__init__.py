"""The campaign engine, which knows no particular study.

* :mod:`~sim.study.engine.spec` -- :class:`RunSpec` (everything that decides one run; its content
  hash names the run's files) and :func:`execute` (one run -> a JSON-ready record; never raises
  for a failing controller);
* :mod:`~sim.study.engine.store` -- :class:`RunStore`, the finished runs on disk (atomic writes);
* :mod:`~sim.study.engine.executors` -- where runs execute (in this process, a process pool, or
  Dask), all through :mod:`concurrent.futures`;
* :mod:`~sim.study.engine.schedule` -- :class:`RunQueue`, each run once, longest first, saved as
  it finishes, Ctrl-C keeps what finished;
* :mod:`~sim.study.engine.study` -- the :class:`Study` protocol and the registry of studies;
* :mod:`~sim.study.engine.campaign` -- :class:`CampaignConfig` and :func:`run_campaign`.
"""

from .campaign import (
    DEFAULT_CONTROLLERS,
    DEFAULT_ENVIRONMENT,
    DEFAULT_SENSOR,
    CampaignConfig,
    CampaignResult,
    controller_rows,
    deterministic_view,
    run_campaign,
)
from .executors import DaskTimeouts, InProcessExecutor, Workers, make_workers
from .schedule import RunQueue
from .spec import RUN_FORMAT, TIMING_KEYS, RunSpec, execute
from .store import RunStore
from .study import Study, register_study, registered_studies, section_names, unregister_study

__all__ = ["DEFAULT_CONTROLLERS", "DEFAULT_ENVIRONMENT", "DEFAULT_SENSOR", "RUN_FORMAT",
           "TIMING_KEYS", "CampaignConfig", "CampaignResult", "DaskTimeouts",
           "InProcessExecutor", "RunQueue", "RunSpec", "RunStore", "Study", "Workers",
           "controller_rows", "deterministic_view", "execute", "make_workers", "register_study",
           "registered_studies", "run_campaign", "section_names", "unregister_study"]
