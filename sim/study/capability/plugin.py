"""The DP capability analysis as a study of the campaign engine (:class:`CapabilityStudy`): its
option ``capability`` (a :class:`~sim.study.capability.config.CapabilityConfig`), the static
limits computed when it plans, the dynamic limit searches planned into the campaign's queue
(the same :class:`~sim.study.capability.dynamic.DynamicPlan` that ``vereniki capability`` runs),
and the ``capability`` section of ``metrics.json`` (``capability.json``'s ``static`` and
``dynamic``), with its report section."""

from __future__ import annotations

from dataclasses import dataclass, field

from .config import CapabilityConfig
from .dynamic import DynamicPlan, SearchSettings
from .report import capability_table, static_entry
from .run import static_capability


@dataclass(frozen=True)
class CapabilityOptions:
    """Options of the capability study.

    Attributes
    ----------
    capability : CapabilityConfig
        Directions, intensity relation, footprint and run lengths; with ``dynamic`` the limit
        searches of ``capability.controllers`` (empty: the campaign's rows).
    """

    capability: CapabilityConfig = field(default_factory=CapabilityConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.capability, CapabilityConfig):
            raise ValueError(f"capability={self.capability!r} is not allowed; a "
                             "CapabilityConfig is")


@dataclass
class CapabilityPlan:
    """What the study planned: the static result and the dynamic searches, if any."""

    static: object
    dynamic: DynamicPlan | None


class CapabilityStudy:
    """In what weather, from which direction, and after which single jet failure the platform
    holds station."""

    name = "capability"
    sections = ("capability",)
    options = CapabilityOptions
    by_default = False          # vereniki reproduce does not run it; vereniki capability does

    def check(self, config) -> None:
        """Nothing beyond :class:`CapabilityOptions`' own checks."""

    def extra_specs(self, config) -> list:
        return []

    def plan(self, config, queue, rows: list) -> CapabilityPlan:
        cap = config.capability
        static = static_capability(cap)
        if not cap.dynamic:
            return CapabilityPlan(static, None)
        dynamic = DynamicPlan(cap, static.curves, queue, SearchSettings())
        for controller in cap.controllers or rows:
            dynamic.add(controller)
        return CapabilityPlan(static, dynamic)

    def expected(self, plan: CapabilityPlan) -> int:
        return plan.dynamic.expected_searches() if plan.dynamic is not None else 0

    def collect(self, config, plan: CapabilityPlan, records: dict, rows: list,
                unavailable: dict) -> dict:
        s = plan.static
        section = {"static": static_entry(s.curves, s.worst, s.worst_case, s.cpu_time_s)}
        if plan.dynamic is not None:
            d = plan.dynamic
            section["dynamic"] = {c: r.entry(d.relation, d.search)
                                  for c, r in d.results.items()}
        return {"capability": section}

    def report_section(self, metrics: dict, figures: dict) -> list[str]:
        section = metrics.get("capability")
        if not section:
            return []
        lines = ["## DP capability", "", "Static (the mean loads balanced within the utilisation "
                 "limit), wind speed [m/s] of each direction's limit (DP number):", "",
                 capability_table(section["static"]), ""]
        for entry in (section.get("dynamic") or {}).values():
            if entry.get("cases"):
                lines += [f"Dynamic, {entry['label']} (time domain, footprint judged after the "
                          "settling time):", "", capability_table(entry), ""]
        return lines


__all__ = ["CapabilityOptions", "CapabilityPlan", "CapabilityStudy"]
