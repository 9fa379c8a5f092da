"""The campaign engine: :class:`CampaignConfig` (what a campaign runs) and :func:`run_campaign`,
which lets every selected study plan its runs into one :class:`~sim.study.engine.schedule.RunQueue`,
runs them on an executor, keeps each finished one on disk and returns what the studies collect.

The engine knows no particular study (:mod:`sim.study.engine.study`): ``studies`` selects
sections of the registered studies, and their options are keyword arguments of
:class:`CampaignConfig` through one documented flattening (see its docstring). Controllers are
taken by name from :mod:`ocp.registry`; a name that is not registered is recorded as
unavailable, with the reason, instead of failing the campaign.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from model.validation import check_choice, check_int, check_positive, check_range, group_settings
from ocp.registry import available_controllers, controller_info, study_settings

from ...environment import DEFAULT_ENVIRONMENT, ENVIRONMENTS
from ...io import git_commit, jsonable
from ...limits import MAX_SEEDS
from ...sensors import DEFAULT_SENSOR, SENSORS
from ...tasks import PAPER_TASKS, T_FINAL_MAX, get_task
from .executors import DaskTimeouts, Workers, make_workers
from .schedule import RunQueue
from .spec import TIMING_KEYS, build_controller, make_models, pairs, thaw_pairs
from .store import RunStore
from .study import default_sections, registered_studies, section_names, selected_studies

#: The rows of a campaign by default: the paper's three controllers and the constrained NMPC.
DEFAULT_CONTROLLERS = ("mbpid", "bs", "lmpc", "nmpc")
#: The campaign's default sea: the realistic one with its default settings.
DEFAULT_ENVIRONMENT_CONFIG: dict = {}



@dataclass(frozen=True, init=False)
class CampaignConfig:
    """What a campaign runs.

    Attributes
    ----------
    studies : tuple of str
        Sections of the registered studies (:func:`sim.study.engine.study.section_names`;
        default :func:`~sim.study.engine.study.default_sections`).
    tasks : tuple of str
        ``"A"`` and/or ``"B"``.
    controllers : tuple of str
        Rows of every table (default :data:`DEFAULT_CONTROLLERS`); names not registered are
        recorded as unavailable.
    extra_controllers : tuple of str
        Further rows (e.g. the OSQP variants ``lmpc+qp``, ``lmpc-constrained``).
    seeds : int
        Disturbance seeds per scenario, in [1, :data:`sim.limits.MAX_SEEDS`]:
        ``seed0, seed0 + 1, ...``.
    seed0 : int
        First seed (>= 0).
    t_final : float or None
        Duration of every run [s]; ``None`` is the tasks' 600 s.
    environment : str or None
        Environment kind (``None``: :data:`DEFAULT_ENVIRONMENT`).
    environment_config : tuple of pairs
        Environment settings.
    sensor : str or None
        Sensor kind (``None``: :data:`DEFAULT_SENSOR`).
    sensor_config : tuple of pairs
        Sensor settings.
    settings : tuple of (controller, pairs)
        Per-controller overrides of config fields, on every run of that controller, over the
        registry's study settings (:func:`ocp.registry.study_settings`: the NMPC runs in its
        real-time mode unless ``mode`` is given).
    plant_dt : float
        Plant RK4 step [s].
    options : tuple of (study name, options)
        Every registered study's options object (its ``options`` dataclass).

    The flattening of the studies' options: every field of a registered study's options
    dataclass is a keyword of this constructor and an attribute of the config (e.g. the paper
    evaluation's ``mass_increases``, ``match_dmax``; the parasitic study's ``parasitic_study``),
    routed to that study's options object; a study not given any keeps its defaults. Two
    studies may not share a field name.
    """

    studies: tuple
    tasks: tuple
    controllers: tuple
    extra_controllers: tuple
    seeds: int
    seed0: int
    t_final: float | None
    environment: str | None
    environment_config: tuple
    sensor: str | None
    sensor_config: tuple
    settings: tuple
    plant_dt: float
    options: tuple

    def __init__(self, studies=None, tasks=("A", "B"), controllers=DEFAULT_CONTROLLERS,
                 extra_controllers=(), seeds=1, seed0=0, t_final=None, environment=None,
                 environment_config=(), sensor=None, sensor_config=(), settings=(),
                 plant_dt=0.05, options=(), **study_options):
        given = dict(options)
        by_study = group_settings("CampaignConfig", study_options, _option_fields())
        opts = []
        for study in registered_studies():
            if study.options is None:
                continue
            base = given.get(study.name)
            base = base if base is not None else study.options()
            if by_study.get(study.name):
                base = dataclasses.replace(base, **by_study[study.name])
            opts.append((study.name, base))
        values = dict(studies=default_sections() if studies is None else studies, tasks=tasks,
                      controllers=controllers, extra_controllers=extra_controllers, seeds=seeds,
                      seed0=seed0, t_final=t_final, environment=environment,
                      environment_config=environment_config, sensor=sensor,
                      sensor_config=sensor_config, settings=settings, plant_dt=plant_dt,
                      options=tuple(opts))
        for k, v in values.items():
            object.__setattr__(self, k, v)
        self.__post_init__()

    def __getattr__(self, name):
        # a study option as an attribute (the flattening of the class docstring)
        study = None if name.startswith("_") else _option_fields().get(name)
        if study is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(dict(object.__getattribute__(self, "options"))[study], name)

    def __post_init__(self) -> None:
        allowed = section_names()
        studies = tuple(check_choice("studies", s, allowed) for s in self.studies)
        if not studies:
            raise ValueError("studies=() is not allowed; choose at least one of "
                             f"{', '.join(allowed)}")
        object.__setattr__(self, "studies", studies)
        tasks = tuple(dict.fromkeys(check_choice("task", t, PAPER_TASKS)
                                    for t in self.tasks))
        if not tasks:
            raise ValueError("tasks=() is not allowed; choose A and/or B")
        object.__setattr__(self, "tasks", tasks)
        object.__setattr__(self, "controllers", tuple(self.controllers))
        object.__setattr__(self, "extra_controllers", tuple(self.extra_controllers))
        if not self.row_names:
            raise ValueError("controllers=() is not allowed; name at least one controller")
        check_int("seeds", self.seeds, 1, MAX_SEEDS)
        check_int("seed0", self.seed0, low=0)
        if self.t_final is not None:
            check_range("t_final", self.t_final, 0.0, T_FINAL_MAX, " s", low_open=True)
        check_positive("plant_dt", self.plant_dt, " s")
        for study in registered_studies():
            study.check(self)
        if self.environment is not None:
            check_choice("environment", self.environment, ENVIRONMENTS)
        if self.sensor is not None:
            check_choice("sensor", self.sensor, SENSORS)
        object.__setattr__(self, "environment_config", pairs(self.environment_config))
        object.__setattr__(self, "sensor_config", pairs(self.sensor_config))
        object.__setattr__(self, "settings", tuple(sorted(
            (str(c), pairs(s)) for c, s in (self.settings.items() if isinstance(self.settings, dict)
                                             else self.settings))))
        strays = sorted({c for c, _ in self.settings} - set(self.row_names))
        if strays:
            raise ValueError(f"settings for controller {strays[0]!r} are not allowed: it is not a "
                             f"controller of this campaign ({', '.join(self.row_names)})")
        # the registry's study settings (the NMPC's real-time mode) under the user's
        given = {c: thaw_pairs(s) for c, s in self.settings}
        merged = {c: study_settings(c, given.get(c)) for c in self.row_names}
        object.__setattr__(self, "settings", tuple(sorted(
            (c, pairs(s)) for c, s in merged.items() if s)))

    @property
    def row_names(self) -> tuple:
        """Every table row: ``controllers`` then ``extra_controllers``, without repeats."""
        return tuple(dict.fromkeys(self.controllers + self.extra_controllers))

    @property
    def seed_list(self) -> list[int]:
        """The seeds of every scenario."""
        return [self.seed0 + i for i in range(self.seeds)]

    def options_of(self, study: str):
        """The options object of the registered study ``study`` (``None`` if it has none)."""
        return dict(self.options).get(study)

    def resolved(self) -> CampaignConfig:
        """Copy with environment and sensor defaults filled in."""
        env, env_cfg = self.environment, self.environment_config
        if env is None:
            env, env_cfg = DEFAULT_ENVIRONMENT, env_cfg or pairs(DEFAULT_ENVIRONMENT_CONFIG)
        sensor = self.sensor if self.sensor is not None else DEFAULT_SENSOR
        return dataclasses.replace(self, environment=env, environment_config=env_cfg,
                                   sensor=sensor)

    def extra_specs(self) -> list:
        """The run specs that the selected studies plan beyond the campaign's rows."""
        cfg = self._resolved_once()
        return [s for study in selected_studies(self.studies) for s in study.extra_specs(cfg)]

    def check_models(self) -> None:
        """Build the environment (per task) and the sensor once: their settings raise
        ``ValueError`` here rather than in every run."""
        cfg = self._resolved_once()
        todo = [(cfg.environment, cfg.environment_config, cfg.sensor, cfg.sensor_config, t)
                for t in cfg.tasks]
        todo += [(s.environment, s.environment_config, s.sensor, s.sensor_config, s.task)
                 for s in self.extra_specs()]
        for env, env_cfg, sensor, sensor_cfg, t in dict.fromkeys(todo):
            make_models(env, env_cfg, sensor, sensor_cfg, get_task(t))

    def _resolved_once(self) -> CampaignConfig:
        return self if self.environment is not None and self.sensor is not None else self.resolved()

    def check(self, fatal: tuple = ()) -> None:
        """Everything a campaign's first run could fail on, checked once, before it:
        :meth:`check_models`, then :meth:`check_controllers` (``fatal`` as there)."""
        self.check_models()
        self.check_controllers(fatal)

    def check_controllers(self, fatal: tuple = ()) -> None:
        """Build every registered row's controller once per task with its settings
        (:func:`sim.study.engine.spec.build_controller`): an unknown key or an ill-typed value
        (``ValueError``/``TypeError``), or an exception of a type in ``fatal`` (the CLI passes
        the compile errors), stops the campaign here, before the first run. Any other failure
        is left to the runs, which record it (a campaign never stops for a failing
        controller)."""
        known = available_controllers()
        settings = dict(self.settings)
        todo = [(name, t, settings.get(name, ())) for name in self.row_names
                for t in (self.tasks if name in known else ())]
        todo += [(s.controller, s.task, s.settings)          # the studies', with their settings
                 for s in self.extra_specs()]
        for name, t, these in dict.fromkeys(todo):
            key = (name, controller_info(name).factory, t, these)
            if key in _CHECKED:           # the CLI checks before it starts the workers
                continue
            try:
                build_controller(name, get_task(t), thaw_pairs(these))
            except (ValueError, TypeError, *fatal):
                raise
            except Exception:  # noqa: BLE001 - recorded by each run instead
                continue
            _CHECKED.add(key)

    def to_dict(self) -> dict:
        """JSON-ready form (``metrics.json``'s ``campaign.config``): the campaign's fields and
        every study option, flattened."""
        d = {k: getattr(self, k) for k in _GENERIC}
        d["environment_config"] = thaw_pairs(self.environment_config)
        d["sensor_config"] = thaw_pairs(self.sensor_config)
        d["settings"] = {c: thaw_pairs(s) for c, s in self.settings}
        for _, opts in self.options:
            for f in dataclasses.fields(opts):
                v = getattr(opts, f.name)
                d[f.name] = (v.to_dict() if callable(getattr(v, "to_dict", None)) else
                             dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v)
        d["seed_list"] = self.seed_list
        return jsonable(d)


#: The campaign's own fields (every field but the studies' options).
_GENERIC = tuple(f.name for f in dataclasses.fields(CampaignConfig) if f.name != "options")


def _option_fields() -> dict:
    """Option field -> the registered study it belongs to."""
    out: dict = {}
    for study in registered_studies():
        for f in dataclasses.fields(study.options) if study.options is not None else ():
            if f.name in out or f.name in _GENERIC:
                raise ValueError(f"option {f.name!r} of study {study.name!r} is already a "
                                 "campaign field or another study's option")
            out[f.name] = study.name
    return out


@dataclass
class CampaignResult:
    """What :func:`run_campaign` returns.

    Attributes
    ----------
    config : CampaignConfig
        The resolved configuration.
    metrics : dict
        The ``metrics.json`` content without its conclusions and ``campaign`` header details
        (the report's ``finalize_metrics`` adds them).
    records : dict
        Run key -> record.
    specs : dict
        Run key -> :class:`RunSpec`.
    unavailable : dict
        Controller -> reason.
    plans : dict
        Study name -> what its :meth:`~sim.study.engine.study.Study.plan` returned.
    out_dir : Path
    wall_time_s : float
    n_executed, n_reused : int
        Runs executed now, and found finished on disk (``resume``).
    backend : str
        Name of the executor (``"inline"``, ``"processes"``, ``"dask"``).
    store : RunStore
    """

    config: CampaignConfig
    metrics: dict
    records: dict
    specs: dict
    unavailable: dict
    plans: dict
    out_dir: Path
    wall_time_s: float
    n_executed: int
    n_reused: int
    backend: str
    store: RunStore


#: (controller, task, settings) already built by :meth:`CampaignConfig.check_controllers` in
#: this process (a build is deterministic: once is enough).
_CHECKED: set = set()


def controller_rows(cfg: CampaignConfig) -> tuple[list[str], dict[str, str]]:
    """The registered controllers of ``cfg``'s rows, and the reason of every other one."""
    known = available_controllers()
    ok, unavailable = [], {}
    for name in cfg.row_names:
        if name in known:
            ok.append(name)
        else:
            unavailable[name] = (f"controller {name!r} is not registered in ocp.registry on this "
                                 f"installation (known: {', '.join(sorted(known))})")
    return ok, unavailable


def run_campaign(config: CampaignConfig, out_dir: str | Path, *, jobs: int | None = None,
                 dask=None, resume: bool = False, retry_failed: bool = False,
                 progress: bool = True, workers: Workers | None = None,
                 dask_timeouts: DaskTimeouts | None = None) -> CampaignResult:
    """Plan and run ``config``; every finished run is on disk under ``out_dir/runs``.

    Parameters
    ----------
    config : CampaignConfig
    out_dir : str or Path
    jobs : int, optional
        Worker processes (default every core; 1 runs in this process).
    dask : str or distributed.Client, optional
        Scheduler address of a Dask cluster (overrides ``jobs``).
    resume : bool
        Reuse finished runs found on disk (failed ones too, unless ``retry_failed``).
    retry_failed : bool
        With ``resume``, run again the runs recorded as failed.
    progress : bool
        Progress bar on stderr (only where stderr is a terminal).
    workers : Workers, optional
        Ready workers (:func:`sim.study.engine.executors.make_workers`); overrides ``jobs``/``dask``.
    dask_timeouts : DaskTimeouts, optional
        Time to reach the scheduler and to wait for a worker (default 10 s and 30 s).

    Notes
    -----
    On ``KeyboardInterrupt`` the runs already finished are saved, the workers are ended and the
    exception propagates.
    """
    t_start = time.perf_counter()
    cfg = config.resolved()
    cfg.check()                           # bad settings, compile errors: before any run
    out = Path(out_dir)
    store = RunStore(out)
    rows, unavailable = controller_rows(cfg)
    for why in unavailable.values():
        warnings.warn(f"{why}: recorded as unavailable", stacklevel=2)
    queue = RunQueue(store, resume=resume, retry_failed=retry_failed)
    studies = selected_studies(cfg.studies)
    plans = {s.name: s.plan(cfg, queue, rows) for s in studies}
    queue.deliver()
    workers = workers if workers is not None else make_workers(jobs, dask, dask_timeouts)

    def expected_total() -> int:
        return (len(queue.records) + queue.n_queued
                + sum(s.expected(plans[s.name]) for s in studies))

    queue.run(workers, expected_total, progress)
    here = git_commit()
    foreign = sum(1 for k in queue.specs
                  if k in queue.records and queue.records[k].get("source") != here)
    if resume and foreign:
        warnings.warn(f"{foreign} run(s) reused from {store.dir} were made by other sources "
                      f"than {here or 'this installation'}; use a fresh --out to rerun them",
                      stacklevel=2)
    metrics: dict = {}
    for s in studies:
        metrics.update(s.collect(cfg, plans[s.name], queue.records, rows, unavailable))
    return CampaignResult(cfg, metrics, queue.records, queue.specs, unavailable, plans, out,
                          time.perf_counter() - t_start, queue.executed, queue.reused,
                          workers.name, store)


def deterministic_view(obj):
    """``obj`` (e.g. ``metrics.json`` content) without compute-time metrics, the campaign
    header and run bookkeeping: what must not depend on ``jobs``, the backend or resuming."""
    if isinstance(obj, dict):
        return {k: deterministic_view(v) for k, v in obj.items()
                if k not in TIMING_KEYS and k not in ("campaign", "std_timing")}
    if isinstance(obj, list):
        return [deterministic_view(v) for v in obj]
    return obj


__all__ = ["DEFAULT_CONTROLLERS", "DEFAULT_ENVIRONMENT", "DEFAULT_SENSOR", "CampaignConfig",
           "CampaignResult", "controller_rows", "deterministic_view", "run_campaign"]
