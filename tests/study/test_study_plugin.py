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


def test_the_capability_analysis_is_a_study_of_the_engine(tmp_path):
    from sim.study.capability.config import CapabilityConfig
    from sim.study.capability.run import static_capability
    # one direction and 60 s runs: the engine's part, not the capability's numbers
    cap = CapabilityConfig(directions_deg=(0.0,), dynamic=True, controllers=("mbpid",),
                           duration_s=60.0, settling_time_s=20.0)
    cfg = CampaignConfig(studies=("capability",), tasks=("B",), controllers=("mbpid",),
                         capability=cap)
    assert "capability" not in CampaignConfig().studies        # not run unless asked for
    result = run_campaign(cfg, tmp_path, jobs=1, progress=False)
    section = result.metrics["capability"]
    static = static_capability(cap)                            # what vereniki capability gives
    assert section["static"]["cases"]["intact"]["limit_wind_speed_m_s"] == \
        static.curves["intact"].to_dict()["limit_wind_speed_m_s"]
    dyn = section["dynamic"]["mbpid"]
    assert dyn["directions_deg"] == [0.0] and dyn["runs"]
    assert result.n_executed == len({r["key"] for r in dyn["runs"]})
    build_report(result, "capability", figures=False)           # metrics.json valid without paper
    assert "## DP capability" in (tmp_path / "report.md").read_text()
