"""The dynamic (time-domain) capability: pass well below the static limit, fail well above it;
unsupported failure cases are reported, not run; resume runs nothing twice; bad input."""

import dataclasses
import subprocess
import sys
import warnings

import numpy as np
import pytest

from ocp.registry import register_controller, unregister_controller
from sim.study.capability import CapabilityConfig
from sim.study.capability.dynamic import DynamicPlan, SearchSettings, capability_spec, run_dynamic
from sim.study.capability.footprint import Footprint, judge
from sim.study.capability.run import static_capability
from sim.study.engine.schedule import RunQueue
from sim.study.engine.spec import execute
from sim.study.engine.store import RunStore
from sim.tasks import get_task

SHORT = dict(duration_s=300.0, settling_time_s=120.0)


def test_passes_well_below_and_fails_well_above_the_static_limit():
    # the PM relation's 0.514 m/s current: with DNV's 0.75 m/s the sea starting at full strength
    # at t = 0 carries mbpid out of the circle in the short run's first minutes even at half the limit
    cfg = CapabilityConfig(directions_deg=(0.0,), relation_file="pm", **SHORT)
    limit = static_capability(cfg).curves["intact"].limit_wind_speed_m_s[0]
    assert limit > 2.0
    fp = Footprint.from_config(cfg)
    verdicts = {}
    for factor in (0.5, 1.6):
        spec = capability_spec(cfg, "mbpid", "intact", 0.0, factor * limit)
        rec, series = execute(spec)
        assert rec["status"] != "failed", rec["error"]
        verdicts[factor] = judge(series["t"], series["x"], get_task("B").eta_target, fp)
    assert verdicts[0.5]["passed"] and verdicts[0.5]["excursion_ratio"] < 0.8
    assert not verdicts[1.6]["passed"] and verdicts[1.6]["excursion_ratio"] > 1.0


class _Idle:
    """A controller with neither bounds nor an allocation setting: it idles its jets."""

    name, dt = "idle", 0.1

    def reset(self, t0, measurement):
        pass

    def step(self, t, m):
        return np.concatenate([np.full(3, 10.0), m.phi]), {"status": "ok"}


def test_an_unsupported_failure_is_reported_not_run(tmp_path):
    register_controller("idle-test", lambda platform, problem, **s: _Idle())
    try:
        cfg = CapabilityConfig(directions_deg=(0.0, 90.0), **SHORT)
        run = run_dynamic(cfg, {}, tmp_path, controllers=("idle-test",),
                          cases=("jet_A_failed",), jobs=1, progress=False)
    finally:
        unregister_controller("idle-test")
    entry = run.entries()["idle-test"]
    assert "cannot re-allocate" in entry["unavailable"]["jet_A_failed"]
    assert entry["cases"] == {} and entry["runs"] == [] and run.executed == 0


def test_resume_does_not_rerun_finished_runs(tmp_path):
    cfg = CapabilityConfig(directions_deg=(90.0,), duration_s=90.0, settling_time_s=45.0)
    static = static_capability(cfg).curves
    search = SearchSettings(max_evals=2)
    first = run_dynamic(cfg, static, tmp_path, controllers=("mbpid",), cases=("intact",),
                        search=search, jobs=1, progress=False)
    again = run_dynamic(cfg, static, tmp_path, controllers=("mbpid",), cases=("intact",),
                        search=search, jobs=1, progress=False, resume=True)
    assert first.executed == 2 and again.executed == 0 and again.reused == 2
    a, b = first.entries()["mbpid"], again.entries()["mbpid"]
    assert a["cases"] == b["cases"] and [r["key"] for r in a["runs"]] == [r["key"] for r in b["runs"]]
    for r in a["runs"]:                 # the jets' wear of each run, summed over the jets
        assert r["azimuth_travel_total_deg_per_h"] > 0 and r["thrust_variation_total_kN_per_h"] > 0
        assert r["azimuth_reversals_total_per_h"] >= 0


@pytest.mark.parametrize("args,named", [
    (["--controller", "nosuch"], ("nosuch",)),
    (["--search-start", "sideways"], ("--search-start", "sideways", "neighbour"))])
def test_a_bad_option_exits_2_with_one_line(tmp_path, args, named):
    r = subprocess.run([sys.executable, "-m", "sim.cli", "capability", "--quick", "--dynamic",
                        *args, "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("vereniki: error:") and all(w in lines[0] for w in named)
    assert not (tmp_path / "capability.json").exists()


def test_searches_run_costliest_controller_first_then_direction_by_direction(tmp_path):
    # what the workers take next is the queue's heap order: LPT across controllers, then the
    # directions in turn, each with its cases, so an interrupted analysis has whole directions
    cfg = CapabilityConfig(directions_deg=(0.0, 90.0, 180.0), search_start="static", **SHORT)
    queue = RunQueue(RunStore(tmp_path))
    plan = DynamicPlan(cfg, {}, queue, SearchSettings())
    for name in ("mbpid", "lmpc"):
        plan.add(name, ("intact", "jet_A_failed"))
    order = [queue.specs[k] for _, _, k in sorted(queue._ready)]
    got = [(s.controller, dict(s.environment_config)["direction"], s.failed_jet) for s in order]
    want = [(c, np.radians(d), jet) for c in ("lmpc", "mbpid") for d in cfg.directions_deg
            for jet in (None, "A")]
    assert [(c, j) for c, _, j in got] == [(c, j) for c, _, j in want]
    np.testing.assert_allclose([d for _, d, _ in got], [d for _, d, _ in want])


def test_neighbour_start_queues_the_first_direction_of_each_case_only(tmp_path):
    cfg = CapabilityConfig(directions_deg=(0.0, 90.0, 180.0), **SHORT)
    assert cfg.search_start == "neighbour"
    queue = RunQueue(RunStore(tmp_path))
    plan = DynamicPlan(cfg, {}, queue, SearchSettings())
    plan.add("mbpid", ("intact", "jet_A_failed"))
    got = [(dict(queue.specs[k].environment_config)["direction"], queue.specs[k].failed_jet)
           for _, _, k in sorted(queue._ready)]
    assert got == [(0.0, None), (0.0, "A")]
    # the progress counts the searches not begun yet
    assert plan.expected_searches() > 2 * 4


def test_neighbour_start_scales_the_limit_before_it_by_the_static_ratio(tmp_path):
    cfg = CapabilityConfig(directions_deg=(60.0, 90.0), relation_file="pm", **SHORT)
    static = static_capability(cfg).curves
    run = run_dynamic(cfg, static, tmp_path, controllers=("mbpid",), cases=("intact",),
                      search=SearchSettings(max_evals=4), jobs=1, progress=False)
    first, second = (run.results["mbpid"].searches[("intact", d)] for d in cfg.directions_deg)
    s60, s90 = static["intact"].limit_wind_speed_m_s
    assert first.evals[0][0] == s60 and first.limit > 0
    assert second.evals[0][0] == s90 * first.limit / s60 != s90
    assert run.entries()["mbpid"]["search"]["start"] == "neighbour"
    static_run = run_dynamic(dataclasses.replace(cfg, search_start="static"), static,
                             tmp_path / "static", controllers=("mbpid",), cases=("intact",),
                             search=SearchSettings(max_evals=1), jobs=1, progress=False)
    assert static_run.results["mbpid"].searches[("intact", 90.0)].evals[0][0] == s90


def test_failure_cases_alone_draw_no_empty_comparison(tmp_path):
    from sim.study.capability.figures_dynamic import write_figures
    cfg = CapabilityConfig(directions_deg=(0.0,), duration_s=90.0, settling_time_s=45.0)
    static = static_capability(cfg).curves
    run = run_dynamic(cfg, static, tmp_path, controllers=("mbpid",), cases=("jet_A_failed",),
                      search=SearchSettings(max_evals=1), jobs=1, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # matplotlib's "no artists with labels"
        paths = write_figures(run, static, tmp_path)
    assert set(paths["mbpid"]) == {"dynamic_mbpid"}
    assert not (tmp_path / "figures" / "capability_controllers.png").exists()
