"""A study plugs into the campaign engine without any change to the engine: a small study of
the final positions, defined here, registered, planned, run and collected by
:func:`sim.study.run_campaign` like the paper's evaluation, with an option of its own."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

from sim.study import CampaignConfig, RunSpec, run_campaign
from sim.study.engine import register_study, section_names, unregister_study
from sim.study.report import build_report

ENGINE = Path(__file__).resolve().parents[2] / "sim" / "study" / "engine"


@dataclass(frozen=True)
class FinalOptions:
    """Options of the test study.

    Attributes
    ----------
    final_seconds : float
        Length of its runs [s].
    """

    final_seconds: float = 8.0


class FinalPositions:
    """Where each controller ends after a short calm run of Task B."""

    name = "final_positions"
    sections = ("final_positions",)
    options = FinalOptions

    def check(self, config) -> None:
        if config.final_seconds <= 0:
            raise ValueError(f"final_seconds={config.final_seconds:g} s is not allowed; > 0")

    def extra_specs(self, config) -> list:
        return []

    def plan(self, config, queue, rows):
        specs = {c: RunSpec(task="B", controller=c, seed=config.seed0,
                            t_final=config.final_seconds, environment="calm", sensor="ideal")
                 for c in rows}
        for s in specs.values():
            queue.request(s, 1.0)
        return specs

    def expected(self, plan) -> int:
        return 0

    def collect(self, config, plan, records, rows, unavailable) -> dict:
        return {"final_positions": {c: records[s.key]["metrics"]["final_error_m"]
                                    for c, s in plan.items()}}

    def report_section(self, metrics, figures) -> list[str]:
        return ["## Final positions", ""] + [f"- {c}: {v:.3f} m"
                                             for c, v in metrics["final_positions"].items()]


@pytest.fixture
def plugged():
    register_study(FinalPositions())
    yield
    unregister_study("final_positions")


def test_a_new_study_runs_through_the_engine(plugged, tmp_path):
    assert "final_positions" in section_names()
    cfg = CampaignConfig(studies=("performance", "final_positions"), tasks=("B",),
                         controllers=("mbpid", "lmpc"), t_final=10.0, environment="calm",
                         sensor="ideal", final_seconds=6.0)
    assert cfg.final_seconds == 6.0 and cfg.options_of("final_positions") == FinalOptions(6.0)
    result = run_campaign(cfg, tmp_path, jobs=1, progress=False)
    finals = result.metrics["final_positions"]
    assert set(finals) == {"mbpid", "lmpc"} and all(v >= 0 for v in finals.values())
    assert set(result.metrics["performance"]["B"]) == {"mbpid", "lmpc"}   # the paper's, beside
    build_report(result, "compare", figures=False)
    assert "## Final positions" in (tmp_path / "report.md").read_text()


def test_its_option_is_checked_and_unknown_keywords_are_refused(plugged):
    with pytest.raises(ValueError, match="final_seconds=-1 s is not allowed"):
        CampaignConfig(final_seconds=-1.0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'final_second'"):
        CampaignConfig(final_second=1.0)


def test_the_engine_imports_no_study():
    studies = {"paper", "parasitic", "capability", "notebooks"}
    for path in ENGINE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                target = "." * node.level + (node.module or "")
                parts = set(target.replace(".", " ").split())
                assert not (node.level >= 2 and parts & studies), f"{path.name}: {target}"
                assert not (node.module or "").startswith(tuple(f"sim.study.{s}" for s in studies))
