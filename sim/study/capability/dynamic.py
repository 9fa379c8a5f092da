"""The dynamic (DNV-ST-0111 Level 3 style) capability: time-domain runs with a controller in the
loop, in the seeded realistic sea, per case and direction, searching the limiting intensity.

One run is a :class:`~sim.study.engine.spec.RunSpec` of Task B (station keeping at the origin, heading
0; the controllers' station-keeping tunings) in :class:`sim.sea.SeaConfig`'s sea at one point of
the intensity scale (:meth:`~sim.study.capability.relation.IntensityRelation.at`): the mean wind
with its gusts, the relation's ``H_s`` and ``T_p`` and the constant current (no Gauss-Markov
wander, as in the static analysis), all towards one direction relative to the heading (the
convention of :mod:`~sim.study.capability.result`). A failure case adds ``failed_jet``
(:mod:`sim.faults`): the jet held at ``J_min`` on the plant side, the controller told (the NMPC
through its bounds, an allocation-based controller through the QP allocation); a controller
that cannot be told is reported in ``unavailable``, not run. With
``CapabilityConfig.failure_mode="transient"`` the jet fails at the settling time instead of
from the start, and the controller is told after the detection delay
(:func:`sim.faults.failure_run`): the judged window is then the failure's transient.

Each (case, direction) has a :class:`~.dynamic_search.LimitSearch`. With
``CapabilityConfig.search_start="neighbour"`` (default) a case's directions are searched in
turn, each starting from the one before it (its limit times the ratio of the two static
limits: the dynamic allowance changes slowly with the direction), the first from its static
limit; the cases and controllers run side by side. With ``"static"`` every search starts from
its static limit at once. Every search asks for its next run as soon as its last one is
finished, all of them through one :class:`~sim.study.engine.schedule.RunQueue` (parallel,
resumable, content-hashed, Dask-capable, with a progress bar), so both cores stay busy (four
cases of one controller keep four runs in flight; ``"static"`` as many as the workers take).
A run passes when the platform stays inside the footprint after the settling time
(:mod:`.footprint`); a probe runs ``config.seeds`` seas and holds when at least
``config.seed_pass_fraction`` of them pass (:mod:`.seeds`).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model import JETS
from model.validation import check_int, check_range
from ocp.registry import cost_hint, study_settings
from ocp.registry import label as controller_label

from ...faults import FailureUnsupported, failure_run
from ...metrics import WEAR_TOTALS
from ...progress import format_duration
from ...sea import CURRENT_MAX_LIMIT, WIND_MAX_LIMIT
from ...sensors import DEFAULT_SENSOR
from ...tasks import get_task
from ...transient import TRANSIENT_KEYS
from ..engine.executors import DaskTimeouts, Workers, make_workers
from ..engine.schedule import RunQueue
from ..engine.spec import RunSpec, build_controller
from ..engine.store import RunStore
from .config import CapabilityConfig
from .dynamic_search import LimitSearch
from .figures_dynamic import write_figures
from .footprint import Footprint, excursions, judge
from .relation import IntensityRelation, SeaState
from .result import CASES, CapabilityCurve, curves_entry, failed_jet
from .seeds import PERCENTILE_KEYS, combine, probe_seeds

#: The task of every capability run: station keeping (Task B's start and target, its tunings).
TASK = "B"
#: About how many probes a search started from its neighbour's limit takes (for the progress).
NEIGHBOUR_PROBES = 3
#: Priority step between two searches of one controller (direction-major, then case): small
#: enough that 360 directions x 4 cases stay below the gap between two controllers' cost hints.
ORDER_STEP = 1e-6


@dataclass(frozen=True)
class SearchSettings:
    """How the dynamic limit is searched (:class:`~.dynamic_search.LimitSearch`).

    Attributes
    ----------
    tolerance_m_s : float
        Bracket width at which a search stops [m/s], in (0, 5]; default 0.5.
    grow : float
        Largest factor between two probes before the limit is bracketed [-], in (1, 3];
        default 1.5.
    max_evals : int
        Most runs per case and direction, in [1, 30]; default 10.
    """

    tolerance_m_s: float = 0.5
    grow: float = 1.5
    max_evals: int = 10

    def __post_init__(self) -> None:
        check_range("tolerance_m_s", self.tolerance_m_s, 0.0, 5.0, " m/s", low_open=True)
        check_range("grow", self.grow, 1.0, 3.0, low_open=True)
        check_int("max_evals", self.max_evals, 1, 30)


def sea_settings(state: SeaState, direction_deg: float, spectrum: str = "pm") -> dict:
    """The :class:`sim.sea.SeaConfig` settings of one point of the intensity scale, all
    processes towards ``direction_deg`` (relative to the heading, which the platform holds at
    0). The gust clip is raised to :data:`sim.sea.WIND_MAX_LIMIT` (the paper's 7.9 m/s bound
    is for its calm conditions), the current's to :data:`sim.sea.CURRENT_MAX_LIMIT`; the
    current is constant, as in the static analysis."""
    return {"wind_speed": state.wind_speed_m_s, "wind_max": WIND_MAX_LIMIT,
            "hs": state.hs_m, "tp": state.tp_s, "spectrum": spectrum,
            "current_speed": state.current_speed_m_s, "current_std": 0.0,
            "current_max": CURRENT_MAX_LIMIT, "direction": math.radians(direction_deg)}


def capability_spec(config: CapabilityConfig, controller: str, case: str, direction_deg: float,
                    wind_speed_m_s: float, settings: dict | None = None,
                    relation: IntensityRelation | None = None, seed: int | None = None) -> RunSpec:
    """The run of ``controller`` in ``case`` at ``direction_deg`` and ``wind_speed_m_s`` (a
    failure case's ``settings`` from :func:`sim.faults.failure_run`; in ``failure_mode``
    ``"transient"`` the jet fails at the settling time) in the sea of ``seed`` (default
    ``config.seed0``)."""
    jet = failed_jet(case)
    fail_at = (config.settling_time_s if jet is not None and config.failure_mode == "transient"
               else 0.0)
    relation = relation if relation is not None else config.relation()
    state = relation.at(wind_speed_m_s)
    return RunSpec(task=TASK, controller=controller, settings=study_settings(controller, settings),
                   seed=config.seed0 if seed is None else seed, t_final=config.duration_s,
                   environment="sea",
                   environment_config=sea_settings(state, direction_deg, config.wave_spectrum),
                   sensor=DEFAULT_SENSOR, failed_jet=None if jet is None else JETS[jet],
                   fail_at=fail_at)


@dataclass
class DynamicCapability:
    """One controller's dynamic capability: its searches, runs and curves."""

    controller: str
    directions_deg: tuple
    footprint: Footprint
    search_start: str = "neighbour"                       # CapabilityConfig.search_start
    settings: dict = field(default_factory=dict)          # case -> controller settings
    unavailable: dict = field(default_factory=dict)       # case -> why it cannot run
    searches: dict = field(default_factory=dict)          # (case, direction) -> LimitSearch
    runs: list = field(default_factory=list)

    def curve(self, case: str, relation: IntensityRelation) -> CapabilityCurve:
        """The case's curve: per direction the search's limit, its Beaufort number and the mean
        thrust utilisation of the limit's run."""
        limits, numbers, util = [], [], []
        for d in self.directions_deg:
            s = self.searches[(case, d)]
            limits.append(s.limit)
            numbers.append(relation.beaufort(s.limit))
            run = s.limit_run
            util.append(run["mean_utilisation"] if run and run.get("mean_utilisation")
                        else [0.0, 0.0, 0.0])
        return CapabilityCurve(case, self.directions_deg, tuple(limits), tuple(numbers),
                               tuple(util))

    def curves(self, relation: IntensityRelation) -> dict:
        """Case -> :class:`CapabilityCurve` of every case that ran."""
        return {c: self.curve(c, relation) for c in CASES if c in self.settings}

    def entry(self, relation: IntensityRelation, search: SearchSettings) -> dict:
        """``capability.json``'s ``dynamic.<controller>``: the static entry's shape plus
        ``unavailable``, ``runs``, ``footprint``, the settings per case and the search."""
        curves = self.curves(relation)
        out = (curves_entry(curves) if curves
               else {"directions_deg": list(self.directions_deg), "cases": {}})
        for case, e in out["cases"].items():         # the excursion statistics at each limit
            runs = [self.searches[(case, d)].limit_run or {} for d in self.directions_deg]
            for k in ("held_fraction", *PERCENTILE_KEYS):
                e[k] = [r.get(k) for r in runs]
        fp = self.footprint
        out.update({
            "controller": self.controller, "label": controller_label(self.controller),
            "unavailable": dict(self.unavailable),
            "footprint": {"radius_m": fp.radius_m,
                          "heading_tolerance_deg": fp.heading_tolerance_deg,
                          "settling_time_s": fp.settling_time_s},
            "controller_settings": {c: dict(s) for c, s in self.settings.items()},
            "search": {"tolerance_m_s": search.tolerance_m_s, "grow": search.grow,
                       "max_evals": search.max_evals, "start": self.search_start,
                       "messages": {c: [self.searches[(c, d)].message
                                        for d in self.directions_deg]
                                    for c in self.settings}},
            "runs": sorted(self.runs, key=lambda r: (CASES.index(r["case"]), r["direction_deg"],
                                                     r["wind_speed_m_s"], r.get("seed", 0))),
            "unhealthy_runs": sum(not r.get("healthy", True) for r in self.runs)})
        return out


class DynamicPlan:
    """Every controller's searches, asking the queue for their runs: what :func:`run_dynamic`
    runs, and what the campaign's capability study plans
    (:class:`~sim.study.capability.plugin.CapabilityStudy`)."""

    def __init__(self, config: CapabilityConfig, static: dict, queue: RunQueue,
                 search: SearchSettings):
        self.cfg, self.static, self.queue, self.search = config, static, queue, search
        self.relation = config.relation()
        self.footprint = Footprint.from_config(config)
        self.task = get_task(TASK)
        self.results: dict[str, DynamicCapability] = {}

    def add(self, controller: str, cases=CASES) -> DynamicCapability:
        """Plan ``controller``'s cases (a failure it cannot run is recorded as unavailable)."""
        cfg = self.cfg
        res = DynamicCapability(controller, cfg.directions_deg, self.footprint,
                                search_start=cfg.search_start)
        self.results[controller] = res
        build_controller(controller, self.task, {})          # bad names, compile errors: now
        for case in cases:
            jet = failed_jet(case)
            if jet is None:
                res.settings[case] = {}
            else:
                try:
                    at = cfg.settling_time_s if cfg.failure_mode == "transient" else 0.0
                    res.settings[case] = failure_run(controller, {}, JETS[jet],
                                                     self.task.problem(), at)[0]
                except FailureUnsupported as exc:
                    res.unavailable[case] = str(exc)
                    continue
            if cfg.search_start == "static":
                for d in cfg.directions_deg:
                    self._start(res, case, d, self._static_limit(case, d))
            else:                   # in turn: the next starts once this one has its limit
                d = cfg.directions_deg[0]
                self._start(res, case, d, self._static_limit(case, d))
        return res

    def _start(self, res: DynamicCapability, case: str, direction: float, speed: float) -> None:
        s = LimitSearch(speed, self.relation.wind_speed_m_s[0],
                        self.relation.max_wind_speed_m_s, self.search.tolerance_m_s,
                        self.search.grow, self.search.max_evals)
        res.searches[(case, direction)] = s
        self._ask(res, case, direction, s)

    def _start_next(self, res: DynamicCapability, case: str, direction: float) -> None:
        """``search_start="neighbour"``: start the search of the direction after ``direction``
        (if any) from ``direction``'s limit times the ratio of their static limits (its own
        static limit where ``direction`` held nothing)."""
        dirs = self.cfg.directions_deg
        i = dirs.index(direction) + 1
        if i == len(dirs):
            return
        nxt, limit = dirs[i], res.searches[(case, direction)].limit
        static_here, static_next = self._static_limit(case, direction), self._static_limit(case, nxt)
        start = static_next * limit / static_here if limit > 0 and static_here > 0 else static_next
        self._start(res, case, nxt, start)

    def _static_limit(self, case: str, direction: float) -> float:
        curve = self.static.get(case) or self.static.get("intact")
        if curve is None:
            return self.relation.max_wind_speed_m_s / 2
        i = int(np.argmin(np.abs(np.asarray(curve.directions_deg) - direction)))
        return float(curve.limit_wind_speed_m_s[i])

    def spec(self, controller: str, case: str, direction: float, speed: float,
             seed: int | None = None) -> RunSpec:
        """The run of ``controller`` in ``case`` at ``direction`` [deg] and wind ``speed`` in
        the sea of ``seed`` (default the direction's first, :func:`~.seeds.probe_seeds`)."""
        if seed is None:
            seed = probe_seeds(self.cfg.seed0, self.cfg.seeds, direction)[0]
        return capability_spec(self.cfg, controller, case, direction, speed,
                               self.results[controller].settings[case], self.relation, seed)

    def _ask(self, res: DynamicCapability, case: str, direction: float,
             search: LimitSearch) -> None:
        """Request the next probe: one run per seed, judged together once all are in."""
        speed = search.next_speed
        seeds = probe_seeds(self.cfg.seed0, self.cfg.seeds, direction)
        done: list = [None] * len(seeds)
        # the costliest controller first (LPT), then direction by direction and case by case:
        # the searches finish in turn, so an interrupted analysis leaves whole directions done
        rank = self.cfg.directions_deg.index(direction) * len(CASES) + CASES.index(case)
        priority = 1.0 / cost_hint(res.controller) + ORDER_STEP * rank
        for k, seed in enumerate(seeds):
            spec = self.spec(res.controller, case, direction, speed, seed)
            self.queue.request(spec, priority,
                               lambda rec, k=k, spec=spec: self._judged(
                                   res, case, direction, search, speed, spec, rec, done, k))

    def _judged(self, res, case, direction, search, speed, spec, rec, done, k) -> None:
        summary, samples = self._summarise(spec, rec)
        summary.update(case=case, direction_deg=direction, wind_speed_m_s=speed,
                       beaufort=self.relation.beaufort(speed))
        res.runs.append(summary)
        done[k] = (summary, samples)
        if any(d is None for d in done):
            return
        probe = combine([d[0] for d in done], self.cfg.seed_pass_fraction,
                        [d[1] for d in done])
        search.update(speed, probe["passed"], probe)
        if not search.done:
            self._ask(res, case, direction, search)
        elif self.cfg.search_start == "neighbour":
            self._start_next(res, case, direction)

    def summarise(self, spec: RunSpec, rec: dict) -> dict:
        """The footprint judgement of one finished run (its time series from the store)."""
        return self._summarise(spec, rec)[0]

    def _summarise(self, spec: RunSpec, rec: dict) -> tuple:
        """:meth:`summarise` and the judged ``(radius, heading error)`` samples (``None``
        without a time series)."""
        env = dict(spec.environment_config)
        out = {"key": spec.key, "stem": spec.stem, "seed": spec.seed, "status": rec.get("status"),
               "error": rec.get("error"), "failed_steps": rec.get("failed_steps"),
               "hs_m": env["hs"], "tp_s": env["tp"], "passed": False,
               "healthy": bool((rec.get("metrics") or {}).get("healthy", bool(rec.get("metrics"))))}
        # the jets' wear over the whole run, summed over the jets (sim.metrics.wear_metrics)
        out.update({k: (rec.get("metrics") or {}).get(k) for k in WEAR_TOTALS.values()})
        if spec.fail_at > 0:        # the failure's transient (sim.transient), for the report
            out.update({k: (rec.get("metrics") or {}).get(k) for k in TRANSIENT_KEYS})
        series = self.queue.store.load_series(spec) if rec.get("metrics") else None
        if series is None:
            out["error"] = out["error"] or "no time series (the run failed or was not stored)"
            return out, None
        out.update(judge(series["t"], series["x"], self.task.eta_target, self.footprint))
        radius, heading, _ = excursions(series["t"], series["x"], self.task.eta_target,
                                        self.footprint)
        return out, (radius, heading)

    def expected_searches(self) -> int:
        """Runs the searches in progress will still ask for, beyond those queued (each probe
        one run per seed)."""
        started = sum(max(s.expected_remaining() - 1, 0)
                      for res in self.results.values() for s in res.searches.values())
        # the searches a neighbour start has not begun yet: about three probes each
        waiting = sum(len(self.cfg.directions_deg) * len(res.settings) - len(res.searches)
                      for res in self.results.values())
        return self.cfg.seeds * (started + NEIGHBOUR_PROBES * waiting)

    def expected_total(self) -> int:
        return len(self.queue.records) + self.queue.n_queued + self.expected_searches()


@dataclass
class DynamicRun:
    """What :func:`run_dynamic` did: per controller its :class:`DynamicCapability`."""

    results: dict
    relation: IntensityRelation
    search: SearchSettings
    store: RunStore
    executed: int
    reused: int
    wall_time_s: float
    runs_cpu_time_s: float
    backend: str
    spec: Callable        # (controller, case, direction, speed[, seed]) -> RunSpec

    def entries(self) -> dict:
        """``capability.json``'s ``dynamic``: controller -> entry."""
        return {c: r.entry(self.relation, self.search) for c, r in self.results.items()}


def run_dynamic(config: CapabilityConfig, static: dict, out_dir: str | Path, *,
                controllers=None, search: SearchSettings | None = None, jobs: int | None = None,
                dask=None, resume: bool = False, progress: bool = True,
                workers: Workers | None = None, dask_timeouts: DaskTimeouts | None = None,
                cases=CASES) -> DynamicRun:
    """Search every controller's dynamic limits; the runs go to ``out_dir/runs``.

    Parameters
    ----------
    config : CapabilityConfig
        Directions, relation, footprint, settling time, duration, seed, controllers.
    static : dict
        Case -> static :class:`CapabilityCurve`: where each search starts.
    out_dir : str or Path
        The study's directory (its ``runs/`` are the store; reused with ``resume``).
    controllers : sequence of str, optional
        Default ``config.controllers``.
    search : SearchSettings, optional
    jobs, dask, resume, progress, workers, dask_timeouts
        As for :func:`sim.study.engine.campaign.run_campaign`.
    cases : sequence of str
        The cases to run (default all of :data:`~.result.CASES`).

    Raises
    ------
    ValueError
        For an unknown controller or setting, before any run.
    """
    controllers = tuple(controllers if controllers is not None else config.controllers)
    if not controllers:
        raise ValueError("controllers=() is empty; the dynamic analysis needs at least one")
    search = search if search is not None else SearchSettings()
    t0 = time.perf_counter()
    store = RunStore(out_dir)
    queue = RunQueue(store, resume=resume)
    plan = DynamicPlan(config, static, queue, search)
    for name in controllers:
        plan.add(name, cases)
    queue.deliver()
    workers = workers if workers is not None else make_workers(jobs, dask, dask_timeouts)
    if progress:
        print(plan_line(plan.expected_total() - len(queue.records), len(queue.records),
                        controllers, config.duration_s, workers.capacity), file=sys.stderr)
    queue.run(workers, plan.expected_total, progress, desc="capability dynamic")
    # the runs' own CPU time (reused ones included: what the analysis costs from scratch)
    cpu = sum(float(r.get("run_cpu_time_s") or 0.0) for r in queue.records.values())
    return DynamicRun(plan.results, plan.relation, search, store, queue.executed, queue.reused,
                      time.perf_counter() - t0, cpu, workers.name, plan.spec)


#: Simulated seconds per CPU second of a cost-1 controller (:func:`ocp.registry.cost_hint`) on
#: one worker in the capability's sea (MB-PID: 38 quick runs of 600 s took 69 s of CPU, ~330 s
#: simulated per second, less with the workers' start-up); a controller of cost ``c`` is taken
#: ``c`` times slower. Only the plan's estimate uses it: the progress ETA follows the runs.
ROUGH_SIM_SPEED = 300.0


def plan_line(n_runs: int, n_reused: int, controllers, duration_s: float, capacity: int) -> str:
    """The dynamic plan in one line: the runs expected (an estimate: each search stops when it
    has found its limit), their length and a rough time on ``capacity`` workers."""
    per_run = sum(duration_s * cost_hint(c) / ROUGH_SIM_SPEED for c in controllers)
    per_run /= max(len(controllers), 1)
    estimate = n_runs * per_run / max(capacity, 1)
    return (f"[capability dynamic] plan: about {n_runs} runs of {duration_s:g} s simulated "
            f"({', '.join(controllers)}; {n_reused} found on disk) on {capacity} worker(s), "
            f"roughly {format_duration(estimate)} (from the controllers' cost hints)")


def capability_runner(config: CapabilityConfig, static, out_dir, *, jobs=None, dask=None,
                      resume: bool = False, progress: bool = True) -> dict:
    """The dynamic analysis as :func:`sim.study.capability.run.run_capability` plugs it in:
    ``static`` is its static result (``.curves``); returns ``capability.json``'s ``dynamic``
    (controller -> entry, each with its ``figures``), the figures written under
    ``out_dir/figures``."""
    curves = static.curves if hasattr(static, "curves") else dict(static)
    run = run_dynamic(config, curves, out_dir, jobs=jobs, dask=dask, resume=resume,
                      progress=progress, cases=config.cases)
    entries = run.entries()
    figures = write_figures(run, curves, out_dir, convention=config.convention,
                            utilisation_limit=config.utilisation_limit)
    for name, entry in entries.items():
        entry["footprint"] = config.footprint()
        entry["figures"] = figures.get(name, {})
        entry["executed_runs"], entry["reused_runs"] = run.executed, run.reused
        entry["runs_cpu_time_s"], entry["wall_time_s"] = run.runs_cpu_time_s, run.wall_time_s
        entry["backend"] = run.backend
    return entries
