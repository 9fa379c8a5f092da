"""The parasitic-thrust study as a study of the campaign engine (:class:`ParasiticStudy`): its
option (``parasitic_study``, a :class:`~sim.study.parasitic.study.ParasiticStudyConfig`), its run
pairs planned into the campaign's queue and their analysis as the ``parasitic_study`` section of
``metrics.json``, with its report section and figure."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .report import plot_scatter, study_section
from .study import ParasiticStudyConfig, collect, plan_pairs, request_pairs


@dataclass(frozen=True)
class ParasiticOptions:
    """Options of the parasitic-thrust study.

    Attributes
    ----------
    parasitic_study : ParasiticStudyConfig
        The regimes, controllers and run length of the study.
    """

    parasitic_study: ParasiticStudyConfig = field(default_factory=ParasiticStudyConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.parasitic_study, ParasiticStudyConfig):
            raise ValueError(f"parasitic_study={self.parasitic_study!r} is not allowed; a "
                             "ParasiticStudyConfig is")


class ParasiticStudy:
    """Where eq. (11)'s reduction saves energy: run pairs on and off over the regimes."""

    name = "parasitic"
    sections = ("parasitic_study",)
    options = ParasiticOptions

    def check(self, config) -> None:
        """Nothing beyond :class:`ParasiticOptions`' own checks."""

    def extra_specs(self, config) -> list:
        return [p.on for p in plan_pairs(config.parasitic_study, config)]

    def plan(self, config, queue, rows: list):
        pairs = plan_pairs(config.parasitic_study, config)
        request_pairs(pairs, queue)
        return pairs

    def expected(self, plan) -> int:
        return 0

    def collect(self, config, plan, records: dict, rows: list, unavailable: dict) -> dict:
        return {"parasitic_study": collect(plan, records, config.parasitic_study)} if plan else {}

    def report_section(self, metrics: dict, figures: dict) -> list[str]:
        section = metrics.get("parasitic_study")
        return study_section(section, figures.get("parasitic_study")) if section else []

    def figures(self, result, metrics: dict, out_dir: Path, jobs: int | None = None) -> dict:
        if not metrics.get("parasitic_study"):
            return {}
        plot_scatter(metrics["parasitic_study"], Path(out_dir) / "parasitic_study.png")
        return {"parasitic_study": "parasitic_study.png"}


__all__ = ["ParasiticOptions", "ParasiticStudy"]
