"""The paper evaluation's cells (Sec. V) planned into a campaign's
:class:`~sim.study.engine.schedule.RunQueue`: performance, parasitic-thrust reduction on/off and
the plant-mass sweep, per task and controller over the seeds.

The Task B same-``d_max`` protocol plans a controller's cells only once its tuning search
(:class:`sim.study.paper.dmax.DmaxSearch`) is done: a search asks for one run at a time, and the
run's record decides the next scale or the tuning of the cells. Runs are shared by content hash,
so the chosen search run is not run again, and mass increase 0 is the performance run itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from ocp.registry import allocates, cost_hint

from ..engine.schedule import RunQueue
from ..engine.spec import RunSpec, thaw_pairs
from .dmax import DmaxSearch
from .options import mass_key


@dataclass
class Scenario:
    """One cell of a study: (study, task, controller, variant) over the seeds."""

    study: str
    task: str
    controller: str
    variant: str
    specs: list


def scenarios(cfg, task: str, controller: str, base: RunSpec) -> list[Scenario]:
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


class PaperPlan:
    """The study cells of a campaign, planned into a :class:`RunQueue`: directly, or once a
    Task B tuning search is done."""

    def __init__(self, cfg, queue: RunQueue):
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

    def expected_searches(self) -> int:
        """Runs the searches still in progress will ask for, as an estimate: about 3 more
        search runs, then the studies' distinct runs."""
        n = 0
        for (task, c), s in self.searches.items():
            if not s.done:
                keys = {sp.key for sc in scenarios(self.cfg, task, c, self.base_spec(task, c))
                        for sp in sc.specs}
                n += max(3 - len(s.evals), 1) + len(keys) - 1
        return n


__all__ = ["PaperPlan", "Scenario", "scenarios"]
