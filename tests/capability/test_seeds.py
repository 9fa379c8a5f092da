"""Several seeds per probe of the dynamic capability: the seeds of each direction, the combined
judgement of a hand-made set of runs (fraction holding, the probe's ratio, percentiles), the
search run with two seeds, and bad input."""

import subprocess
import sys

import numpy as np
import pytest

from sim.study.capability import CapabilityConfig
from sim.study.capability.dynamic import SearchSettings, run_dynamic
from sim.study.capability.dynamic_search import LimitSearch
from sim.study.capability.report import build_document, settings_entry
from sim.study.capability.result import curves_entry
from sim.study.capability.run import run_capability, static_capability
from sim.study.capability.seeds import PERCENTILE_KEYS, combine, needed, percentiles, probe_seeds


def _run(q, passed=None, seed=0, util=(0.5, 0.5, 0.5)):
    return {"passed": q is not None and q <= 1.0 if passed is None else passed,
            "excursion_ratio": q, "seed": seed, "max_radius_m": None if q is None else 5 * q,
            "max_heading_error_deg": 1.0, "mean_utilisation": list(util),
            "max_utilisation": [2 * u for u in util]}


def test_one_seed_per_direction_is_seed0_and_several_never_shared():
    assert probe_seeds(7, 1, 0.0) == probe_seeds(7, 1, 180.0) == (7,)
    seeds = {d: probe_seeds(7, 3, d) for d in (0.0, 10.0, 20.0, 355.5)}
    assert seeds[0.0] == (7, 8, 9)
    flat = [s for v in seeds.values() for s in v]
    assert len(flat) == len(set(flat)) == 12          # no two (direction, k) share a sea
    assert probe_seeds(7, 3, 10.0) == seeds[10.0]     # independent of the other directions


def test_needed_is_the_ceiling_of_p_n():
    assert needed(10, 1.0) == 10 and needed(10, 0.7) == 7 and needed(10, 0.71) == 8
    assert needed(3, 0.5) == 2 and needed(3, 0.01) == 1


def test_combine_counts_the_fraction_holding_and_orders_the_ratios():
    runs = [_run(0.6, seed=1), _run(0.9, seed=2), _run(1.3, seed=3), _run(None, seed=4)]
    all_ = combine(runs, 1.0)
    assert not all_["passed"] and all_["held"] == 2 and all_["held_fraction"] == 0.5
    assert all_["excursion_ratio"] is None              # the 4th ratio: a run without one
    half = combine(runs, 0.5)
    assert half["passed"] and half["needed"] == 2 and half["excursion_ratio"] == 0.9
    three = combine(runs, 0.75)
    assert not three["passed"] and three["excursion_ratio"] == 1.3
    assert half["seeds"] == [1, 2, 3, 4] and half["max_radius_m"] == pytest.approx(6.5)
    assert half["held_seeds"] == [1, 2]
    # a run that did not hold with a ratio <= 1 (non-finite states) counts as not held
    odd = combine([_run(0.5), _run(0.5, passed=False)], 0.5)
    assert odd["passed"] and odd["held"] == 1 and odd["excursion_ratio"] == 0.5
    assert not combine([_run(0.5), _run(0.5, passed=False)], 1.0)["passed"]
    mixed = combine([_run(0.5, util=(0.2, 0.4, 0.6)), _run(0.7, util=(0.4, 0.2, 0.8))], 1.0)
    assert mixed["mean_utilisation"] == pytest.approx([0.3, 0.3, 0.7])
    assert mixed["max_utilisation"] == pytest.approx([0.8, 0.8, 1.6])


def test_the_probe_ratio_says_pass_exactly_when_enough_seeds_hold():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(1, 8))
        qs = rng.uniform(0.3, 1.7, n)
        p = float(rng.uniform(0.05, 1.0))
        probe = combine([_run(float(q)) for q in qs], p)
        held = int(np.sum(qs <= 1.0))
        assert probe["passed"] == (held >= needed(n, p)) == (probe["excursion_ratio"] <= 1.0)


def test_one_run_is_passed_through_with_its_percentiles():
    run = _run(0.8)
    probe = combine([run], 1.0, [(np.arange(101.0), np.full(101, 2.0))])
    assert {k: probe[k] for k in run} == run and probe["held_fraction"] == 1.0
    assert probe["radius_p50_m"] == 50.0 and probe["radius_p90_m"] == 90.0
    assert probe["radius_p99_m"] == 99.0 and probe["heading_error_p99_deg"] == 2.0


def test_percentiles_pool_the_samples_of_every_seed():
    a, b = np.zeros(100), np.full(100, 10.0)
    probe = combine([_run(0.5), _run(0.6)], 1.0, [(a, a), (b, b)])
    assert probe["radius_p50_m"] == pytest.approx(5.0)
    assert probe["radius_p90_m"] == pytest.approx(10.0) and probe["radius_p99_m"] == 10.0
    assert set(PERCENTILE_KEYS) <= set(probe)
    empty = percentiles([], [])
    assert all(v is None for v in empty.values())


def test_the_limit_is_the_largest_speed_where_enough_seeds_hold():
    # seeds' ratios grow as U^2 with different gains: seed k holds up to u_k
    holds = np.array([10.0, 12.0, 14.0, 16.0])
    for p in (1.0, 0.5, 0.25):
        s = LimitSearch(11.0, 1.0, 30.0, tolerance=0.05)
        while not s.done:
            u = s.next_speed
            probe = combine([_run(float((u / h) ** 2)) for h in holds], p)
            s.update(u, probe["passed"], probe)
        # the limit is held by the criterion, and within the tolerance below its true value
        upper = holds[np.argsort(holds)[::-1][needed(4, p) - 1]]
        assert upper - 0.05 <= s.limit <= upper, (p, s.limit)


@pytest.mark.parametrize("seeds,fraction,name", [(0, 1.0, "seeds"), (1001, 1.0, "seeds"),
                                                  (2.5, 1.0, "seeds"), (2, 0.0, "seed_pass"),
                                                  (2, 1.5, "seed_pass"),
                                                  (2, float("nan"), "seed_pass")])
def test_bad_seeds_are_rejected_naming_the_parameter(seeds, fraction, name):
    with pytest.raises(ValueError, match=name):
        CapabilityConfig(seeds=seeds, seed_pass_fraction=fraction)


@pytest.mark.parametrize("args,flag", [(("--seeds", "0"), "seeds"),
                                       (("--seed-pass-fraction", "0"), "seed_pass_fraction"),
                                       (("--seed-pass-fraction", "1.2"), "seed_pass_fraction")])
def test_bad_seeds_exit_2_with_one_line(tmp_path, args, flag):
    r = subprocess.run([sys.executable, "-m", "sim.cli", "capability", "--quick", "--dynamic",
                        *args, "--out", str(tmp_path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vereniki: error:") and flag in lines[0]


def test_two_seeds_per_probe_run_distinct_seas_and_report_the_limit_statistics(tmp_path):
    cfg = CapabilityConfig(directions_deg=(90.0,), duration_s=90.0, settling_time_s=45.0,
                           seeds=2, seed_pass_fraction=0.5, dynamic=True,
                           controllers=("mbpid",), cases=("intact",))
    static = static_capability(cfg).curves
    run = run_dynamic(cfg, static, tmp_path, controllers=("mbpid",), cases=("intact",),
                      search=SearchSettings(max_evals=2), jobs=1, progress=False)
    entry = run.entries()["mbpid"]
    runs = entry["runs"]
    assert run.executed == 4 and len(runs) == 4
    assert sorted({r["seed"] for r in runs}) == list(probe_seeds(0, 2, 90.0))
    for r in runs:
        assert r["radius_p50_m"] <= r["radius_p90_m"] <= r["radius_p99_m"] <= r["max_radius_m"]
    case = entry["cases"]["intact"]
    assert set(PERCENTILE_KEYS) <= set(case) and len(case["held_fraction"]) == 1
    search = run.results["mbpid"].searches[("intact", 90.0)]
    for speed, ok, probe in search.evals:
        at = [r for r in runs if r["wind_speed_m_s"] == speed]
        assert len(at) == 2 and probe["held"] == sum(r["passed"] for r in at)
        assert ok == probe["passed"] == (probe["held"] >= 1)
    if search.limit_run is not None:
        assert case["held_fraction"][0] >= 0.5 and case["radius_p99_m"][0] is not None
        assert search.limit_run["held_seeds"][0] in probe_seeds(0, 2, 90.0)
    doc = build_document(settings_entry(cfg, cfg.relation(), 20e3),
                         {"directions_deg": [90.0], "cases": {"intact": static["intact"].to_dict()}},
                         {"mbpid": {
                             **entry, "footprint": cfg.footprint()}})
    assert doc["settings"]["seeds"] == 2 and doc["settings"]["seed_pass_fraction"] == 0.5


def test_the_report_shows_the_excursions_at_the_limit(tmp_path):
    stats = {"held_fraction": [0.5, None], "radius_p50_m": [1.25, None],
             "radius_p90_m": [2.5, None], "radius_p99_m": [4.75, None],
             "heading_error_p50_deg": [0.5, None], "heading_error_p90_deg": [1.0, None],
             "heading_error_p99_deg": [2.0, None]}

    def runner(config, static, out_dir, **kw):
        entry = curves_entry({"intact": static.curves["intact"]})
        entry["cases"]["intact"].update(stats)
        return {"lmpc": {**entry, "runs": [], "footprint": config.footprint()}}

    cfg = CapabilityConfig(directions_deg=(0.0, 90.0), dynamic=True, controllers=("lmpc",),
                           seeds=4, seed_pass_fraction=0.5, cases=("intact",))
    res = run_capability(cfg, tmp_path, progress=False, dynamic_runner=runner)
    assert res.document["dynamic"]["lmpc"]["cases"]["intact"]["radius_p99_m"] == [4.75, None]
    md = (tmp_path / "capability.md").read_text()
    assert "1.2/2.5/4.8 m, 0.5/1.0/2.0° (50% held)" in md and "over the limit's 4 seeds" in md
    row_90 = [line for line in md.splitlines() if line.startswith("| 90 ")][-1]
    assert row_90.rstrip(" |").endswith("-")
