"""The paper evaluation (Sec. V) as a study of the campaign engine (:class:`PaperStudy`): the
performance, parasitic-thrust on/off and mass-robustness cells of every task and controller,
the Task B same-``d_max`` tuning, and the paper's conclusions judged on the numbers, with their
report sections and figures."""

from __future__ import annotations

from pathlib import Path

from .aggregate import aggregate
from .figures import make_figures
from .options import SECTIONS, PaperOptions
from .report import finalize_paper, paper_lines
from .scenarios import PaperPlan


class PaperStudy:
    """Tables V-IX and XV-XIX of the paper, and its conclusions."""

    name = "paper"
    sections = SECTIONS
    options = PaperOptions

    def check(self, config) -> None:
        config.options_of(self.name).check(config)

    def extra_specs(self, config) -> list:
        return []

    def plan(self, config, queue, rows: list) -> PaperPlan:
        plan = PaperPlan(config, queue)
        for task in config.tasks:
            for controller in rows:
                plan.add(task, controller)
        return plan

    def expected(self, plan: PaperPlan) -> int:
        return plan.expected_searches()

    def collect(self, config, plan: PaperPlan, records: dict, rows: list,
                unavailable: dict) -> dict:
        return aggregate(config, plan.scenarios, records, unavailable, plan.searches, rows)

    def finalize(self, metrics: dict, result) -> None:
        finalize_paper(metrics, result)

    def report_section(self, metrics: dict, figures: dict) -> list[str]:
        return paper_lines(metrics, figures)

    def figures(self, result, metrics: dict, out_dir: Path, jobs: int | None = None) -> dict:
        return make_figures(result, metrics, Path(out_dir), jobs)


__all__ = ["PaperStudy"]
