"""What a campaign runs and how: :class:`CampaignConfig`, its plan (the study cells of every
task and controller, over the seeds) and :func:`run_campaign`, which schedules the runs on an
executor, keeps each finished one on disk and returns the aggregated studies.

The Task B same-``d_max`` protocol plans a controller's cells only once its tuning search
(:class:`sim.study.dmax.DmaxSearch`) is done: a search asks for one run at a time, and the run's
record decides the next scale or the tuning of the cells. Runs are shared by content hash, so
the chosen search run is not run again, and mass increase 0 is the performance run itself.

Controllers are taken by name from :mod:`ocp.registry`; a name that is not registered is
recorded as unavailable, with the reason, instead of failing the campaign.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from model.validation import check_choice, check_finite, check_int, check_positive, check_range
from ocp.registry import allocates, available_controllers, controller_info, cost_hint, study_settings

from ..environment import DEFAULT_ENVIRONMENT, ENVIRONMENTS
from ..io import git_commit, jsonable
from ..sensors import DEFAULT_SENSOR, SENSORS
from ..simulate import MASS_FACTOR_RANGE
from ..tasks import PAPER_TASKS, T_FINAL_MAX, get_task
from .aggregate import aggregate, mass_key
from .dmax import DmaxSearch
from .executors import DaskTimeouts, Workers, make_workers
from .parasitic_study import ParasiticStudyConfig, collect, plan_pairs, request_pairs
from .schedule import RunQueue
from .spec import RunSpec, build_controller, make_models, pairs, thaw_pairs
from .store import RunStore

#: The paper's three controllers and the constrained NMPC: the rows every report has.
PAPER_CONTROLLERS = ("mbpid", "bs", "lmpc", "nmpc")
#: Plant mass increases of Tables VII-IX / XVII-XIX (fractions; +0 % is the nominal plant).
MASS_INCREASES = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)
#: The paper's d_max for Task B [m] (Sec. V-B).
PAPER_DMAX_B = 13.0
#: The studies; ``parasitic_study`` is the regime sweep of :mod:`sim.study.parasitic_study`.
STUDIES = ("performance", "parasitic", "robustness", "parasitic_study")
#: The campaign's default sea: the realistic one with its default settings.
DEFAULT_ENVIRONMENT_CONFIG: dict = {}


@dataclass(frozen=True)
class CampaignConfig:
    """What a campaign runs.

    Attributes
    ----------
    studies : tuple of str
        Subset of :data:`STUDIES` (``performance``, ``parasitic``, ``robustness``,
        ``parasitic_study``).
    tasks : tuple of str
        ``"A"`` and/or ``"B"``.
    controllers : tuple of str
        Rows of every table (default the paper's three and the NMPC); names not registered are
        recorded as unavailable.
    extra_controllers : tuple of str
        Further rows (e.g. the OSQP variants ``lmpc+qp``, ``lmpc-constrained``).
    seeds : int
        Disturbance seeds per scenario (>= 1): ``seed0, seed0 + 1, ...``.
    seed0 : int
        First seed (>= 0).
    t_final : float or None
        Duration of every run [s]; ``None`` is the tasks' 600 s.
    mass_increases : tuple of float
        Plant mass increases of the robustness study [-, fraction], each >= 0.
    match_dmax : float or None
        Task B protocol: tune every controller's ``aggressiveness`` so that d_max equals this
        [m] (> 0) on the first seed; ``None`` keeps the shipped tunings.
    match_tolerance : float
        Accepted |d_max - match_dmax| [m].
    match_max_evals : int
        Runs the search may spend per controller.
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
    parasitic_study : ParasiticStudyConfig
        The regimes, controllers and duration of the ``parasitic_study`` study.
    """

    studies: tuple = STUDIES
    tasks: tuple = ("A", "B")
    controllers: tuple = PAPER_CONTROLLERS
    extra_controllers: tuple = ()
    seeds: int = 1
    seed0: int = 0
    t_final: float | None = None
    mass_increases: tuple = MASS_INCREASES
    match_dmax: float | None = None
    match_tolerance: float = 0.25
    match_max_evals: int = 8
    environment: str | None = None
    environment_config: tuple = ()
    sensor: str | None = None
    sensor_config: tuple = ()
    settings: tuple = ()
    plant_dt: float = 0.05
    parasitic_study: ParasiticStudyConfig = ParasiticStudyConfig()

    def __post_init__(self) -> None:
        studies = tuple(check_choice("studies", s, STUDIES) for s in self.studies)
        if not studies:
            raise ValueError("studies=() is not allowed; choose at least one of "
                             f"{', '.join(STUDIES)}")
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
        check_int("seeds", self.seeds)
        check_int("seed0", self.seed0, low=0)
        if self.t_final is not None:
            check_range("t_final", self.t_final, 0.0, T_FINAL_MAX, " s", low_open=True)
        incs = tuple(check_mass_increase(m) for m in self.mass_increases)
        if "robustness" in studies and not incs:
            raise ValueError("mass_increases=() is not allowed for the robustness study")
        object.__setattr__(self, "mass_increases", tuple(dict.fromkeys(incs)))
        if self.match_dmax is not None:
            check_positive("match_dmax", self.match_dmax, " m")
            if "B" not in tasks:
                raise ValueError("match_dmax applies to Task B (the paper's protocol, Sec. V-B); "
                                 "Task A starts 28.3 m from its target")
        check_positive("match_tolerance", self.match_tolerance, " m")
        check_int("match_max_evals", self.match_max_evals)
        check_positive("plant_dt", self.plant_dt, " s")
        if not isinstance(self.parasitic_study, ParasiticStudyConfig):
            raise ValueError(f"parasitic_study={self.parasitic_study!r} is not allowed; a "
                             "ParasiticStudyConfig is")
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

    def resolved(self) -> CampaignConfig:
        """Copy with environment and sensor defaults filled in."""
        env, env_cfg = self.environment, self.environment_config
        if env is None:
            env, env_cfg = DEFAULT_ENVIRONMENT, env_cfg or pairs(DEFAULT_ENVIRONMENT_CONFIG)
        sensor = self.sensor if self.sensor is not None else DEFAULT_SENSOR
        return dataclasses.replace(self, environment=env, environment_config=env_cfg,
                                   sensor=sensor)

    def check_models(self) -> None:
        """Build the environment (per task) and the sensor once: their settings raise
        ``ValueError`` here rather than in every run."""
        cfg = self._resolved_once()
        todo = [(cfg.environment, cfg.environment_config, cfg.sensor, cfg.sensor_config, t)
                for t in cfg.tasks]
        todo += [(s.environment, s.environment_config, s.sensor, s.sensor_config, s.task)
                 for s in (p.on for p in self._study_pairs(cfg))]
        for env, env_cfg, sensor, sensor_cfg, t in dict.fromkeys(todo):
            make_models(env, env_cfg, sensor, sensor_cfg, get_task(t))

    def _resolved_once(self) -> CampaignConfig:
        return self if self.environment is not None and self.sensor is not None else self.resolved()

    def _study_pairs(self, cfg: CampaignConfig) -> list:
        """The parasitic study's run pairs (none when it is not one of the studies)."""
        return plan_pairs(self.parasitic_study, cfg) if "parasitic_study" in self.studies else []

    def check(self, fatal: tuple = ()) -> None:
        """Everything a campaign's first run could fail on, checked once, before it:
        :meth:`check_models`, then :meth:`check_controllers` (``fatal`` as there)."""
        self.check_models()
        self.check_controllers(fatal)

    def check_controllers(self, fatal: tuple = ()) -> None:
        """Build every registered row's controller once per task with its settings
        (:func:`sim.study.spec.build_controller`): an unknown key or an ill-typed value
        (``ValueError``/``TypeError``), or an exception of a type in ``fatal`` (the CLI passes
        the compile errors), stops the campaign here, before the first run. Any other failure
        is left to the runs, which record it (a campaign never stops for a failing
        controller)."""
        known = available_controllers()
        settings = dict(self.settings)
        todo = [(name, t, settings.get(name, ())) for name in self.row_names
                for t in (self.tasks if name in known else ())]
        todo += [(p.controller, p.on.task, p.on.settings)     # the study's, with its settings
                 for p in self._study_pairs(self._resolved_once())]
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
        """JSON-ready form (``metrics.json``'s ``campaign.config``)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["environment_config"] = thaw_pairs(self.environment_config)
        d["sensor_config"] = thaw_pairs(self.sensor_config)
        d["settings"] = {c: thaw_pairs(s) for c, s in self.settings}
        d["parasitic_study"] = self.parasitic_study.to_dict()
        d["seed_list"] = self.seed_list
        return jsonable(d)


@dataclass
class Scenario:
    """One cell of a study: (study, task, controller, variant) over the seeds."""

    study: str
    task: str
    controller: str
    variant: str
    specs: list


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
    searches : dict
        (task, controller) -> :class:`DmaxSearch`.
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
    searches: dict
    out_dir: Path
    wall_time_s: float
    n_executed: int
    n_reused: int
    backend: str
    store: RunStore


#: (controller, task, settings) already built by :meth:`CampaignConfig.check_controllers` in
#: this process (a build is deterministic: once is enough).
_CHECKED: set = set()

#: Largest plant mass increase [-]: a plant of 10 times the nominal mass (the upper end of
#: :data:`sim.simulate.MASS_FACTOR_RANGE`).
MASS_INCREASE_MAX = MASS_FACTOR_RANGE[1] - 1.0


def check_mass_increase(value) -> float:
    """A mass increase in [0, :data:`MASS_INCREASE_MAX`] with at most three decimals (steps of
    0.1 %): ``metrics.json`` keys the robustness cells by ``f"{increase:g}"``, which its schema
    requires to be a plain decimal, and two increases must never share a key.

    Raises
    ------
    ValueError
        Naming the value and what is allowed.
    """
    v = check_finite("mass increase", value)
    if (not 0.0 <= v <= MASS_INCREASE_MAX or abs(v * 1000 - round(v * 1000)) > 1e-9
            or float(mass_key(v)) != v):
        raise ValueError(f"mass increase={v:g} is not allowed; mass_increases takes fractions in "
                         f"[0, {MASS_INCREASE_MAX:g}] with at most three decimals (steps of "
                         "0.1 %), e.g. 0.3 for +30 %")
    return v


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


def scenarios(cfg: CampaignConfig, task: str, controller: str, base: RunSpec) -> list[Scenario]:
    """The study cells of one (task, controller), given its (possibly tuned) base spec."""
    seeds = cfg.seed_list
    out = []

    def per_seed(**kw) -> list[RunSpec]:
        return [base.replace(seed=s, **kw) for s in seeds]

    if "performance" in cfg.studies:
        out.append(Scenario("performance", task, controller, "", per_seed()))
    if "parasitic" in cfg.studies and allocates(controller):
        out.append(Scenario("parasitic", task, controller, "on", per_seed()))
        out.append(Scenario("parasitic", task, controller, "off", per_seed(parasitic=False)))
    if "robustness" in cfg.studies:
        for inc in cfg.mass_increases:
            out.append(Scenario("robustness", task, controller, mass_key(inc),
                                per_seed(mass_factor=1.0 + inc)))
    return out


class _Plan:
    """The study cells of a campaign, planned into a :class:`RunQueue`: directly, or once a
    Task B tuning search is done."""

    def __init__(self, cfg: CampaignConfig, queue: RunQueue):
        self.cfg, self.queue = cfg, queue
        self.scenarios: list[Scenario] = []
        self.searches: dict[tuple, DmaxSearch] = {}

    def base_spec(self, task: str, controller: str, extra: dict | None = None) -> RunSpec:
        """The spec of ``controller`` on ``task`` with the user's settings (and ``extra``)."""
        cfg = self.cfg
        s = thaw_pairs(dict(cfg.settings).get(controller, ()))
        s.update(extra or {})
        return RunSpec(task=task, controller=controller, settings=s, seed=cfg.seed0,
                       t_final=cfg.t_final, environment=cfg.environment,
                       environment_config=cfg.environment_config, sensor=cfg.sensor,
                       sensor_config=cfg.sensor_config, plant_dt=cfg.plant_dt)

    def add(self, task: str, controller: str) -> None:
        """Plan the cells of (task, controller): after a tuning search for Task B with
        ``match_dmax``, else with the shipped tuning."""
        if task == "B" and self.cfg.match_dmax is not None:
            cfg = self.cfg
            search = DmaxSearch(cfg.match_dmax, cfg.match_tolerance, cfg.match_max_evals)
            self.searches[(task, controller)] = search
            self._ask(task, controller, search)
        else:
            self._add_scenarios(task, controller, self.base_spec(task, controller))

    def _add_scenarios(self, task: str, controller: str, base: RunSpec) -> None:
        priority = 1.0 / cost_hint(controller)          # longest runs first (LPT)
        for sc in scenarios(self.cfg, task, controller, base):
            self.scenarios.append(sc)
            for spec in sc.specs:
                self.queue.request(spec, priority)

    def _ask(self, task: str, controller: str, search: DmaxSearch) -> None:
        scale = search.next_scale
        spec = self.base_spec(task, controller, {"aggressiveness": scale})
        self.queue.request(spec, 0.0,
                           lambda rec: self._searched(task, controller, search, scale, rec))

    def _searched(self, task: str, controller: str, search: DmaxSearch, scale: float,
                  rec: dict) -> None:
        search.update(scale, (rec.get("metrics") or {}).get("d_max_m"), rec.get("error"))
        if not search.done:
            self._ask(task, controller, search)
        elif search.best is None:   # no run worked (e.g. no ``aggressiveness`` setting)
            search.message += "; the shipped tuning is used instead"
            self._add_scenarios(task, controller, self.base_spec(task, controller))
        else:
            self._add_scenarios(task, controller,
                                self.base_spec(task, controller,
                                               {"aggressiveness": search.best[0]}))

    def expected_total(self) -> int:
        """Runs of the campaign as far as known: finished, queued, and an estimate of what the
        searches still in progress will ask for."""
        n = len(self.queue.records) + self.queue.n_queued
        for (task, c), s in self.searches.items():
            if not s.done:  # about 3 more search runs, then the studies' distinct runs
                keys = {sp.key for sc in scenarios(self.cfg, task, c, self.base_spec(task, c))
                        for sp in sc.specs}
                n += max(3 - len(s.evals), 1) + len(keys) - 1
        return n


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
        Ready workers (:func:`sim.study.executors.make_workers`); overrides ``jobs``/``dask``.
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
    plan = _Plan(cfg, queue)
    for task in cfg.tasks:
        for controller in rows:
            plan.add(task, controller)
    study_pairs = cfg._study_pairs(cfg)
    request_pairs(study_pairs, queue)
    queue.deliver()
    workers = workers if workers is not None else make_workers(jobs, dask, dask_timeouts)
    queue.run(workers, plan.expected_total, progress)
    here = git_commit()
    foreign = sum(1 for k in queue.specs
                  if k in queue.records and queue.records[k].get("source") != here)
    if resume and foreign:
        warnings.warn(f"{foreign} run(s) reused from {store.dir} were made by other sources "
                      f"than {here or 'this installation'}; use a fresh --out to rerun them",
                      stacklevel=2)
    metrics = aggregate(cfg, plan.scenarios, queue.records, unavailable, plan.searches, rows)
    if study_pairs:
        metrics["parasitic_study"] = collect(study_pairs, queue.records, cfg.parasitic_study)
    return CampaignResult(cfg, metrics, queue.records, queue.specs, unavailable, plan.searches,
                          out, time.perf_counter() - t_start, queue.executed, queue.reused,
                          workers.name, store)
